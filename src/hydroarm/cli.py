"""The ``hydroarm`` command: parse, call, print. The work is done elsewhere."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from tqdm import tqdm

#: Exit status for a user mistake (bad arguments, bad task file, unreachable point).
EXIT_USAGE = 2


class UsageError(Exception):
    """A mistake in what the user asked for; printed without a traceback."""


def _cmd_check(args: argparse.Namespace) -> int:
    from hydroarm import validation

    fns = validation.checks(seed=args.seed, samples=args.samples)
    width = 66
    print(f"{'check':<{width}} {'error':>10} {'tolerance':>10} {'unit':>9}  result")
    failures = 0
    for fn in fns:
        res = fn()
        failures += not res.passed
        verdict = "PASS" if res.passed else "FAIL"
        print(
            f"{res.name:<{width}} {res.error:>10.2e} {res.tolerance:>10.0e} "
            f"{res.unit:>9}  {verdict}",
            flush=True,
        )
    print(f"{len(fns) - failures} passed, {failures} failed")
    return 1 if failures else 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from hydroarm import compare, plant, plots

    modes = plant.MODES
    steps = int(round(args.duration / args.timestep))
    with tqdm(
        total=steps * (1 + len(modes)), desc="compare", unit="step", disable=args.quiet
    ) as bar:
        comp = compare.run_comparison(
            duration=args.duration, timestep=args.timestep, progress=bar.update
        )
    print("max |q_plant - q_analytic| [rad] up to time t, analytic model with hydrodynamics")
    print(f"{'t [s]':>6} " + " ".join(f"{m:>12}" for m in modes))
    stride = max(1, int(round(1.0 / (comp.time[1] - comp.time[0]))))
    for k in range(0, len(comp.time), stride):
        row = " ".join(f"{comp.divergence(m)[: k + 1].max():>12.3e}" for m in modes)
        print(f"{comp.time[k]:>6.1f} {row}")
    out = Path(args.out)
    plots.plot_comparison(comp, out)
    print(f"wrote {out}")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from hydroarm import experiment, taskfile

    exp = taskfile.load(args.task)
    controllers = experiment.CONTROLLERS if args.controller == "both" else (args.controller,)
    if args.video is not None and Path(args.video).suffix.lower() != ".mp4":
        raise UsageError(f"--video must name an .mp4 file, got {args.video}")
    env = exp.env
    periods = int(round(env.duration / env.control_period)) * len(controllers)
    frames = int(env.duration * 20) + 1 if args.video else 0
    with tqdm(
        total=periods + frames * len(controllers),
        desc=Path(args.task).stem,
        unit="step",
        disable=args.quiet,
    ) as bar:
        results = experiment.run(
            exp, controllers=controllers, out=args.out, video=args.video, progress=bar.update
        )
    keys = (
        "joint_ise",
        "task_rms",
        "task_max",
        "task_rms_after_cut",
        "observer_rms",
        "motor_peak",
        "saturated_fraction",
    )
    print(f"{'controller':<10} " + " ".join(f"{k:>18}" for k in keys))
    for name, res in results.items():
        print(f"{name:<10} " + " ".join(f"{res.get(k, float('nan')):>18.4g}" for k in keys))
    print(f"wrote {args.out}/metrics.json, trajectory.npz and figures")
    if args.video:
        print(f"wrote {args.video}")
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from hydroarm import reproduction

    with tqdm(desc="reproduce", unit="episode", disable=args.quiet) as bar:
        text = reproduction.generate(
            tasks_dir=Path(args.tasks), progress=bar.update, set_total=bar.reset
        )
    out = Path(args.out)
    from hydroarm.outputs import atomic_path

    with atomic_path(out) as tmp:
        tmp.write_text(text)
    print(f"wrote {out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``hydroarm`` command."""
    parser = argparse.ArgumentParser(
        prog="hydroarm", description="MuJoCo simulation sandbox for underwater manipulators."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("check", help="cross-validate the analytic model and the MuJoCo plant")
    p.add_argument("--seed", type=int, default=0, help="seed of the random states (0)")
    p.add_argument("--samples", type=int, default=20, help="random states per check (20)")
    p.set_defaults(func=_cmd_check)

    p = sub.add_parser("compare", help="open-loop analytic model vs plant in each mode")
    p.add_argument("--out", default="videos/compare.png", help="plot file (PNG)")
    p.add_argument("--duration", type=float, default=10.0, help="simulated time [s] (10)")
    p.add_argument("--timestep", type=float, default=0.001, help="step [s] (0.001)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_compare)

    p = sub.add_parser("run", help="run a task file with one or both controllers")
    p.add_argument("task", help="task file (TOML), e.g. tasks/line_disturbed.toml")
    p.add_argument("--controller", choices=("mrc", "pid", "both"), default="both")
    p.add_argument("--out", required=True, help="folder for metrics, trajectories, figures")
    p.add_argument("--video", default=None, help="also render an MP4 here (headless)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser(
        "reproduce", help="regenerate docs/reproduction.md from fresh runs of the paper's tasks"
    )
    p.add_argument("--tasks", default="tasks", help="folder of the paper's task files")
    p.add_argument("--out", default="docs/reproduction.md", help="report file (Markdown)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_reproduce)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    # headless rendering unless the user chose otherwise; must precede importing mujoco
    os.environ.setdefault("MUJOCO_GL", "osmesa")
    parser = build_parser()
    args = parser.parse_args(argv)
    from hydroarm.kinematics import WorkspaceError
    from hydroarm.params import ParameterError

    try:
        return int(args.func(args))
    except (UsageError, WorkspaceError, ParameterError) as exc:
        print(f"hydroarm: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("hydroarm: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
