"""Core benchmarks (issue 2): framework overhead, decode-encode throughput, live latency.

    python benchmarks/bench_core.py [--video FILE] [--frames N]

Prints the figures; exits non-zero when a target is missed. Timings are wall-clock on this
machine, so run it on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from fractions import Fraction
from pathlib import Path

import av
import numpy as np

from streamreen import Frame, Pipeline, launch_pipeline
from streamreen.testing import run_graph

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_VIDEO = ROOT.parent / "shared" / "data" / "videos" / "d3.mp4"


def overhead(frames: int, chain: int) -> float:
    """Microseconds a node adds per frame: (time with `chain` identities - time without) / chain / frames."""
    image = np.zeros((480, 640, 3), np.uint8)
    source = [Frame(image, i, i, Fraction(1, 30)) for i in range(frames)]

    def timed(n: int) -> float:
        best = float("inf")
        for _ in range(3):
            t0 = time.perf_counter()
            out = run_graph("listsrc ! " + "identity ! " * n + "listsink", {"src": source})
            best = min(best, time.perf_counter() - t0)
            assert len(out["out"]) == frames
        return best

    base, full = timed(0), timed(chain)
    return (full - base) / chain / frames * 1e6


def plain_pyav(video: Path, out: Path) -> float:
    """Frames per second of a plain PyAV loop doing the framework's work: decode, to RGB
    numpy, back to a frame, encode with the encoder node's settings."""
    t0 = time.perf_counter()
    n = 0
    with av.open(str(video)) as src, av.open(str(out), "w", format="mp4") as dst:
        vin = src.streams.video[0]
        vin.thread_type = "AUTO"
        vout = dst.add_stream("libx264", rate=vin.average_rate, options={"crf": "20", "preset": "veryfast"})
        vout.width, vout.height, vout.pix_fmt = vin.codec_context.width, vin.codec_context.height, "yuv420p"
        vout.codec_context.time_base = vin.time_base
        for frame in src.decode(vin):
            image = frame.to_ndarray(format="rgb24")
            new = av.VideoFrame.from_ndarray(image, format="rgb24")
            new.pts, new.time_base = frame.pts, vin.time_base
            for packet in vout.encode(new):
                dst.mux(packet)
            n += 1
        for packet in vout.encode(None):
            dst.mux(packet)
    return n / (time.perf_counter() - t0)


def framework(video: Path, out: Path) -> float:
    """Frames per second of ``decoder ! encoder`` (audio off, as in the plain loop)."""
    t0 = time.perf_counter()
    report = Pipeline(launch_pipeline(f"decoder location={video} ! encoder location={out} audio=false")).run()
    return report.nodes[-1].frames_in / (time.perf_counter() - t0)


def live(video: Path, extra: str, budget: float) -> tuple[tuple[float, float, float], int, int]:
    graph = launch_pipeline(f"decoder location={video} live=true max_frames=300 ! {extra}identity sleep=50 ! nullsink")
    report = Pipeline(graph, max_latency_ms=budget).run()
    return report.latency_ms(), report.dropped, report.nodes[-1].frames_in


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--video", type=Path, default=DEFAULT_VIDEO, help="clip for the decode/encode and live runs")
    parser.add_argument("--frames", type=int, default=2000, help="frames for the overhead run")
    args = parser.parse_args()
    if not args.video.is_file():
        print(f"no clip at {args.video}; pass --video", file=sys.stderr)
        return 2
    ok = True

    us = overhead(args.frames, 20)
    print(f"overhead: {us:.1f} us per node per frame (20 identity nodes, 640x480, {args.frames} frames; target <= 50)")
    ok &= us <= 50

    with tempfile.TemporaryDirectory() as tmp:
        rates_plain, rates_fw = [], []
        for i in range(3):  # interleaved, best of three each
            rates_plain.append(plain_pyav(args.video, Path(tmp) / f"plain{i}.mp4"))
            rates_fw.append(framework(args.video, Path(tmp) / f"fw{i}.mp4"))
        plain, fw = max(rates_plain), max(rates_fw)
    ratio = fw / plain
    print(f"decode+encode: plain PyAV {plain:.1f} fps, decoder ! encoder {fw:.1f} fps, ratio {ratio:.2f} ({args.video.name}; target >= 0.90)")
    ok &= ratio >= 0.90

    budget = 500.0
    (p50, p95, mx), dropped, delivered = live(args.video, "", budget)
    print(f"live, default policy: 30 fps into a 50 ms node: latency p50 {p50:.0f} / p95 {p95:.0f} / max {mx:.0f} ms, "
          f"{dropped} dropped, {delivered} delivered (budget {budget:.0f} ms; target p95 < budget)")
    ok &= p95 < budget
    (p50, p95, mx), dropped, delivered = live(args.video, "queue leaky=block max_size=1000 ! ", 1e6)
    print(f"live, lossless queue for contrast: latency p50 {p50:.0f} / p95 {p95:.0f} / max {mx:.0f} ms, {dropped} dropped, {delivered} delivered")
    print("all targets met" if ok else "TARGET MISSED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
