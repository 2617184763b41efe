"""Endurance (issue 24): live-file.yaml on a looped clip for a long time, and Ctrl-C at random
moments under CPU-bound load.

    python benchmarks/soak.py [--minutes 30] [--interrupts 200] [--source S.mp4] [--target T.mp4]
                              [--preview [--vcam /dev/videoN]] [--out DIR]

1. Endurance: the target played live in a loop through ``pipelines/live-file.yaml`` (with
   ``--preview`` also into a ``webview`` that a headless Chromium watches, and with ``--vcam
   DEVICE`` into a ``vcamsink``) for ``--minutes``;
   resident memory, latency p95 (over the last 100 frames), drops and each node's median
   time per frame (over its last 100) are sampled every 10 s.
   Targets: memory grows at most 5% after the first minute, the p95 of the last minute is
   within 10% of the second minute's, no frame dropped after the first minute.
2. Interrupts: ``--interrupts`` runs of the same pipeline, each sent SIGINT at a random moment
   in its first 10 s (start-up included) while two CPU-bound loops compete for the cores.
   Target: every run ends within 15 s of the signal.

Prints the figures and exits 1 when a target is missed. The clips default to the shared
footage (d3.mp4 as the user, d10.mp4 as the actor). Run it on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import json
import random
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from streamreen import Pipeline, load_pipeline

ROOT = Path(__file__).resolve().parents[1]
VIDEOS = ROOT.parent / "shared" / "data" / "videos"
LIVE_FILE = ROOT / "pipelines" / "live-file.yaml"
HANG_S = 15.0
SAMPLE_S = 10.0


def rss_kb() -> int:
    """This process's resident memory in KB (Linux)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise RuntimeError("no VmRSS in /proc/self/status")


def node_ms(pipeline: Pipeline, last: int = 100) -> dict[str, float]:
    """Each node's median processing time over its ``last`` frames, in ms: a node that
    slows as the run goes on shows here, where a slower host slows them all."""
    out = {}
    for stats in pipeline.stats():
        recent = stats.times[-last:]
        if recent:
            out[stats.name] = round(1000.0 * statistics.median(recent), 2)
    return out


def build_db(source: Path, folder: Path) -> Path:
    db = folder / "user.srcdb"
    subprocess.run([sys.executable, "-m", "streamreen", "run", str(ROOT / "pipelines" / "source-db.yaml"),
                    f"source={source}", f"db={db}", "-q"], check=True)
    return db


def preview_pipeline(folder: Path, vcam: str | None) -> Path:
    """live-file.yaml with a webview on 127.0.0.1 fed from a drop-oldest branch of the result,
    and with ``vcam`` a vcamsink on that device."""
    import yaml

    spec = yaml.safe_load(LIVE_FILE.read_text())
    spec["nodes"]["out"] = {"type": "tee"}
    spec["nodes"]["view"] = {"type": "webview", "port": 0}
    spec["links"] = ["src -> track -> feat -> cluster -> match -> warp -> blend -> out", "out -> rec",
                     {"from": "out", "to": "view", "policy": "drop-oldest", "size": 2}]
    if vcam:
        spec["nodes"]["call"] = {"type": "vcamsink", "device": vcam}
        spec["links"].append("out -> call")
    path = folder / "live-preview.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def endurance(pipeline_file: Path, params: dict[str, str], minutes: float, browser: bool) -> dict:
    graph = load_pipeline(pipeline_file, params)
    pipeline = Pipeline(graph, max_latency_ms=graph.max_latency_ms)
    result: dict = {}
    thread = threading.Thread(target=lambda: result.setdefault("report", pipeline.run()), daemon=True)
    t0 = time.monotonic()
    thread.start()
    chromium = None
    if browser:
        view = graph.nodes["view"]
        while not hasattr(view, "url") and thread.is_alive():
            time.sleep(0.1)
        binary = shutil.which("chromium")
        if binary:
            chromium = subprocess.Popen([binary, "--headless", "--no-sandbox", "--disable-gpu", view.url],
                                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    samples = []
    try:
        while thread.is_alive() and time.monotonic() - t0 < minutes * 60:
            time.sleep(SAMPLE_S)
            fig = pipeline.figures()
            drops = sum(sum(n["drops"].values()) for n in fig["nodes"])
            p95 = fig["latency_ms"]["p95"] if fig["latency_ms"] else None
            samples.append({"t": round(time.monotonic() - t0, 1), "rss_kb": rss_kb(), "p95_ms": p95, "drops": drops,
                            "done": fig["done"], "by_node": {n["name"]: n["drops"] for n in fig["nodes"] if n["drops"]},
                            "ms_by_node": node_ms(pipeline)})
            print(json.dumps(samples[-1]), flush=True)
    finally:
        pipeline.request_stop()
        thread.join(60)
        if chromium is not None:
            chromium.terminate()
            chromium.wait(10)
    after = [s for s in samples if s["t"] >= 60]
    if len(after) < 2:
        raise SystemExit("the run was too short to compare with its first minute; give --minutes 2 or more")
    second = [s["p95_ms"] for s in after if s["t"] < 120 and s["p95_ms"] is not None]
    last = [s["p95_ms"] for s in samples if s["t"] >= samples[-1]["t"] - 60 and s["p95_ms"] is not None]
    return {
        "minutes": round(samples[-1]["t"] / 60, 2), "frames": samples[-1]["done"],
        "rss_kb_at_1min": after[0]["rss_kb"], "rss_kb_end": samples[-1]["rss_kb"],
        "rss_growth": samples[-1]["rss_kb"] / after[0]["rss_kb"] - 1,
        "p95_ms_minute_2": statistics.median(second), "p95_ms_last_minute": statistics.median(last),
        "p95_drift": statistics.median(last) / statistics.median(second) - 1,
        "drops_first_minute": after[0]["drops"], "drops_after_first_minute": samples[-1]["drops"] - after[0]["drops"],
    }


def as_from_a_terminal() -> None:
    """In the child before it runs: SIGINT as a terminal's foreground job gets it, even where
    this script was started ignoring it (``nohup``, a background job), which the child
    would inherit."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def interrupts(pipeline_file: Path, params: dict[str, str], count: int, seed: int) -> dict:
    rng = random.Random(seed)
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    waits, codes, hangs = [], {}, 0
    try:
        for k in range(count):
            args = [f"{key}={value}" for key, value in params.items()]
            errors = tempfile.TemporaryFile("w+")
            proc = subprocess.Popen([sys.executable, "-m", "streamreen", "run", str(pipeline_file), *args, "-q"],
                                    stdout=subprocess.DEVNULL, stderr=errors, preexec_fn=as_from_a_terminal)
            delay = rng.uniform(0.1, 10.0)
            time.sleep(delay)
            sent = time.monotonic()
            proc.send_signal(signal.SIGINT)
            try:
                code = proc.wait(HANG_S)
            except subprocess.TimeoutExpired:
                hangs += 1
                proc.kill()
                code = proc.wait()
            waits.append(time.monotonic() - sent)
            codes[code] = codes.get(code, 0) + 1
            line = {"run": k, "signal_at_s": round(delay, 2), "exit": code, "wait_s": round(waits[-1], 2)}
            if code not in (0, 130):  # what it said, kept for an exit that an interrupt should not give
                errors.seek(0)
                line["stderr"] = errors.read()[-2000:]
            errors.close()
            print(json.dumps(line), flush=True)
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()
    return {"runs": count, "hangs_over_15s": hangs, "max_wait_s": max(waits), "median_wait_s": statistics.median(waits),
            "exit_codes": codes}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--minutes", type=float, default=30.0, help="length of the endurance run (0: skip it)")
    parser.add_argument("--interrupts", type=int, default=200, help="interrupted runs (0: skip them)")
    parser.add_argument("--source", type=Path, default=VIDEOS / "d3.mp4", help="the user's video (the database is built from it)")
    parser.add_argument("--target", type=Path, default=VIDEOS / "d10.mp4", help="the clip played live in a loop")
    parser.add_argument("--preview", action="store_true", help="also feed a webview that a headless Chromium watches")
    parser.add_argument("--vcam", metavar="DEVICE", help="with --preview, also send to this virtual camera (a v4l2loopback /dev/videoN)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the interrupt moments")
    parser.add_argument("--out", type=Path, help="folder for the database and recordings (default: a temporary one)")
    args = parser.parse_args()
    folder = args.out or Path(tempfile.mkdtemp(prefix="soak-"))
    folder.mkdir(parents=True, exist_ok=True)
    db = build_db(args.source, folder)
    pipeline_file = preview_pipeline(folder, args.vcam) if args.preview else LIVE_FILE
    missed = []
    if args.minutes > 0:
        params = {"db": str(db), "input": str(args.target), "loop": "0", "output": str(folder / "soak.mp4")}
        e = endurance(pipeline_file, params, args.minutes, args.preview)
        print("endurance:", json.dumps(e))
        if e["rss_growth"] > 0.05:
            missed.append(f"memory grew {100 * e['rss_growth']:.1f}% after the first minute (target 5%)")
        if abs(e["p95_drift"]) > 0.10:
            missed.append(f"latency p95 drifted {100 * e['p95_drift']:+.1f}% (target 10%)")
        if e["drops_after_first_minute"]:
            missed.append(f"{e['drops_after_first_minute']} frames dropped after the first minute (target 0)")
    if args.interrupts > 0:
        params = {"db": str(db), "input": str(args.target), "loop": "0", "output": str(folder / "interrupted.mp4")}
        i = interrupts(pipeline_file, params, args.interrupts, args.seed)
        print("interrupts:", json.dumps(i))
        if i["hangs_over_15s"]:
            missed.append(f"{i['hangs_over_15s']} of {i['runs']} interrupted runs took over 15 s to end")
    for line in missed:
        print("missed:", line)
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
