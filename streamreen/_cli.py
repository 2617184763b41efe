"""The ``streamreen`` command: run, launch, inspect, graph (and commands plugins add).

Exit codes: 0 done, 1 runtime failure, 2 bad pipeline or bad usage, 130 interrupted.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.metadata
import json
import logging
import os
import re
import shlex
import signal
import sys
import warnings
from collections.abc import Iterator, Sequence
from typing import Any
from pathlib import Path

from ._args import at_least
from ._bus import Message
from ._capsfilter import looks_like_caps
from ._dot import write_graph
from ._errors import NodeError, PipelineError, PluginError, StreamreenError, shown_value
from ._files import check_output_folder, write_atomic
from ._graph import Graph, parse_latency
from ._load import launch_pipeline, load_pipeline
from ._progress import Console
from ._props import prop_infos
from ._record import Recording
from ._registry import Registry, default_registry, missing_module, plugin_name
from ._scheduler import Pipeline
from ._startup import restore_interrupt

EXIT_OK, EXIT_FAILURE, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
COMMAND_GROUP = "streamreen.commands"


def _latency(text: str) -> float:
    try:
        return parse_latency(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--plugin-path", action="append", default=[], metavar="DIR", help="also load plugins from this folder (repeatable)")
    p.add_argument("-v", "--verbose", action="store_true", help="show tracebacks, drops and latency details")
    p.add_argument("-q", "--quiet", action="store_true", help="show errors only")


def _run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--stats", action="store_true", help="print a per-node table and the latency distribution at the end")
    p.add_argument("--max-latency", dest="max_latency_ms", type=_latency, metavar="MS", help="live latency budget (default 500 ms for live pipelines)")
    p.add_argument("--queue-size", type=at_least(1, int), metavar="N", help="frames per link queue (default 4, live 2)")
    p.add_argument("--report", metavar="FILE", help="write the nodes' reports as JSON (one node: its report; several: by node name)")
    p.add_argument("--record", metavar="DIR", help="live runs: record the live sources' frames and every drop into this new folder, for 'streamreen replay DIR'")
    _common(p)


def _ray_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--address", metavar="ADDR", help="join the Ray cluster at ADDR (host:port of 'ray start --head'); default: start one here")
    p.add_argument("--workers", type=at_least(1, int), metavar="N", help="tasks at once (and CPUs of the Ray started here; default: all)")


@contextlib.contextmanager
def interrupt_on_signals() -> Iterator[None]:
    """Ctrl-C (SIGINT, even where the shell started the process ignoring it) and SIGTERM
    raise KeyboardInterrupt in the main thread while inside."""
    def on_signal(signum: int, _frame: object) -> None:
        raise KeyboardInterrupt

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


class _RunHelp(argparse.Action):
    """``run -h``: the usual help, then the named pipeline's description and parameters."""

    def __call__(self, parser, namespace, values, option_string=None):
        parser.print_help()
        pipeline = getattr(namespace, "pipeline", None)
        if pipeline:
            print()
            code = describe_pipeline(Path(pipeline))
            parser.exit(code and EXIT_USAGE)
        parser.exit()


def build_parser(commands: Sequence[importlib.metadata.EntryPoint] = ()) -> argparse.ArgumentParser:
    """The argument parser, with the sub-commands that plugins register."""
    parser = argparse.ArgumentParser(prog="streamreen", description="Run streaming frame-processing pipelines.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    p = sub.add_parser("run", help="run a YAML pipeline file", description="Run a YAML pipeline file; key=value sets its parameters.",
                       add_help=False)
    p.add_argument("-h", "--help", action=_RunHelp, nargs=0, help="show this help, and the pipeline's parameters when its file comes before -h")
    p.add_argument("pipeline", nargs="?", help="the pipeline file")
    p.add_argument("--list", nargs="?", const="pipelines", metavar="DIR", help="list the pipelines in DIR (default ./pipelines) with their parameters")
    p.add_argument("params", nargs="*", metavar="key=value", help="pipeline parameters")
    _run_options(p)
    p.add_argument("--engine", choices=("threads", "ray"), default="threads",
                   help="threads: one process (default); ray: the input in segments run in parallel on Ray, joined into one output")
    p.add_argument("--segments", type=at_least(1, int), metavar="N", help="with --engine ray: how many segments (default: the cluster's CPUs)")
    p.add_argument("--overlap", type=at_least(0, int), metavar="FRAMES",
                   help="with --engine ray: frames of context beyond each segment's ends (default: the nodes' declared lookahead, at most 90)")
    _ray_options(p)
    p.set_defaults(handler=_cmd_run)

    p = sub.add_parser("batch", help="run many pipelines as Ray tasks", description="Run the pipeline runs a jobs file lists as Ray tasks, "
                       "on this machine or a Ray cluster. Exit code 0: every job done; 1: some failed (the report names them); "
                       "2: a bad jobs file or pipeline (nothing ran); 130: interrupted.")
    p.add_argument("jobs", help="the jobs file (YAML: jobs: [{pipeline: FILE, params: {...}}, ...])")
    p.add_argument("--report", metavar="FILE", help="write every job's outcome as JSON")
    _ray_options(p)
    _common(p)
    p.set_defaults(handler=_cmd_batch)

    p = sub.add_parser("launch", help="run a one-line pipeline", description='Run a one-line pipeline, e.g. "decoder location=in.mp4 ! encoder location=out.mp4".')
    p.add_argument("description", nargs="+", help="nodes joined by '!'")
    _run_options(p)
    p.set_defaults(handler=_cmd_launch)

    p = sub.add_parser("replay", help="run a recorded live run again, offline, with the same output frames",
                       description="Run a recorded live run (record=DIR) again from its recorded frames and drops; files it wrote "
                                   "go to DIR/replay/ unless NODE.PROPERTY=VALUE says otherwise. Exit 1 if the frames reaching "
                                   "the sinks differ from the recording's.")
    p.add_argument("folder", help="the recording's folder")
    p.add_argument("overrides", nargs="*", metavar="node.property=value", help="change a node's property for the replay")
    p.add_argument("--stats", action="store_true", help="print a per-node table at the end")
    _common(p)
    p.set_defaults(handler=_cmd_replay)

    p = sub.add_parser("inspect", help="list nodes, or describe one", description="List every node, or show one node's pads, caps, properties and latency.")
    p.add_argument("node", nargs="?", help="a node type")
    _common(p)
    p.set_defaults(handler=_cmd_inspect)

    p = sub.add_parser("graph", help="draw a pipeline as Graphviz DOT/SVG/PNG",
                       description="Write a pipeline's graph, from a pipeline file or (--launch) a launch line; .svg/.png need Graphviz's dot.")
    p.add_argument("pipeline", nargs="?", help="the pipeline file")
    p.add_argument("params", nargs="*", metavar="key=value", help="pipeline parameters")
    p.add_argument("--launch", metavar="DESCRIPTION", help="draw this launch line instead of a pipeline file")
    p.add_argument("-o", "--output", required=True, help="output file (.dot, .svg or .png)")
    _common(p)
    p.set_defaults(handler=_cmd_graph)

    for ep in commands:
        try:
            setup = ep.load()
        except ImportError as exc:  # the plugin's libraries are missing: the rest still works
            _warn_unavailable(plugin_name(ep), missing_module(exc))
            continue
        setup(sub)
    return parser


def _warn_unavailable(plugin: str, why: str) -> None:
    """Say once that an installed plugin is not loaded, and why."""
    if plugin not in _STATE["warned"]:
        _STATE["warned"].add(plugin)
        print(f"warning: plugin {plugin} is not loaded: it {why}; its nodes and commands are unavailable", file=sys.stderr)


def _setup_logging(args: argparse.Namespace) -> None:
    verbose, quiet = getattr(args, "verbose", False), getattr(args, "quiet", False)
    level = logging.DEBUG if verbose else (logging.ERROR if quiet else logging.WARNING)
    logging.basicConfig(level=level, format="%(name)s: %(message)s", stream=sys.stderr)
    warnings.showwarning = _log_warning


def _log_warning(message: Warning | str, category: type[Warning], filename: str, lineno: int, file: Any = None,
                 line: str | None = None) -> None:
    """Python warnings (numpy's RuntimeWarnings, say) as one debug line each, shown with
    ``-v`` only: what a node means to say it posts on the bus."""
    logging.getLogger("streamreen.warnings").debug("%s: %s (%s:%s)", category.__name__, message, filename, lineno)


def _verbosity(args: argparse.Namespace) -> int:
    return 0 if args.quiet else (2 if args.verbose else 1)


def _registry(args: argparse.Namespace) -> Registry:
    registry = default_registry(args.plugin_path)
    for plugin, why in registry.unavailable.items():
        _warn_unavailable(plugin, why)
    return registry


def _params(items: Sequence[str]) -> dict[str, str]:
    params = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise PipelineError(f"parameters are key=value, found {item!r}")
        params[key] = value
    return params


def run_graph_cli(graph: Graph, *, verbosity: int = 1, stats: bool = False, queue_size: int | None = None,
                  report: str | None = None, record: str | None = None, replay: Recording | None = None) -> int:
    """Run a validated graph the way ``streamreen run`` does and return its exit code.

    Progress or a live status line on stderr (``verbosity`` 0 errors only, 1 normal, 2 also
    tracebacks and drops), Ctrl-C or SIGTERM ending the streams so the outputs are finished
    and playable (a second one aborts), the per-node table with ``stats``, the nodes'
    reports written to ``report``, a live run recorded into ``record`` (default: the
    pipeline file's own ``record``), or ``replay`` checked against its recording (1 if the
    frames differ). Exit codes as for the CLI: 0, 1 (a node failed), 130.
    The latency budget is the one the graph was built with (``--max-latency`` goes to
    :func:`load_pipeline`).
    """
    pipeline = Pipeline(graph, queue_size=queue_size, record=record or graph.record, replay=replay)
    for node in graph.nodes.values():
        node.reporting = bool(report)
    console = Console(verbosity)
    pipeline.bus.subscribe(console)
    signals = {"count": 0}

    def on_signal(signum: int, _frame: object) -> None:
        signals["count"] += 1
        if signals["count"] == 1:
            _info(console, "interrupted: ending the streams and finishing the outputs (again to abort)")
            pipeline.request_stop()
        else:
            pipeline.abort()

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        run = pipeline.run()
    except NodeError as exc:
        console.close()
        if stats and getattr(exc, "report", None) is not None:
            print(exc.report.table(), file=sys.stderr)
        if verbosity < 2:
            print("(run with -v for the traceback)", file=sys.stderr)
        return EXIT_FAILURE
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        console.close()
    if stats:
        print(run.table(), file=sys.stderr)
    if report:
        write_reports(graph, report)
        if verbosity:
            print(f"wrote {report}", file=sys.stderr)
    if verbosity:
        fps = sum(n.frames_in for n in run.nodes if not graph.nodes[n.name].outputs) / max(run.elapsed, 1e-9)
        state = "interrupted" if run.interrupted else "done"
        dropped = f", {run.dropped} frames dropped" if run.dropped else ""
        print(f"{state} in {run.elapsed:.1f} s ({fps:.1f} frames/s at the sinks{dropped})", file=sys.stderr)
    if run.interrupted:
        return EXIT_INTERRUPTED
    return EXIT_FAILURE if pipeline.replay_differs else EXIT_OK


def _run_settings(args: argparse.Namespace) -> dict[str, Any]:
    return {"verbosity": _verbosity(args), "stats": args.stats, "queue_size": args.queue_size, "report": args.report,
            "record": args.record}


def write_reports(graph: Graph, path: str) -> None:
    """Write the reports of the graph's nodes to ``path`` (atomically)."""
    reports = {name: r for name, node in graph.nodes.items() if (r := node.report()) is not None}
    data = next(iter(reports.values())) if len(reports) == 1 else reports
    write_atomic(path, json.dumps(data, indent=1, default=str))


def _info(console: Console, text: str) -> None:
    console(Message("info", text))


def _check_report_folder(args: argparse.Namespace) -> None:
    if args.report:
        try:
            check_output_folder(args.report, "--report")
        except ValueError as exc:
            raise PipelineError(str(exc)) from None


def _check_report_clash(args: argparse.Namespace, graph: Graph) -> None:
    if not args.report:
        return
    for mode, path, node, _ in graph.files():
        if os.path.realpath(path) == os.path.realpath(args.report):
            raise PipelineError(f"--report {args.report} is the file node '{node}' {mode}s")


def list_pipelines(folder: str) -> int:
    """Print every pipeline file in ``folder`` with its description and parameters."""
    if Path(folder).is_file():
        print(f"error: --list takes a folder; {folder} is a file (run it: streamreen run {folder})", file=sys.stderr)
        return EXIT_USAGE
    paths = sorted(Path(folder).glob("*.yaml"))
    if not paths:
        print(f"error: no pipeline files (*.yaml) in {folder}", file=sys.stderr)
        return EXIT_USAGE
    return max(describe_pipeline(path) for path in paths)


def describe_pipeline(path: Path) -> int:
    """Print one pipeline file's description and parameters; EXIT_USAGE if it cannot be read."""
    from ._yaml_loader import load_yaml

    try:
        spec = load_yaml(path)
    except PipelineError as exc:
        for problem in exc.problems:
            print(f"error: {problem}", file=sys.stderr)
        return EXIT_USAGE
    print(f"{path}\n  {spec.description or '(no description)'}")
    for param in spec.params.values():
        default = "required" if param.required else f"default {shown_value(param.default)}"
        print(f"    {param.name}=...  {param.help} ({default})")
    return EXIT_OK


def _cmd_run(args: argparse.Namespace) -> int:
    if args.list:
        return list_pipelines(args.list)
    if not args.pipeline:
        raise PipelineError("streamreen run needs a pipeline file (or --list)")
    if args.engine == "ray":
        return _run_split(args)
    if args.address or args.workers or args.segments or args.overlap is not None:
        raise PipelineError("--address, --workers, --segments and --overlap go with --engine ray")
    _check_report_folder(args)
    graph = load_pipeline(args.pipeline, _params(args.params), registry=_registry(args), max_latency_ms=args.max_latency_ms)
    _check_report_clash(args, graph)
    return run_graph_cli(graph, **_run_settings(args))


def _run_split(args: argparse.Namespace) -> int:
    from ._split import run_split

    if args.report or args.stats or args.max_latency_ms is not None or args.queue_size:
        raise PipelineError("--engine ray runs the pipeline in pieces: --report, --stats, --max-latency and --queue-size are not supported with it")
    return run_split(args.pipeline, _params(args.params), registry=_registry(args), plugin_path=args.plugin_path,
                     address=args.address, workers=args.workers, segments=args.segments, overlap=args.overlap,
                     verbosity=_verbosity(args))


def _cmd_batch(args: argparse.Namespace) -> int:
    from ._batch import run_batch

    _check_report_folder(args)
    return run_batch(args.jobs, registry=_registry(args), plugin_path=args.plugin_path, address=args.address,
                     workers=args.workers, report=args.report, verbosity=_verbosity(args))


def _launch_line(pieces: Sequence[str]) -> str:
    """The launch line from the command's arguments, which the shell has already unquoted:
    an argument that is one ``key=value`` whose value holds spaces (``location="my clip.mp4"``
    typed without quoting the whole line) is quoted again."""
    def piece(text: str) -> str:
        key, _, value = text.partition("=")
        quote = value and re.fullmatch(r"[A-Za-z_][\w-]*", key) and not looks_like_caps(text) and any(c.isspace() or c in "'\"!()" for c in value)
        return f"{key}={shlex.quote(value)}" if quote else text

    return " ".join(piece(p) for p in pieces)


def _cmd_launch(args: argparse.Namespace) -> int:
    _check_report_folder(args)
    graph = launch_pipeline(_launch_line(args.description), registry=_registry(args), max_latency_ms=args.max_latency_ms)
    _check_report_clash(args, graph)
    return run_graph_cli(graph, **_run_settings(args))


def _cmd_replay(args: argparse.Namespace) -> int:
    recording = Recording(args.folder)
    graph = recording.graph(_registry(args), _params(args.overrides))
    return run_graph_cli(graph, verbosity=_verbosity(args), stats=args.stats, replay=recording)


def _cmd_graph(args: argparse.Namespace) -> int:
    if (args.launch is None) == (args.pipeline is None):
        raise PipelineError("streamreen graph needs a pipeline file or --launch DESCRIPTION (one of them)")
    if args.launch is not None:
        graph = launch_pipeline(args.launch, registry=_registry(args))
    else:
        graph = load_pipeline(args.pipeline, _params(args.params), registry=_registry(args))
    try:
        check_output_folder(args.output, "--output")
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    try:
        path = write_graph(graph, args.output)
    except FileNotFoundError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:
        print(f"error: cannot write {args.output}: {exc}", file=sys.stderr)
        return EXIT_USAGE
    if not args.quiet:
        print(f"wrote {path}", file=sys.stderr)
    return EXIT_OK


def describe_node(registry: Registry, type_name: str) -> str:
    """What ``streamreen inspect NODE`` prints."""
    cls = registry.get(type_name)
    lines = [f"{cls.type_name}: {cls.summary()}", f"  from {registry.origin(type_name)}"]
    body = (cls.__doc__ or "").strip().splitlines()[1:]
    text = "\n".join(line.strip() for line in body).strip()
    if text:
        lines += ["", *("  " + line for line in text.splitlines())]
    lines.append("")
    lines.append("Pad templates:")
    for pad, caps in cls.inputs.items():
        lines.append(f"  {pad:<12} {'input':<7} {_presence(pad):<11} {caps.describe()}")
    for pad, caps in cls.outputs.items():
        extra = " (may feed several links)" if cls.fan_out else ""
        provides = f" + meta {','.join(sorted(cls.provides))}" if cls.provides else ""
        lines.append(f"  {pad:<12} {'output':<7} {_presence(pad):<11} {caps.describe()}{provides}{extra}")
    lines.append("")
    lines.append("Properties:")
    infos = prop_infos(cls.Props)
    if not infos:
        lines.append("  (none)")
    for info in infos:
        default = "required" if info.required else f"default {info.default!r}"
        bounds = []
        if info.min is not None:
            bounds.append(f">= {info.min:g}")
        if info.max is not None:
            bounds.append(f"<= {info.max:g}")
        if info.choices:
            bounds.append("one of " + ", ".join(map(str, info.choices)))
        if info.file:
            bounds.append(f"a file it {info.file}s")
        extra = f"; {'; '.join(bounds)}" if bounds else ""
        lines.append(f"  {info.name} ({info.type_name}, {default}{extra})")
        lines.append(f"      {info.doc}")
    lines.append("")
    node = cls() if not any(i.required for i in infos) else None
    if node is not None:
        lines.append(f"Latency: lookahead {node.lookahead()} frames with default properties")
    else:
        lines.append("Latency: depends on the properties")
    return "\n".join(lines)


def _presence(pad: str) -> str:
    """``always`` for a pad every node of the type has, ``on request`` for a template
    (``sink_%u``) that gives each link its own pad."""
    return "on request" if pad.endswith("_%u") else "always"


def _cmd_inspect(args: argparse.Namespace) -> int:
    registry = _registry(args)
    if args.node:
        try:
            print(describe_node(registry, args.node))
        except LookupError as exc:
            print(f"error: {exc.args[0]}", file=sys.stderr)
            return EXIT_USAGE
        return EXIT_OK
    width = max((len(n) for n in registry.names()), default=0)
    for name in registry.names():
        print(f"{name:<{width}}  {registry.get(name).summary()}")
    return EXIT_OK


_STATE: dict[str, Any] = {"interrupted_outside_a_run": False, "warned": set()}


def entry() -> None:
    """The ``streamreen`` console script: :func:`main`, then exit with its code.

    A Ctrl-C that lands while the plugins' libraries are still loading can leave one of
    them half-initialized, and the interpreter's teardown then hung (2 of about 400 runs,
    the signal 0.67-0.74 s after the start). Nothing is open or running at that point, so
    the process leaves at once instead.
    """
    code = main()
    if _STATE["interrupted_outside_a_run"]:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``streamreen`` command; returns the exit code."""
    restore_interrupt()
    try:
        return _main(argv)
    except KeyboardInterrupt:  # before a run's own handlers were in place (start-up)
        print("interrupted", file=sys.stderr)
        _STATE["interrupted_outside_a_run"] = True
        return EXIT_INTERRUPTED


def _main(argv: Sequence[str] | None) -> int:
    try:
        commands = list(importlib.metadata.entry_points(group=COMMAND_GROUP))
        parser = build_parser(commands)
    except Exception as exc:
        print(f"error: cannot load a command plugin: {exc}", file=sys.stderr)
        return EXIT_USAGE
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0) and EXIT_USAGE
    _setup_logging(args)
    try:
        return int(args.handler(args))
    except PipelineError as exc:
        for problem in exc.problems:
            print(f"error: {problem}", file=sys.stderr)
        return EXIT_USAGE
    except (PluginError, StreamreenError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE if isinstance(exc, (PluginError, ValueError)) else EXIT_FAILURE
    except BrokenPipeError:  # output piped into e.g. head, which stopped reading
        sys.stderr.close()
        return EXIT_OK
    except OSError as exc:
        if getattr(args, "verbose", False):
            raise
        where = f" {exc.filename}" if getattr(exc, "filename", None) else ""
        print(f"error:{where} {exc.strerror or exc} (run with -v for the traceback)", file=sys.stderr)
        return EXIT_FAILURE


if __name__ == "__main__":
    sys.exit(main())
