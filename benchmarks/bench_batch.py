"""Scale-out benchmarks (issue 23): ``streamreen batch`` and ``run --engine ray`` against one
process, the per-task overhead, and what that says about 1,000 targets on many machines.

    python benchmarks/bench_batch.py [--videos DIR] [--out FILE.json] [--skip-split]

1. Four reenactments of the shared clips (two sources, two targets each), run one after
   another in this process, then as one batch on a local Ray: the speed-up (target 1.7x on
   2 cores), and the CPU time of the sequential run (its node threads use more than one
   core). Each starts with an empty database cache, so each builds the two databases.
2. The per-task overhead: 40 one-frame pipelines as tasks one at a time, against the same
   in this process; and the driver's validation time per job.
3. A long target (d10.mp4 looped to over 2 minutes) reenacted in one process and with
   ``--engine ray``, both lossless (crf=0) so that only the pipeline's differences show:
   the times, and where and by how much the frames differ (by distance from a seam).
4. The time for 1,000 one-minute targets on 1 to 1,000 machines, from those figures
   (``--project FILE.json`` recomputes it from a saved run's figures).

Prints the figures and writes them as JSON. Wall-clock times: note the machine's load
(printed from /proc/loadavg before and after each part).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

import av
import numpy as np

from streamreen import Console, Pipeline, default_registry, load_pipeline
from streamreen._batch import read_jobs, run_after
from streamreen._dispatch import run_jobs
from streamreen._ray import Job, connected
from streamreen._split import run_split

ROOT = Path(__file__).resolve().parents[1]
REENACT = str(ROOT / "pipelines" / "reenact.yaml")
VIDEOS = ROOT.parent / "shared" / "data" / "videos"
PAIRS = [("d3", "d10"), ("d3", "d12"), ("d10", "d11"), ("d10", "d3")]
LONG_SOURCE, LONG_TARGET, LONG_LOOPS = "d3", "d10", 9


def load() -> str:
    return " ".join(Path("/proc/loadavg").read_text().split()[:3])


def jobs_file(videos: Path, folder: Path) -> Path:
    lines = ["jobs:"]
    for source, target in PAIRS:
        lines.append(f"  - {{pipeline: {REENACT}, params: {{source: {videos / source}.mp4, target: {videos / target}.mp4, "
                     f"output: {folder / f'{source}-{target}.mp4'}}}}}")
    path = folder / "jobs.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


def with_cache(folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    os.environ["STREAMREEN_CACHE"] = str(folder)


def sequential(videos: Path, folder: Path) -> tuple[float, float]:
    """The four jobs one after another in this process (databases kept in memory between):
    (wall-clock seconds, CPU seconds of all its threads)."""
    with_cache(folder / "cache-seq")
    start, cpu = time.perf_counter(), cpu_seconds()
    for source, target in PAIRS:
        params = {"source": f"{videos / source}.mp4", "target": f"{videos / target}.mp4", "output": str(folder / f"seq-{source}-{target}.mp4")}
        Pipeline(load_pipeline(REENACT, params)).run()
    return time.perf_counter() - start, cpu_seconds() - cpu


def cpu_seconds() -> float:
    """User and system CPU time of this process so far, all threads."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def batch(videos: Path, folder: Path) -> dict[str, float]:
    """The four jobs as one batch on a local Ray; Ray's start-up timed apart."""
    with_cache(folder / "cache-batch")
    jobs = read_jobs(str(jobs_file(videos, folder)), default_registry())
    start = time.perf_counter()
    with connected() as ray:
        up = time.perf_counter()
        results, _ = run_jobs(ray, [bj.job for bj in jobs], totals={bj.job.id: bj.frames for bj in jobs}, after=run_after(jobs),
                              console=Console(0), describe=lambda job, result: "")
        done = time.perf_counter()
    failed = [r["error"] for r in results.values() if r["status"] != "done"]
    if failed:
        raise SystemExit(f"batch jobs failed: {failed}")
    return {"ray_start_s": up - start, "jobs_s": done - up, "per_job_s": [round(results[j.job.id]["seconds"], 2) for j in jobs]}


def overhead(folder: Path, count: int = 40) -> dict[str, float]:
    """Milliseconds a task adds to a one-frame pipeline, run one at a time; the driver's
    validation time per job."""
    pipe = folder / "tiny.yaml"
    pipe.write_text("description: one frame\nnodes:\n  src: {type: testsrc, count: 1}\n  out: {type: nullsink}\nlinks:\n  - src -> out\n")
    start = time.perf_counter()
    for _ in range(count):
        Pipeline(load_pipeline(str(pipe))).run()
    local = (time.perf_counter() - start) / count
    jobs = [Job(i, str(pipe)) for i in range(1, count + 1)]
    with connected(workers=1) as ray:
        run_jobs(ray, jobs[:2], totals={}, after={}, console=Console(0), describe=lambda j, r: "", limit=1)  # workers warm
        start = time.perf_counter()
        run_jobs(ray, jobs, totals={}, after={}, console=Console(0), describe=lambda j, r: "", limit=1)
        tasks = (time.perf_counter() - start) / count
    jobs_yaml = folder / "tiny-jobs.yaml"
    jobs_yaml.write_text("jobs:\n" + "".join(f"  - {{pipeline: {pipe}}}\n" for _ in range(count)))
    start = time.perf_counter()
    read_jobs(str(jobs_yaml), default_registry())
    validate = (time.perf_counter() - start) / count
    return {"in_process_ms": 1000 * local, "as_task_ms": 1000 * tasks, "overhead_ms": 1000 * (tasks - local), "validate_ms": 1000 * validate}


def long_target(videos: Path, folder: Path) -> Path:
    path = folder / f"{LONG_TARGET}-x{LONG_LOOPS}.mp4"
    Pipeline(load_pipeline(str(ROOT / "pipelines" / "transcode.yaml"), {"input": f"{videos / LONG_TARGET}.mp4", "output": str(path), "crf": "18"},
                           overrides={"src": {"loop": LONG_LOOPS}})).run()
    return path


def split(videos: Path, folder: Path) -> dict[str, object]:
    """One process against --engine ray on the long target, lossless, and the differences."""
    target = long_target(videos, folder)
    params = {"source": f"{videos / LONG_SOURCE}.mp4", "target": str(target), "crf": "0"}
    with_cache(folder / "cache-long")
    Pipeline(load_pipeline(str(ROOT / "pipelines" / "source-db.yaml"), {"source": params["source"], "db": str(folder / "long.srcdb")})).run()
    params["db"] = str(folder / "long.srcdb")  # both runs read one database: its build is not part of either
    one, many = folder / "long-one.mp4", folder / "long-split.mp4"
    start = time.perf_counter()
    Pipeline(load_pipeline(REENACT, {**params, "output": str(one)})).run()
    one_s = time.perf_counter() - start
    start = time.perf_counter()
    code = run_split(REENACT, {**params, "output": str(many)}, registry=default_registry(), verbosity=1)
    split_s = time.perf_counter() - start
    if code:
        raise SystemExit(f"the split run failed ({code})")
    return {"frames": probe_frames(target), "one_process_s": one_s, "split_s": split_s, **seam_differences(one, many)}


def probe_frames(path: Path) -> int:
    with av.open(str(path)) as c:
        return sum(1 for _ in c.demux(video=0)) - 1


def seam_differences(one: Path, many: Path) -> dict[str, object]:
    """Per frame, whether the two runs' pictures are equal, their largest difference and
    PSNR: how many differ, in which runs of frames (to set beside the seams the split run
    prints), by how much."""
    diffs, psnrs = [], []
    with av.open(str(one)) as a, av.open(str(many)) as b:
        for fa, fb in zip(a.decode(video=0), b.decode(video=0)):
            x, y = fa.to_ndarray(format="rgb24").astype(np.int16), fb.to_ndarray(format="rgb24").astype(np.int16)
            d = np.abs(x - y)
            diffs.append(int(d.max()))
            mse = float((d.astype(np.float64) ** 2).mean())
            psnrs.append(float("inf") if mse == 0 else 10 * np.log10(255.0 ** 2 / mse))
    differing = [i for i, d in enumerate(diffs) if d]
    finite = [p for p in psnrs if np.isfinite(p)]
    return {"compared": len(diffs), "differing_frames": len(differing), "first_differing": differing[:5], "last_differing": differing[-5:],
            "differing_runs": runs(differing), "max_abs_diff": max(diffs, default=0),
            "min_psnr_db": min(finite) if finite else None, "median_psnr_differing_db": float(np.median(finite)) if finite else None}


def runs(indices: list[int]) -> list[list[int]]:
    """Consecutive indices as [first, last] runs."""
    out: list[list[int]] = []
    for i in indices:
        if out and i == out[-1][1] + 1:
            out[-1][1] = i
        else:
            out.append([i, i])
    return out


def project(batch: dict[str, float], frames: int, overhead_ms: float, validate_ms: float) -> dict[str, object]:
    """1,000 one-minute (1,800-frame) targets of one user's source on M machines like this
    one, from the batch's measured throughput (frames per second per machine, databases
    included): Ray's start, the driver validating every job in turn, the first job alone
    (the others share its source and wait for it), then the larger of the work spread over
    the machines and whole jobs in rounds of two a machine, plus the per-task overhead
    spread over the CPUs."""
    per_machine_fps = frames / batch["jobs_s"]
    target_frames = frames / len(PAIRS)
    job_s = 1800 / target_frames * (sum(batch["per_job_s"]) / len(PAIRS))  # one one-minute job, alone on its CPU
    out: dict[str, object] = {"per_machine_fps": per_machine_fps, "one_job_s": job_s}
    for machines in (1, 10, 100, 500, 1000):
        work = 999 * 1800 / (per_machine_fps * machines)
        rounds_floor = job_s * np.ceil(999 / (2 * machines))
        spread = 1000 * overhead_ms / 1000 / (2 * machines)
        out[f"{machines}_machines_s"] = batch["ray_start_s"] + 1000 * validate_ms / 1000 + job_s + max(work, rounds_floor) + spread
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--videos", type=Path, default=VIDEOS)
    parser.add_argument("--out", type=Path, default=Path("bench_batch.json"))
    parser.add_argument("--skip-split", action="store_true")
    parser.add_argument("--project", type=Path, metavar="FILE.json", help="only recompute the projection from a saved run's figures")
    args = parser.parse_args()
    if args.project:
        saved = json.loads(args.project.read_text())
        frames = sum(probe_frames(args.videos / f"{t}.mp4") for _, t in PAIRS)
        print(json.dumps(project(saved["batch"], frames, saved["overhead"]["overhead_ms"], saved["overhead"]["validate_ms"]), indent=1))
        return 0
    figures: dict[str, object] = {"cpus": os.cpu_count()}
    with tempfile.TemporaryDirectory(prefix="bench-batch-") as tmp:
        folder = Path(tmp)
        figures["load_before"] = load()
        seq, cpu = sequential(args.videos, folder)
        figures["sequential_s"], figures["sequential_cpu_s"] = seq, cpu
        figures["load_after_sequential"] = load()
        figures["batch"] = b = batch(args.videos, folder)
        figures["load_after_batch"] = load()
        figures["speedup_jobs"] = seq / b["jobs_s"]
        figures["speedup_with_ray_start"] = seq / (b["jobs_s"] + b["ray_start_s"])
        print(json.dumps(figures, indent=1), flush=True)
        figures["overhead"] = o = overhead(folder)
        print(json.dumps(o, indent=1), flush=True)
        if not args.skip_split:
            figures["split"] = split(args.videos, folder)
            figures["load_after_split"] = load()
        frames = sum(probe_frames(args.videos / f"{t}.mp4") for _, t in PAIRS)
        figures["projection"] = project(b, frames, o["overhead_ms"], o["validate_ms"])
    args.out.write_text(json.dumps(figures, indent=1))
    print(json.dumps(figures, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
