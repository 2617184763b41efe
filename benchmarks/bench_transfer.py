"""Transfer benchmark (issue 5): warper plus blender per frame, on one core.

    python benchmarks/bench_transfer.py [--source d3.mp4] [--target d12.mp4] [--frames 150] [--repeat 3] [--glasses auto] [--lips actor] [--eyelids actor] [--irises actor] [--mouth actor] [--align flow] [--sockets 0.5] [--detail 1] [--highlights 1] [--blend poisson]

Runs tracking and matching once, then times the warper and the blender over the same frames
with OpenCV and BLAS held to one thread, ``--repeat`` times (the best run counts: the VM's
timings swing by tens of percent between runs), reporting CPU seconds per frame and the
size of the faces. Exits non-zero when the 10 ms target is missed.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from streamreen.testing import caps_of, run_graph  # noqa: E402
from streamreen_face.transfer.nodes import Blender, Warper  # noqa: E402

VIDEOS = Path(__file__).resolve().parents[2] / "shared" / "data" / "videos"


def timed(node, frames) -> tuple[float, list]:
    """CPU seconds per frame of ``node`` over ``frames`` (start/stop excluded)."""
    node.in_caps = {"sink": caps_of(frames)}
    node.out_caps = node.configure(node.in_caps)
    node.start()
    out: list = []
    try:
        t0 = time.process_time()
        for f in frames:
            result = node.process(f, "sink")
            out += [result] if hasattr(result, "image") else list(result or [])
        out += list(node.flush() or [])
        return (time.process_time() - t0) / len(frames), out
    finally:
        node.stop()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--source", default="d3.mp4")
    parser.add_argument("--target", default="d12.mp4", help="default: the 512x512 clip whose face is nearest the issue's 200 px (209)")
    parser.add_argument("--frames", type=int, default=150)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--glasses", default="auto", help="the warper's glasses property (ignore: no rims looked for)")
    parser.add_argument("--lips", default="actor", help="the warper's lips property (paper: the shape transfer's lip gap)")
    parser.add_argument("--eyelids", default="actor", help="the warper's eyelids property (paper: the shape transfer's lids)")
    parser.add_argument("--irises", default="actor", help="the warper's irises property (paper: the selected frames' irises)")
    parser.add_argument("--sockets", type=float, default=0.5, help="the blender's sockets property (0: the user's own eye-socket shading)")
    parser.add_argument("--detail", type=float, default=1.0, help="the blender's detail property (0: the user's fine detail as it is)")
    parser.add_argument("--mouth", default="actor", help="the warper's mouth property (user: the selected source frame's mouth interior)")
    parser.add_argument("--highlights", type=float, default=1.0, help="the blender's highlights property (0: the Poisson solve's brightness as it is)")
    parser.add_argument("--align", default="flow", help="the warper's align property (landmarks: the source frames mixed as warped)")
    parser.add_argument("--blend", default="poisson", help="the blender's blend property (multiband: the colour-statistics transfer and pyramid blend)")
    args = parser.parse_args()
    source, target = VIDEOS / args.source, VIDEOS / args.target
    if not target.is_file():
        print(f"no footage at {VIDEOS}", file=sys.stderr)
        return 2
    cv2.setNumThreads(1)
    matched = run_graph(f"decoder location={target} max_frames={args.frames} ! tracker ! features source={source} "
                        f"! clusterer window=15 ! matcher source={source} ! listsink", timeout=3600)["out"]
    runs = []
    for _ in range(args.repeat):
        warp_s, warped = timed(Warper(Warper.Props(source=str(source), glasses=args.glasses, lips=args.lips, eyelids=args.eyelids, irises=args.irises, mouth=args.mouth, align=args.align)), matched)
        blend_s, _ = timed(Blender(Blender.Props(sockets=args.sockets, detail=args.detail, highlights=args.highlights, blend=args.blend)), warped)
        runs.append((warp_s + blend_s, warp_s, blend_s))
    total, warp_s, blend_s = min(runs)
    sizes = [np.ptp(f.meta["landmarks"][:, 0]) for f in matched if f.meta.get("landmarks") is not None]
    print(f"{args.source} onto {args.target}, {len(matched)} frames {matched[0].image.shape[1]}x{matched[0].image.shape[0]}, "
          f"face width (landmarks) median {np.median(sizes):.0f} px, glasses={args.glasses}, lips={args.lips}, eyelids={args.eyelids}, irises={args.irises}, mouth={args.mouth}, align={args.align}, sockets={args.sockets}, detail={args.detail}, highlights={args.highlights}, blend={args.blend}, one thread:")
    print(f"  warper {1e3 * warp_s:.2f} ms/frame, blender {1e3 * blend_s:.2f} ms/frame, together {1e3 * total:.2f} (target <= 10; best of {args.repeat}, "
          f"worst {1e3 * max(runs)[0]:.2f})")
    return 0 if total <= 0.010 else 1


if __name__ == "__main__":
    sys.exit(main())
