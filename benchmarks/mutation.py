"""Mutation testing with mutmut 3, one package of modules at a time (slow: not part of CI).

    python -m pip install ".[test,mutation]"
    python benchmarks/mutation.py --list
    python benchmarks/mutation.py core-scheduler face-match --budget 900
    python benchmarks/mutation.py face-transfer --repo /path/to/another/checkout

mutmut 3 imports the mutated code from a ``mutants/`` copy of the project and names each
mutant after the module path it finds under ``src/`` (or the project root). streamreen's
packages live in ``streamreen/`` and ``plugins/<name>/`` (installed through a package-dir
mapping), so each run first lays out a staging folder, ``WORKDIR/PACKAGE/``, with

    src/streamreen, src/streamreen_io, src/streamreen_face   copies of the repository's
    tests/                                                   copy of the tests
    pyproject.toml                                           [tool.mutmut] for this package,
                                                             the repository's pytest options

and runs ``mutmut run`` there with only the package's test files, the footage tests left
out, one worker (``--children``), and a time budget: when it runs out, mutmut is stopped and
what it decided so far is counted (the rest is reported as not checked). A rerun in the same
WORKDIR reuses mutmut's cached results. The kill rate counts killed and timed-out mutants
over all decided ones; every survivor's diff is written to ``WORKDIR/PACKAGE/survivors.txt``.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FACE = "src/streamreen_face/"

PACKAGES: dict[str, tuple[list[str], list[str]]] = {
    # name: (modules to mutate, relative to the staging folder; test files or folders)
    "core-scheduler": (["src/streamreen/_scheduler.py", "src/streamreen/_bus.py", "src/streamreen/_stats.py"],
                       ["tests/test_scheduler.py", "tests/test_scheduler_bookkeeping.py",
                        "tests/test_scheduler_figures_and_replay.py", "tests/test_scheduler_lifecycle.py"]),
    "core-props": (["src/streamreen/_props.py"], ["tests/test_props.py", "tests/test_pipeline_files.py"]),
    "core-yaml": (["src/streamreen/_yaml_loader.py"], ["tests/test_yaml_loader.py", "tests/test_pipeline_files.py", "tests/test_bad_inputs.py"]),
    "core-rest": (["src/streamreen/*.py"], ["tests/test_cli.py", "tests/test_contract.py", "tests/test_files.py",
                                            "tests/test_pipelines.py", "tests/test_registry.py"]),
    "face-track": ([FACE + "track/flow.py", FACE + "track/correction.py", FACE + "track/tracking.py"],
                   ["tests/face/track/test_flow.py", "tests/face/track/test_flow_crops.py",  # not test_tracker.py:
                    "tests/face/track/test_confidence_and_mixing.py",  # real detection and fits, 90 s
                    "tests/face/track/test_tracker_logic.py", "tests/face/track/test_correction_logic.py"]),
    "face-match": ([FACE + "match/clustering.py", FACE + "match/selection.py", FACE + "match/distance.py"],
                   ["tests/face/match/test_matching.py", "tests/face/match/test_clustering_rule.py",
                    "tests/face/match/test_selection_terms.py", "tests/face/match/test_lazy_distances.py",
                    "tests/face/match/test_documented_types.py"]),
    "face-srcdb": ([FACE + "srcdb/features.py", FACE + "srcdb/lbp.py"],  # not test_database.py: pipelines, 90 s
                   ["tests/face/srcdb/test_features.py", "tests/face/match/test_matching.py"]),
    "face-transfer": ([FACE + f"transfer/{m}.py" for m in ("colorspace", "composite", "face", "masks", "mouth", "multiband",
                                                           "poisson", "region", "shape_transfer", "warp")],
                      ["tests/face/transfer"]),  # not nodes.py, view.py: node adapters, not algorithms
    "face-shared": ([FACE + "layout.py", FACE + "align.py"], ["tests/face/test_layout.py", "tests/face/track/test_tracker_logic.py",
                                                              "tests/face/match/test_matching.py"]),
}
"""core-rest excludes nothing: files that other packages cover are mutated again there."""

CAUGHT = {1: "killed", 3: "killed", 36: "timeout", -24: "timeout", 24: "timeout", 152: "timeout", 255: "timeout",
          -11: "segfault", -9: "segfault"}
NOT_CAUGHT = {0: "survived", 5: "no tests", 33: "no tests"}


def stage(repo: Path, folder: Path, package: str) -> None:
    """Lay out ``folder`` for one package (kept when it exists, so cached results survive)."""
    modules, tests = PACKAGES[package]
    folder.mkdir(parents=True, exist_ok=True)
    for name, source in (("streamreen", repo / "streamreen"), ("streamreen_io", repo / "plugins/streamreen_io"),
                         ("streamreen_face", repo / "plugins/streamreen_face")):
        target = folder / "src" / name
        shutil.rmtree(target, ignore_errors=True)
        shutil.copytree(source, target, ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("tests", "pipelines"):  # the tests read the pipeline files too
        shutil.rmtree(folder / name, ignore_errors=True)
        shutil.copytree(repo / name, folder / name, ignore=shutil.ignore_patterns("__pycache__"))
    selected = [t for t in tests if (folder / t).exists()]
    pytest_options = (repo / "pyproject.toml").read_text().split("[tool.pytest.ini_options]", 1)[1]
    config = [
        "[tool.mutmut]",
        'source_paths = ["src"]',
        f"only_mutate = {json.dumps(modules)}",
        'also_copy = ["pipelines"]',
        f"pytest_add_cli_args_test_selection = {json.dumps(selected)}",
        'pytest_add_cli_args = ["-m", "not footage", "-p", "no:cacheprovider", "-q"]',
        "",
        "[tool.pytest.ini_options]" + pytest_options,
    ]
    (folder / "pyproject.toml").write_text("\n".join(config))


def run(folder: Path, budget: float, children: int, mutants: list[str] | None = None) -> float:
    """``mutmut run`` in ``folder`` until done or ``budget`` seconds; returns the time taken.

    A first run in a new folder sometimes stops at once, finding no test for any mutant
    (mutmut 3.10, 2026-12-17); it is then run once more, which finds them."""
    took = _run_once(folder, budget, children, mutants or [])
    if "could not find any test case" in (folder / "mutmut.log").read_text() and took < budget:
        (folder / "mutmut.log").rename(folder / "mutmut-first.log")
        took += _run_once(folder, budget - took, children, mutants or [])
    return took


def _run_once(folder: Path, budget: float, children: int, mutants: list[str]) -> float:
    env = {**os.environ, "STREAMREEN_SHARED": str(folder / "no-footage"),
           # subprocesses the tests start (the CLI) import the mutated copy too
           "PYTHONPATH": os.pathsep.join([str(folder / "mutants" / "src"), os.environ.get("PYTHONPATH", "")])}
    mutmut = [sys.executable, "-c", "import sys; from mutmut.__main__ import cli; sys.exit(cli())"]
    start = time.monotonic()
    log = open(folder / "mutmut.log", "a")
    proc = subprocess.Popen([*mutmut, "run", "--max-children", str(children), *mutants], cwd=folder, env=env,
                            stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        proc.wait(budget)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    finally:
        log.close()
    return time.monotonic() - start


def results(folder: Path) -> dict[str, dict[str, list[str]]]:
    """Per mutated module: mutant names by outcome, read from mutmut's ``.meta`` files."""
    out: dict[str, dict[str, list[str]]] = {}
    for meta in sorted((folder / "mutants").rglob("*.py.meta")):
        codes = json.loads(meta.read_text()).get("exit_code_by_key", {})
        module = str(meta.relative_to(folder / "mutants"))[: -len(".meta")]
        by: dict[str, list[str]] = {}
        for name, code in codes.items():
            outcome = "not checked" if code is None else CAUGHT.get(code) or NOT_CAUGHT.get(code) or f"exit {code}"
            by.setdefault(outcome, []).append(name)
        out[module] = by
    return out


def summary(by_module: dict[str, dict[str, list[str]]]) -> list[str]:
    """One line per module and a total: caught / decided, the kill rate, survivors, unchecked."""
    lines, totals = [], {"caught": 0, "decided": 0, "unchecked": 0}
    for module, by in by_module.items():
        caught = sum(len(by.get(k, [])) for k in set(CAUGHT.values()))
        missed = sum(len(by.get(k, [])) for k in set(NOT_CAUGHT.values()))
        unchecked = len(by.get("not checked", []))
        totals["caught"] += caught
        totals["decided"] += caught + missed
        totals["unchecked"] += unchecked
        rate = f"{100 * caught / (caught + missed):.1f}%" if caught + missed else "-"
        lines.append(f"{module}: {caught}/{caught + missed} caught ({rate}), {missed} not, {unchecked} not checked")
    if totals["decided"]:
        lines.append(f"total: {totals['caught']}/{totals['decided']} ({100 * totals['caught'] / totals['decided']:.1f}%), "
                     f"{totals['unchecked']} not checked")
    return lines


SHOW = """
import sys
from mutmut.mutation.diff_apply import find_mutant, get_diff_for_mutant
for name in sys.argv[1:]:
    print(f"# {name}")
    try:
        print(get_diff_for_mutant(name, path=find_mutant(name).path))
    except Exception as exc:  # one mutant mutmut cannot show must not hide the rest
        print(f"(no diff: {type(exc).__name__}: {exc})")
"""


def write_survivors(folder: Path, by_module: dict[str, dict[str, list[str]]]) -> Path:
    """Every survivor's diff (what ``mutmut show`` prints) into ``survivors.txt``."""
    path = folder / "survivors.txt"
    names = [name for by in by_module.values() for name in by.get("survived", []) + by.get("no tests", [])]
    with open(path, "w") as out:
        subprocess.run([sys.executable, "-c", SHOW, *names], cwd=folder, stdout=out, stderr=subprocess.STDOUT)
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("packages", nargs="*", help=f"any of {', '.join(PACKAGES)} (default: all)")
    parser.add_argument("--budget", type=float, default=1800, help="seconds per package (default 1800)")
    parser.add_argument("--children", type=int, default=1, help="mutants tested at once (default 1)")
    parser.add_argument("--workdir", type=Path, default=ROOT / "benchmarks" / "mutation-runs", help="staging folders")
    parser.add_argument("--repo", type=Path, default=ROOT, help="the checkout whose code and tests are measured")
    parser.add_argument("--list", action="store_true", help="list the packages with their modules and tests")
    parser.add_argument("--report-only", action="store_true", help="summarize the runs already in WORKDIR")
    parser.add_argument("--mutants", nargs="+", default=[], metavar="NAME",
                        help="only these mutants (names or globs, as mutmut prints them)")
    parser.add_argument("--survivors-of", type=Path, metavar="WORKDIR",
                        help="only the mutants that survived (or had no test) in an earlier run's WORKDIR, plus --mutants")
    args = parser.parse_args(argv)
    if args.list:
        for name, (modules, tests) in PACKAGES.items():
            print(f"{name}: {' '.join(modules)}\n    tests: {' '.join(tests)}")
        return 0
    unknown = [p for p in args.packages if p not in PACKAGES]
    if unknown:
        print(f"unknown package(s) {', '.join(unknown)}; expected {', '.join(PACKAGES)}", file=sys.stderr)
        return 2
    if not args.report_only and importlib.util.find_spec("mutmut") is None:
        print("mutmut is not installed: pip install 'mutmut==3.*'", file=sys.stderr)
        return 2
    for package in args.packages or list(PACKAGES):
        folder = args.workdir / package
        took = 0.0
        if not args.report_only:
            mutants = list(args.mutants)
            if args.survivors_of:
                earlier = results(args.survivors_of / package)
                mutants += [n for by in earlier.values() for n in by.get("survived", []) + by.get("no tests", [])]
            stage(args.repo.resolve(), folder, package)
            took = run(folder, args.budget, args.children, mutants)
        by_module = results(folder)
        print(f"== {package}" + (f" ({took:.0f} s)" if took else ""))
        for line in summary(by_module):
            print("  " + line)
        print(f"  survivors: {write_survivors(folder, by_module)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
