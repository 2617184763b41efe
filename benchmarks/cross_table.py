"""Cross reenactment on the shared footage, as a table against the issue's targets.

    python benchmarks/cross_table.py [--all | --pairs d3:d10 d11:d0 ...] [--out DIR] [--set KEY=VALUE ...] [--reuse]

Each pair SOURCE:TARGET (clip names in ``../shared/data/videos``) is run through
``pipelines/reenact.yaml`` with ``streamreen run`` (``--set KEY=VALUE`` parameters passed on, such
as ``--set kappa=3``), then measured with ``streamreen_face.app.evaluate`` (as ``streamreen eval``). The
result videos, reports and figures go to ``--out``. Prints a Markdown table, misses in
italics, and how many pairs meet each target; exits 1 when a target is missed.
Default pairs: the suggested ones (d3 onto d10, d9 and d12, d11 onto d0); ``--all``: d3
and d11 onto every other clip.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from streamreen_face.app.evaluate import evaluate

ROOT = Path(__file__).resolve().parents[1]
VIDEOS = ROOT.parent / "shared" / "data" / "videos"
SUGGESTED = ["d3:d10", "d3:d9", "d3:d12", "d11:d0"]
CLIPS = ["d0", "d3", "d6", "d9", "d10", "d11", "d12", "s13", "s18"]
ALL = [f"{s}:{t}" for s in ("d3", "d11") for t in CLIPS if t != s]
# figure: (target, +1 at least / -1 at most, decimals)
TARGETS = {"identity_transfer": (0.20, 1, 3), "expr_corr": (0.80, 1, 3), "jitter_ratio": (1.15, -1, 3),
           "flicker_ratio": (1.20, -1, 3), "outside_psnr": (38.0, 1, 1), "face_rate": (0.98, 1, 3),
           "mouth_agree": (0.95, 1, 3), "eye_agree": (0.95, 1, 3), "pop_rate": (0.005, -1, 3),
           "swap_rate": (0.95, 1, 3), "source_match_rate": (0.80, 1, 3), "touched_rate": (0.99, 1, 3),
           "show_through": (0.30, -1, 3)}  # show_through: under the naive paste's 0.28-0.40 (docs/results.md)
SHOWN = ("skin_detail", "gaze_error", "bright_skin")  # shown without a target: 1, 0 and 0 are best, no threshold is known yet


def meets(name: str, value: float) -> bool:
    """Whether a figure meets its target (NaN never does)."""
    target, sign, _ = TARGETS[name]
    return bool(value >= target) if sign > 0 else bool(value <= target)


def run_pair(source: Path, target: Path, folder: Path, params: list[str]) -> dict:
    """Reenact ``target`` with ``source`` into ``folder`` and return the eval figures."""
    stem = f"{source.stem}_{target.stem}"
    output, report = folder / f"{stem}.mp4", folder / f"{stem}.json"
    cmd = [sys.executable, "-m", "streamreen", "run", str(ROOT / "pipelines" / "reenact.yaml"), f"source={source}",
           f"target={target}", f"output={output}", f"report={report}", *params, "-q"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode:
        raise SystemExit(f"error: {source.name} onto {target.name}: {done.stderr.strip() or 'streamreen run failed'}")
    figures = evaluate(source, target, output)
    (folder / f"{stem}.eval.json").write_text(json.dumps(figures, indent=1))
    return figures


def table(rows: list[tuple[str, dict]]) -> str:
    """The Markdown table of (pair, figures) rows, misses in italics, and a line of counts."""
    lines = ["| source → target | " + " | ".join((*TARGETS, *SHOWN)) + " |", "|---" * (len(TARGETS) + len(SHOWN) + 1) + "|"]
    for pair, figures in rows:
        cells = []
        for name, (_, _, decimals) in TARGETS.items():
            text = f"{figures[name]:.{decimals}f}"
            cells.append(text if meets(name, figures[name]) else f"*{text}*")
        cells += [f"{figures.get(name, float('nan')):.3f}" for name in SHOWN]
        lines.append(f"| {pair} | " + " | ".join(cells) + " |")
    counts = ", ".join(f"{name} {sum(meets(name, f[name]) for _, f in rows)}" for name in TARGETS)
    mean = float(np.nanmean([f["expr_corr"] for _, f in rows]))
    lines.append(f"\npairs meeting each target, of {len(rows)}: {counts}; mean expr_corr {mean:.3f}")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--pairs", nargs="+", default=SUGGESTED, metavar="SOURCE:TARGET")
    ap.add_argument("--all", action="store_true", help="d3 and d11 onto every other clip")
    ap.add_argument("--videos", type=Path, default=VIDEOS)
    ap.add_argument("--out", type=Path, default=Path("cross-table"), help="folder for the videos, reports and figures")
    ap.add_argument("--reuse", action="store_true", help="take the figures a run before left in --out instead of running again")
    ap.add_argument("--set", dest="params", action="append", default=[], metavar="KEY=VALUE", help="a parameter for reenact.yaml (repeatable)")
    args = ap.parse_args()
    pairs = ALL if args.all else args.pairs
    sources_targets = []
    for pair in pairs:
        source, sep, target = pair.partition(":")
        paths = [args.videos / f"{name}.mp4" for name in (source, target)]
        if not sep or not all(p.is_file() for p in paths):
            raise SystemExit(f"error: {pair}: want SOURCE:TARGET with both clips in {args.videos}")
        sources_targets.append(paths)
    bad = [p for p in args.params if "=" not in p]
    if bad:
        raise SystemExit(f"error: {bad[0]}: parameters are KEY=VALUE")
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for source, target in sources_targets:
        saved = args.out / f"{source.stem}_{target.stem}.eval.json"
        figures = json.loads(saved.read_text()) if args.reuse and saved.is_file() else run_pair(source, target, args.out, args.params)
        rows.append((f"{source.stem} → {target.stem}", figures))
        print(f"{rows[-1][0]}: " + " ".join(f"{k} {rows[-1][1].get(k, float('nan')):.3f}" for k in (*TARGETS, *SHOWN)), file=sys.stderr, flush=True)
    print(table(rows))
    sys.exit(0 if all(meets(name, f[name]) for _, f in rows for name in TARGETS) else 1)


if __name__ == "__main__":
    main()
