"""Sweep throughput: episodes per second with 1 and 2 local workers, and on Ray.

Run: MUJOCO_GL=osmesa PYTHONPATH=src python bench/bench_sweeps.py [--episodes 24] [--duration 2]

Each configuration runs the same sweep (the ideal line, payload axis, both
controllers) into a fresh folder; the wall time includes starting the workers
(process spawn, or a local Ray cluster for the Ray rows: measured separately as
"start") and storing every row. Results go to stdout as a Markdown table.
"""

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

from hydroarm import sweeps

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=24, help="episodes per run (even)")
    ap.add_argument("--duration", type=float, default=2.0, help="simulated s per episode")
    ap.add_argument("--ray", action="store_true", help="also time the Ray executor")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench-sweeps-"))
    reps = args.episodes // 2
    spec_path = tmp / "spec.toml"
    spec_path.write_text(
        f'[sweep]\nbase = "{ROOT / "tasks" / "line_ideal.toml"}"\nreplicates = {reps}\nseed = 1\n'
        f'[set]\n"task.duration" = {args.duration}\n[axes]\npayload = [2.0]\n'
    )
    spec = sweeps.load_spec(spec_path)
    configs = [("local", 1), ("local", 2)] + ([("ray", 1), ("ray", 2)] if args.ray else [])
    print(
        f"{len(sweeps.expand(spec))} episodes of {args.duration} s simulated; cpus {os.cpu_count()}"
    )
    print("| executor | workers | start [s] | run [s] | episodes/s | speed-up vs local 1 |")
    print("| --- | ---: | ---: | ---: | ---: | ---: |")
    base = None
    for kind, workers in configs:
        out = tmp / f"{kind}{workers}"
        t0 = time.perf_counter()
        with sweeps.make_executor(kind, workers) as ex:
            t1 = time.perf_counter()
            res = sweeps.run_sweep(spec, out, executor=ex)
            t2 = time.perf_counter()
        eps = res.ran / (t2 - t0 if kind == "local" else t2 - t1)
        base = base or eps
        start = t1 - t0
        run = t2 - t1
        print(f"| {kind} | {workers} | {start:.2f} | {run:.2f} | {eps:.2f} | {eps / base:.2f} |")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
