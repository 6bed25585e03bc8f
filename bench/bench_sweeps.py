"""Sweep throughput: episodes per second with 1 and 2 local workers, and on Ray.

Run: MUJOCO_GL=osmesa PYTHONPATH=src python bench/bench_sweeps.py [--episodes 24] [--duration 2]

Each configuration runs the same sweep (the ideal line, payload axis, both
controllers) into a fresh folder; the wall time includes starting the workers
(process spawn, or a local Ray cluster for the Ray rows: measured separately as
"start") and storing every row. Results go to stdout as a Markdown table.
"""

import argparse
import os
import platform
import shutil
import tempfile
import time
from pathlib import Path

import mujoco
from perfdoc import ROOT, load_average, write_section

from hydroarm import sweeps


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=24, help="episodes per run (even)")
    ap.add_argument("--duration", type=float, default=2.0, help="simulated s per episode")
    ap.add_argument("--ray", action="store_true", help="also time the Ray executor")
    ap.add_argument("--no-write", action="store_true", help="do not touch the docs")
    args = ap.parse_args()
    load_before = load_average()
    tmp = Path(tempfile.mkdtemp(prefix="bench-sweeps-"))
    reps = args.episodes // 2
    spec_path = tmp / "spec.toml"
    spec_path.write_text(
        f'[sweep]\nbase = "{ROOT / "tasks" / "line_ideal.toml"}"\nreplicates = {reps}\nseed = 1\n'
        f'[set]\n"task.duration" = {args.duration}\n[axes]\npayload = [2.0]\n'
    )
    spec = sweeps.load_spec(spec_path)
    configs = [("local", 1), ("local", 2)] + ([("ray", 1), ("ray", 2)] if args.ray else [])
    n = len(sweeps.expand(spec))
    rows = [
        "| executor | workers | start [s] | run [s] | episodes/s | speed-up vs local 1 |",
        "| --- | ---: | ---: | ---: | ---: | ---: |",
    ]
    ratios = []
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
        rows.append(
            f"| {kind} | {workers} | {start:.2f} | {run:.2f} | {eps:.2f} | {eps / base:.2f} |"
        )
        ratios.append(f"{kind} {workers} worker(s) episodes/s vs local 1: {eps / base:.2f}")
        if kind == "ray":
            ratios.append(f"ray {workers} worker(s) cluster start [s]: {start:.2f}")
    shutil.rmtree(tmp, ignore_errors=True)
    body = [
        "## Sweep executors (`bench/bench_sweeps.py`)",
        "",
        f"Measured {time.strftime('%Y-%m-%d')} in one run: {platform.platform()}, "
        f"{os.cpu_count()} cores, Python {platform.python_version()}, mujoco "
        f"{mujoco.__version__}; load average before / after: {load_before} / "
        f"{load_average()}. `bench/bench_sweeps.py --episodes {args.episodes} --duration "
        f"{args.duration:g}{' --ray' if args.ray else ''}`: {n} episodes (ideal line, "
        f"{args.duration:g} s simulated, both controllers) run by "
        "`hydroarm.sweeps.run_sweep` into a fresh store. For the local pool the time "
        "includes spawning its workers (each imports MuJoCo and builds its own models) and "
        'storing every row; for Ray, "start" is `ray.init` of a local cluster on '
        "127.0.0.1, not counted in episodes/s. Target: ≥ 1.8× at 2 workers on 2 cores.",
        "",
        *rows,
    ]
    print("\n".join(body))
    print()
    print("\n".join(ratios))
    if not args.no_write:
        write_section("bench_sweeps", "\n".join(body))


if __name__ == "__main__":
    main()
