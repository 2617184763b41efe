"""Live latency and drops for one choice of the live settings (issue 24).

    python benchmarks/live_settings.py DB CLIP [--window 6] [--wait 2] [--seam paper] [--regions whole]
                                               [--queue 2] [--seconds 30] [--seam-iod 0]

Plays CLIP (made 640x480 by ``streamreen bench``'s ``_live_clip`` when it is not) at 30 fps
as a camera through the live reenactment with the user database DB, budget 600 ms, and
prints latency p50/p95/max, drops and the per-node table. Run it on an idle machine: other
work on the two cores shows up as drops.
"""

from __future__ import annotations

import argparse
import shlex
import tempfile
from pathlib import Path

from streamreen import Pipeline, launch_pipeline


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("db")
    parser.add_argument("clip")
    parser.add_argument("--window", type=int, default=6)
    parser.add_argument("--wait", type=int, default=2)
    parser.add_argument("--seam", default="paper")
    parser.add_argument("--seam-iod", type=float, default=0.0)
    parser.add_argument("--regions", default="whole")
    parser.add_argument("--queue", type=int, default=2)
    parser.add_argument("--seconds", type=int, default=30)
    args = parser.parse_args()
    q = shlex.quote
    with tempfile.TemporaryDirectory() as tmp:
        clip = Path(args.clip)
        import av

        with av.open(str(clip)) as container:
            stream = container.streams.video[0]
            size = (stream.codec_context.width, stream.codec_context.height)
        if size != (640, 480):
            from streamreen_face.app.bench import _live_clip

            clip = _live_clip(clip, Path(tmp))
        line = (f"decoder location={q(str(clip))} live=true loop=20 max_frames={args.seconds * 30} ! tracker mode=causal "
                f"! features db={q(args.db)} ! clusterer window={args.window} ! matcher db={q(args.db)} regions={args.regions} "
                f"! warper db={q(args.db)} wait={args.wait} seam={args.seam} seam_iod={args.seam_iod} ! blender "
                f"! encoder synthetic=true location={q(str(Path(tmp) / 'out.mp4'))}")
        report = Pipeline(launch_pipeline(line), max_latency_ms=600, queue_size=args.queue).run()
    p50, p95, mx = report.latency_ms()
    print(f"window {args.window}, wait {args.wait}, seam {args.seam} (seam_iod {args.seam_iod:g}), regions {args.regions}, "
          f"queue {args.queue}: p50 {p50:.0f} ms, p95 {p95:.0f} ms, max {mx:.0f} ms; dropped {report.dropped} of "
          f"{args.seconds * 30}; declared {report.declared_latency_ms:.0f} ms")
    print(report.table())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
