"""``streamreen bench``: reenactment throughput against ``decoder ! encoder`` on the same
file, the speed-up from threads, and live-mode latency and drops, in one process."""

from __future__ import annotations

import argparse
import shlex
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from streamreen import at_least

from ..match.nodes import REGION_MODES
from ..transfer.face import SEAMS

EXIT_OK, EXIT_USAGE = 0, 2


def setup(subparsers) -> None:
    """Add the ``bench`` sub-command."""
    p = subparsers.add_parser("bench", help="measure reenactment speed and live latency",
                              description="File-mode frames per second of the reenactment against decoder ! encoder on the same "
                                          "target, the speed-up over a single-threaded run, and live-mode latency and drops.")
    p.add_argument("--source", help="the user's source video (default: a built-in 10 s performance)")
    p.add_argument("--target", help="the target video (default: a built-in 512x512 performance)")
    p.add_argument("--live-seconds", type=at_least(1.0), default=60.0, help="length of the live run (the target looped, 640x480 at 30 fps)")
    p.add_argument("--window", type=at_least(1, int), default=6, help="clustering window of the live run (live.yaml's)")
    p.add_argument("--wait", type=at_least(1, int), default=2, help="frames the live run's warper waits for the next cluster's selection (live.yaml's)")
    p.add_argument("--seam", choices=SEAMS, default="paper", help="the live run's warper seam (live.yaml's)")
    p.add_argument("--regions", choices=REGION_MODES, default="whole", help="the live run's matcher regions (live.yaml's)")
    p.add_argument("--max-latency", type=at_least(1.0), default=600.0, help="live latency budget in ms")
    p.add_argument("--skip-live", action="store_true", help="file mode only")
    p.add_argument("--skip-single", action="store_true", help="no single-threaded run")
    p.set_defaults(handler=bench)


def _builtin(folder: Path) -> tuple[Path, Path]:
    from .commands import demo_performances, write_video

    source_frames, target_frames = demo_performances(10.0, fps=30)
    while len(source_frames) < 300:  # a 10 s source
        source_frames += source_frames[::-1]
    source, target = folder / "source.mp4", folder / "target.mp4"
    write_video(source, source_frames[:300], 30)
    write_video(target, target_frames, 30)
    return source, target


def _live_clip(target: Path, folder: Path) -> Path:
    """The target as 640x480 at 30 fps (scaled to 480 high, padded to 640 wide)."""
    from .commands import write_video
    from .evaluate import decode

    frames = []
    for im in decode(target):
        h, w = im.shape[:2]
        scaled = cv2.resize(im, (round(w * 480 / h), 480), interpolation=cv2.INTER_AREA)[:, :640]
        canvas = np.full((480, 640, 3), 30, np.uint8)
        x = (640 - scaled.shape[1]) // 2
        canvas[:, x : x + scaled.shape[1]] = scaled
        frames.append(canvas)
    path = folder / "live.mp4"
    write_video(path, frames, 30)
    return path


def _run(line: str, **options):
    from streamreen import Pipeline, launch_pipeline

    pipeline = Pipeline(launch_pipeline(line), **options)
    t0 = time.perf_counter()
    report = pipeline.run()
    return report, time.perf_counter() - t0


def bench(args: argparse.Namespace) -> int:
    from ..srcdb.build import open_database
    from .evaluate import decode

    q = shlex.quote
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        if bool(args.source) != bool(args.target):
            print("error: give both --source and --target, or neither", file=sys.stderr)
            return EXIT_USAGE
        for path in (args.source, args.target):
            if path and not Path(path).is_file():
                print(f"error: file not found: {path}", file=sys.stderr)
                return EXIT_USAGE
        if args.source:
            source, target = Path(args.source), Path(args.target)
        else:
            print("making the built-in performances...", file=sys.stderr)
            source, target = _builtin(folder)
        db = folder / "source.srcdb"
        open_database(str(db), str(source))  # built once, outside the timings
        frames = len(decode(target))
        h, w = decode(target)[0].shape[:2]
        reenact = (f"decoder location={q(str(target))} ! tracker ! features db={q(str(db))} ! clusterer ! matcher db={q(str(db))} "
                   f"! warper db={q(str(db))} ! blender ! encoder synthetic=true location={q(str(folder / 'out.mp4'))}")
        _, base_s = _run(f"decoder location={q(str(target))} ! encoder location={q(str(folder / 'copy.mp4'))}")
        report, re_s = _run(reenact)
        base_fps, re_fps = frames / base_s, frames / re_s
        print(f"file mode, {target.name} {w}x{h}, {frames} frames, source {source.name}:")
        print(f"  decoder ! encoder   {base_fps:7.1f} fps")
        print(f"  reenactment         {re_fps:7.1f} fps   ratio {re_fps / base_fps:.2f}")
        print(report.table())
        if not args.skip_single:
            _, single_s = _run(reenact, single_thread=True)
            print(f"  single-threaded     {frames / single_s:7.1f} fps   speed-up from threads x{single_s / re_s:.2f}")
        if not args.skip_live:
            clip = _live_clip(target, folder)
            loops = max(1, int(np.ceil(args.live_seconds * 30 / frames)))
            live = (f"decoder location={q(str(clip))} live=true loop={loops} max_frames={int(args.live_seconds * 30)} ! tracker mode=causal "
                    f"! features db={q(str(db))} ! clusterer window={args.window} ! matcher db={q(str(db))} regions={args.regions} "
                    f"! warper db={q(str(db))} wait={args.wait} seam={args.seam} ! blender ! encoder synthetic=true location={q(str(folder / 'live-out.mp4'))}")
            report, _ = _run(live, max_latency_ms=args.max_latency)
            p50, p95, mx = report.latency_ms()
            total = report.nodes[0].frames_out
            print(f"live mode, 640x480 at 30 fps, {total} frames ({total / 30:.0f} s), window {args.window}, wait {args.wait}, seam {args.seam}, regions {args.regions}, budget {args.max_latency:.0f} ms:")
            print(f"  latency p50 {p50:.0f} ms, p95 {p95:.0f} ms, max {mx:.0f} ms; dropped {report.dropped} "
                  f"({100 * report.dropped / max(total, 1):.2f}%); declared lookahead {report.declared_latency_ms:.0f} ms")
            print(report.table())
    return EXIT_OK
