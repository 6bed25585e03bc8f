"""The ``hydroarm`` command: parse, call, print. The work is done elsewhere.

Exit status: 0 success; 1 a failed check, or a failure of the machine (no OpenGL,
no encoder, a full disk); 2 a user mistake (bad arguments, task file, spec, output path or
store), named in the message; 3 ``run``: an episode diverged (its finite part was
written); 130 interrupted (SIGINT); 143 terminated (SIGTERM), 129 hung up (SIGHUP).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import errno
import math
import os
import signal
import sys
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from tqdm import tqdm

if TYPE_CHECKING:
    from hydroarm.experiment import RunDiverged
    from hydroarm.uvms.config import UVMSExperiment

#: Exit status for a user mistake (bad arguments, bad task file, unreachable point).
EXIT_USAGE = 2
#: Exit status of ``run`` when an episode diverged (the finite part is written).
EXIT_DIVERGED = 3
#: ``run --controller`` values that run every registered controller.
RUN_ALL = ("all", "both")
#: Exit status after SIGINT (Ctrl-C); SIGTERM and SIGHUP give 128 + their number.
EXIT_INTERRUPTED = 130


class UsageError(Exception):
    """A mistake in what the user asked for; printed without a traceback."""


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP arrived: unwinds like Ctrl-C (workers stopped, files consistent).

    Attributes:
        signum: the signal's number (the exit status is 128 + signum).
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


@contextlib.contextmanager
def _terminate_like_interrupt() -> Iterator[None]:
    """While inside, SIGTERM and SIGHUP raise :class:`Terminated` in the main thread.

    A signal the process ignores on entry (SIGHUP under ``nohup``) is left ignored.

    The first one unwinds the command (the executors stop their workers, the stores
    roll back what is unfinished, staging folders are removed); more of them during
    that clean-up are ignored so that it can finish.
    """

    def handler(signum: int, frame: object) -> None:
        for sig in (signal.SIGTERM, signal.SIGHUP):
            signal.signal(sig, signal.SIG_IGN)
        raise Terminated(signum)

    try:
        # a signal the caller ignores stays ignored (``nohup`` ignores SIGHUP)
        wanted = [
            sig
            for sig in (signal.SIGTERM, signal.SIGHUP)
            if signal.getsignal(sig) != signal.SIG_IGN
        ]
        old = {sig: signal.signal(sig, handler) for sig in wanted}
    except ValueError:  # not the main thread: leave the signals alone
        yield
        return
    try:
        yield
    finally:
        for sig, previous in old.items():
            signal.signal(sig, previous)


def _number(
    kind: type, low: float, *, high: float = math.inf, low_open: bool = False
) -> Callable[[str], float]:
    """An argparse ``type``: a finite ``kind`` (int or float) in [low, high] (or (low, high])."""

    def parse(text: str) -> float:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"must be {'an integer' if kind is int else 'a number'}, got {text!r}"
            ) from None
        bound = f"> {low:g}" if low_open else f">= {low:g}"
        if high < math.inf:
            bound += f" and <= {high:g}"
        if not math.isfinite(value) or value < low or (low_open and value == low) or value > high:
            what = "an integer" if kind is int else "finite and"
            raise argparse.ArgumentTypeError(f"must be {what} {bound}, got {text!r}")
        return value

    return parse


def _cmd_check(args: argparse.Namespace) -> int:
    from hydroarm import validation

    if args.arm is None:
        fns = validation.checks(seed=args.seed, samples=args.samples)
    else:
        from hydroarm.arms import ArmError

        try:
            fns = validation.arm_checks(args.arm, seed=args.seed, samples=args.samples)
        except ArmError as exc:
            # one line: MuJoCo's parser messages span several
            raise UsageError(f"--arm: {' '.join(str(exc).split())}") from exc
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


#: Largest plant timestep ``compare`` accepts [s]: beyond it explicit integration of
#: the arm is unstable.
COMPARE_MAX_TIMESTEP = 0.01


def _check_compare_args(args: argparse.Namespace) -> None:
    from hydroarm import compare, outputs

    steps = args.duration / args.timestep
    if abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
        raise UsageError(
            f"--duration {args.duration:g} s is {steps:.6g} timesteps of {args.timestep:g} s; "
            "it must be a whole number"
        )
    if round(steps) < compare.SAMPLE_EVERY:
        raise UsageError(
            f"--duration {args.duration:g} s must be at least {compare.SAMPLE_EVERY} timesteps "
            f"({compare.SAMPLE_EVERY * args.timestep:g} s) to give two samples"
        )
    outputs.check_file(args.out, "--out", _plot_suffixes())


def _plot_suffixes() -> tuple[str, ...]:
    """The file suffixes matplotlib can write (".png", ".pdf", ...)."""
    from matplotlib.figure import Figure

    return tuple(sorted(f".{ext}" for ext in Figure().canvas.get_supported_filetypes()))


def _cmd_compare(args: argparse.Namespace) -> int:
    from hydroarm import compare, plant, plots

    _check_compare_args(args)
    modes = plant.MODES.names()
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


def _cmd_view(args: argparse.Namespace) -> int:
    from hydroarm import taskfile, viewer

    exp = taskfile.load(args.task)
    try:
        result = viewer.view(exp, args.controller, speed=args.speed)
    except viewer.ViewerUnavailable as exc:
        raise UsageError(str(exc)) from exc
    ending = "to its end" if result.finished else "until the window was closed"
    if result.diverged:
        ending = f"until it diverged ({result.diverged})"
    print(
        f"{args.controller}: ran {result.periods} control periods ({result.time:.2f} s) "
        f"{ending}; largest task error {result.max_error:.4g} m"
    )
    return EXIT_DIVERGED if result.diverged else 0


def _check_run_outputs(args: argparse.Namespace) -> None:
    """Before any simulation: ``--out`` and ``--video`` can be written."""
    from hydroarm import outputs

    if args.video is not None and Path(args.video).suffix.lower() != ".mp4":
        raise UsageError(f"--video must name an .mp4 file, got {args.video}")
    outputs.check_folder(args.out, "--out")
    if args.video is not None:
        outputs.check_file(args.video, "--video", (".mp4",))


def _cmd_run(args: argparse.Namespace) -> int:
    """``run``: one entry for an arm on a fixed base or on a vehicle (a UVMS task file)."""
    from hydroarm import experiment, taskfile
    from hydroarm.config import read_toml
    from hydroarm.uvms import config as uvms_config

    _, doc = read_toml(args.task)
    if uvms_config.is_uvms(doc):
        uvms_exp = uvms_config.parse(doc, source=str(args.task))
        taskfile.check_reach(uvms_exp.arm.env, source=str(args.task))
        make_base, print_table = _vehicle_base(args, uvms_exp), _print_vehicle_table
    else:
        if args.scheme:
            raise UsageError(
                f"--scheme applies to UVMS task files (with a [vehicle] table); {args.task} "
                "has none"
            )
        exp = taskfile.parse(doc, source=str(args.task))
        taskfile.check_reach(exp.env, source=str(args.task))
        controller = args.controller or "both"  # every registered controller
        controllers = None if controller in RUN_ALL else (controller,)

        def make_base() -> experiment.Base:
            return experiment.FixedBase(exp, controllers)

        print_table = _print_arm_table
    _check_run_outputs(args)
    base = make_base()
    env = base.env
    periods = int(round(env.duration / env.control_period))
    frames = int(env.duration * base.video_fps) if args.video else 0
    results, diverged = _run_with_progress(
        args,
        (periods + frames) * len(base.names),
        lambda progress: experiment.run_base(
            base, out=args.out, video=args.video, progress=progress
        ),
    )
    print_table(results)
    print(f"wrote {args.out}/metrics.json, trajectory.npz and figures")
    return _report_written(args, diverged)


#: The metrics ``run`` prints for a fixed base (all are in metrics.json).
ARM_TABLE = (
    "joint_ise",
    "task_rms",
    "task_max",
    "task_rms_after_cut",
    "observer_rms",
    "motor_peak",
    "saturated_fraction",
)


def _print_arm_table(results: dict[str, dict[str, float]]) -> None:
    print(f"{'controller':<10} " + " ".join(f"{k:>18}" for k in ARM_TABLE))
    for name, res in results.items():
        print(f"{name:<10} " + " ".join(f"{res.get(k, float('nan')):>18.4g}" for k in ARM_TABLE))


#: The metrics ``run`` prints for a UVMS task (all are in metrics.json) → column heading.
UVMS_TABLE = {
    "tool_rms_m": "tool RMS [m]",
    "tool_rms_after_cut_m": "after cut [m]",
    "tool_max_m": "tool max [m]",
    "vehicle_pos_max_m": "drift max [m]",
    "thrust_total_mean_N": "Σ|f| mean [N]",
    "thrust_saturated_fraction": "saturated",
    "arm_torque_max_Nm": "|τ| max [N·m]",
}


def _print_vehicle_table(results: dict[str, dict[str, float]]) -> None:
    width = max(len(k) for k in UVMS_TABLE.values())
    print(f"{'scheme':<14} " + " ".join(f"{k:>{width}}" for k in UVMS_TABLE.values()))
    for name, res in results.items():
        row = " ".join(f"{res.get(k, float('nan')):>{width}.4g}" for k in UVMS_TABLE)
        print(f"{name:<14} {row}")


def _vehicle_base(args: argparse.Namespace, exp: UVMSExperiment) -> Callable[[], object]:
    """``run`` on a UVMS task: the file's schemes (or ``--scheme``'s) with one arm controller.

    Returns:
        A maker of the run's :class:`hydroarm.uvms.experiment.VehicleBase` (called once
        the outputs are checked).
    """
    from hydroarm import controllers as registry
    from hydroarm.uvms import experiment as uvms_experiment

    if args.controller in RUN_ALL:
        raise UsageError(
            f"--controller {args.controller}: a UVMS task runs one arm controller in every "
            f"scheme; give one of {', '.join(registry.names())} (default {registry.MRC})"
        )
    controller = args.controller or registry.MRC
    schemes = exp.vehicle.schemes
    if args.scheme:
        extra = [s for s in args.scheme if s not in schemes]
        if extra:
            raise UsageError(
                f"--scheme {', '.join(extra)}: not among {args.task}'s [vehicle] schemes "
                f"{list(schemes)}"
            )
        schemes = tuple(dict.fromkeys(args.scheme))
    return lambda: uvms_experiment.VehicleBase(exp, controller, schemes)


def _run_with_progress(
    args: argparse.Namespace, total: int, run: Callable[[Callable[[int], None]], dict]
) -> tuple[dict, RunDiverged | None]:
    """``run(progress)`` under ``run``'s progress bar; its results, and the divergence if any."""
    from hydroarm import experiment

    with tqdm(total=total, desc=Path(args.task).stem, unit="step", disable=args.quiet) as bar:
        try:
            return run(bar.update), None
        except experiment.RunDiverged as exc:
            return exc.results, exc


def _report_written(args: argparse.Namespace, diverged: RunDiverged | None) -> int:
    """Print the video written and each divergence; the exit status of ``run``."""
    if args.video:
        print(f"wrote {args.video}")
    if diverged is not None:
        for name, exc in diverged.diverged.items():
            print(
                f"hydroarm: {name} diverged at t = {exc.time:.3f} s: {exc.cause}; the metrics "
                'and figures are of its finite part ("status": "diverged" in metrics.json)',
                file=sys.stderr,
            )
        return EXIT_DIVERGED
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from hydroarm import outputs
    from hydroarm.reports import reproduction

    outputs.check_file(args.out, "--out")
    with tqdm(desc="reproduce", unit="episode", disable=args.quiet) as bar:
        text = reproduction.generate(
            tasks_dir=Path(args.tasks),
            tuned=Path(args.tuned) if args.tuned else None,
            workers=args.workers,
            progress=bar.update,
            set_total=bar.reset,
        )
    out = Path(args.out)
    from hydroarm.outputs import atomic_path

    with atomic_path(out) as tmp:
        tmp.write_text(text)
    print(f"wrote {out}")
    return 0


def _default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _cmd_sweep(args: argparse.Namespace) -> int:
    from hydroarm import outputs, sweeps

    # everything is checked before anything is moved (--fresh) or written
    spec = sweeps.load_spec(args.spec)
    outputs.check_folder(args.out, "--out")
    sweeps.check_executor(args.executor, args.workers, args.address)
    with (
        sweeps.make_executor(args.executor, args.workers, args.address) as ex,
        tqdm(desc=spec.name, unit="episode", disable=args.quiet) as bar,
    ):
        res = sweeps.run_sweep(
            spec,
            args.out,
            executor=ex,
            progress=bar.update,
            retry_failed=args.retry_failed,
            on_total=bar.reset,
            fresh=args.fresh,
        )
    if res.moved:
        print(f"moved the old store to {', '.join(str(m) for m in res.moved)}")
    print(
        f"{res.total} episodes: {res.skipped} already stored, {res.ran} run now in "
        f"{res.wall_s:.1f} s; " + ", ".join(f"{k} {v}" for k, v in res.counts.items())
    )
    print(f"wrote {Path(args.out) / sweeps.STORE_NAME} and {res.csv}")
    return 0


def _cmd_sweep_report(args: argparse.Namespace) -> int:
    from hydroarm import sweeps

    metrics = [m for m in args.metrics.split(",") if m] if args.metrics else None
    text, written = sweeps.write_report(
        args.dir, metrics=metrics, plots_dir=args.plots, report_path=args.report
    )
    print(text, end="")
    report = Path(args.report) if args.report else Path(args.dir) / sweeps.REPORT_NAME
    print(f"wrote {report} and {len(written)} plots in {written[0].parent if written else '-'}")
    return 0


def _cmd_tune(args: argparse.Namespace) -> int:
    from hydroarm import outputs, tuning

    spec = tuning.load_spec(args.spec)
    outputs.check_folder(args.out, "--out")
    with (
        tuning.make_executor(args.executor, args.workers, args.address) as ex,
        tqdm(desc="tune", unit="episode", disable=args.quiet) as bar,
    ):
        results = tuning.tune(spec, args.out, executor=ex, progress=bar.update)
    for res in results:
        print(tuning.describe(res))
    print(f"wrote {Path(args.out)}/best_gains.toml, tuning.json and convergence plots")
    return 0


def _cmd_validate(args: argparse.Namespace) -> int:
    from hydroarm import outputs
    from hydroarm.hinsdale import config, data, identify, report

    if args.dataset == "hinsdale-sim":
        return _validate_study_sim(args)
    folder = Path(args.data) if args.data else data.shipped_folder()
    codes = [data.check_code(c) for c in (args.trials or data.available(folder))]
    if not codes:
        raise UsageError(f"--data {folder}: no trials there")
    fit = None
    if args.published:
        if args.heave:
            raise UsageError("--heave goes with identified parameters, not --published")
        params = config.Params()
    else:
        default = config.trimmed_path() if args.trim else config.identified_path()
        path = args.params or default
        params = config.read_params(path)
        if not args.heave:
            params = config.attitude_set_only(params)
        fit = identify.read_fit(path)
    if args.trim:
        params = dataclasses.replace(params, trim=True)
    outputs.check_folder(args.out, "--out")
    with tqdm(total=len(codes), desc="validate hinsdale", unit="trial", disable=args.quiet) as bar:
        results = report.validate(folder, codes, params, progress=lambda _: bar.update())
    report.write_outputs(results, params, args.out, str(folder), fit)
    doc = report.to_json(results, params, str(folder))
    med = doc["median"]
    print(
        f"{len(results)} trials: median RMSE roll {med['roll_rmse_deg']:.2f} deg, pitch "
        f"{med['pitch_rmse_deg']:.2f} deg; wrote {Path(args.out)}/validation.json, table.md "
        "and a figure per trial"
    )
    for code, words in doc["source_judgement"].items():
        if "excluded" in words.split("; "):
            print(f"note: the data set's authors exclude {code} from their own comparisons")
    return 0


def _validate_study_sim(args: argparse.Namespace) -> int:
    from hydroarm import outputs
    from hydroarm.hinsdale import data, studysim

    for flag in ("params", "published", "heave", "trim"):
        if getattr(args, flag):
            raise UsageError(
                f"--{flag} is not for hinsdale-sim: the study's simulations are checked "
                "with the published configuration"
            )
    folder = Path(args.data) if args.data else studysim.shipped_folder()
    codes = [data.check_code(c) for c in (args.trials or studysim.available(folder))]
    if not codes:
        raise UsageError(f"--data {folder}: no simulations there")
    outputs.check_folder(args.out, "--out")
    with tqdm(total=len(codes), desc="validate hinsdale-sim", unit="trial",
              disable=args.quiet) as bar:  # fmt: skip
        checks = studysim.run(folder, codes, progress=lambda _: bar.update())
    studysim.write_outputs(checks, args.out, str(folder))
    s = studysim.summary(checks)["published"]
    print(
        f"{len(checks)} simulations of the study: hydroarm's published configuration within "
        f"median RMSE roll {s['median_roll_rmse_deg']:.3f} deg, pitch "
        f"{s['median_pitch_rmse_deg']:.3f} deg (worst {s['max_roll_rmse_deg']:.3f}, "
        f"{s['max_pitch_rmse_deg']:.3f}); wrote {Path(args.out)}/crosscheck.json, table.md "
        "and a figure per trial"
    )
    return 0


def _cmd_identify(args: argparse.Namespace) -> int:
    from hydroarm import outputs
    from hydroarm.hinsdale import data, identify

    if args.heave_iterations == 1:
        raise UsageError("--heave-iterations 1 takes no step (the one evaluation is the start): "
                         "give 0 (no heave stage) or 2 or more")  # fmt: skip
    folder = Path(args.data) if args.data else data.shipped_folder()
    train = [data.check_code(c) for c in (args.trials or data.TRAINING)]
    test = [data.check_code(c) for c in (args.test or data.TEST)]
    both = sorted(set(train) & set(test))
    if both:
        raise UsageError(f"--trials and --test share {both[0]}: fit nothing to a test trial")
    outputs.check_file(args.out, "--out", (".toml",))
    training = [data.read_trial(folder, c) for c in train]
    held = [data.read_trial(folder, c) for c in test]
    total = args.max_iterations * (len(identify.attitude_names(args.trim)) + 1) + 1
    if args.heave_iterations:
        total += args.heave_iterations * (len(identify.config.HEAVE) + 1) + 1
    with tqdm(total=total, desc="identify", unit="replay set", disable=args.quiet) as bar:
        fit = identify.identify(
            training,
            held,
            max_iterations=args.max_iterations,
            heave_iterations=args.heave_iterations,
            trim=args.trim,
            progress=bar.update,
        )
    identify.write_table(fit, args.out)
    print(identify.summary(fit))
    print(f"wrote {args.out}")
    return 0


def load_plugin(name: str) -> None:
    """:func:`hydroarm.registry.load_plugin`, its failure a :class:`UsageError`."""
    from hydroarm import registry

    try:
        registry.load_plugin(name)
    except registry.PluginError as exc:
        raise UsageError(f"--plugin: {exc}") from exc


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``hydroarm`` command."""
    parser = argparse.ArgumentParser(
        prog="hydroarm", description="MuJoCo simulation sandbox for underwater manipulators."
    )
    parser.add_argument(
        "--plugin",
        action="append",
        default=[],
        metavar="MODULE_OR_FILE",
        help="import this first (a module name or a .py file), e.g. one that registers a "
        "controller, trajectory or plant mode; repeatable",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("check", help="cross-validate the analytic model and the MuJoCo plant")
    p.add_argument("--seed", type=_number(int, 0), default=0, help="seed of the random states (0)")
    p.add_argument(
        "--samples", type=_number(int, 1), default=20, help="random states per check, >= 1 (20)"
    )
    p.add_argument(
        "--arm",
        default=None,
        metavar="NAME|PATH",
        help="check this arm instead of the paper's closed forms: a registered arm "
        "(hydroarm.arms.ARMS, e.g. alpha5) or an MJCF file (its tool site named 'tool')",
    )
    p.set_defaults(func=_cmd_check)

    p = sub.add_parser("compare", help="open-loop analytic model vs plant in each mode")
    p.add_argument("--out", default="videos/compare.png", help="plot file (PNG)")
    p.add_argument(
        "--duration",
        type=_number(float, 0.0, low_open=True),
        default=10.0,
        help="simulated time [s], a whole number of timesteps (10)",
    )
    p.add_argument(
        "--timestep",
        type=_number(float, 0.0, high=COMPARE_MAX_TIMESTEP, low_open=True),
        default=0.001,
        help=f"step [s], at most {COMPARE_MAX_TIMESTEP:g} (0.001)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_compare)

    from hydroarm import controllers
    from hydroarm.uvms.config import SCHEMES

    p = sub.add_parser("run", help="run a task file with one or every controller")
    p.add_argument(
        "task",
        help="task file (TOML), e.g. tasks/line_disturbed.toml; one with a [vehicle] table "
        "(e.g. tasks/uvms_station_line.toml) is a vehicle-manipulator (UVMS) task",
    )
    p.add_argument(
        "--controller",
        choices=(*controllers.names(), *RUN_ALL),
        default=None,
        help="a registered controller, or every one (all; both, as the shipped two are; "
        "the default); a UVMS task takes one, the arm's in every scheme (default mrc)",
    )
    p.add_argument(
        "--scheme",
        action="append",
        choices=tuple(SCHEMES),
        default=[],
        help="UVMS tasks: run this one of the file's [vehicle] schemes; repeatable "
        "(default: every scheme of the file)",
    )
    p.add_argument("--out", required=True, help="folder for metrics, trajectories, figures")
    p.add_argument("--video", default=None, help="also render an MP4 here (headless)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser(
        "reproduce", help="regenerate docs/reproduction.md from fresh runs of the paper's tasks"
    )
    p.add_argument("--tasks", default="tasks", help="folder of the paper's task files")
    p.add_argument("--out", default="docs/reproduction.md", help="report file (Markdown)")
    p.add_argument(
        "--tuned",
        default="docs/tuning/matched_pid/best_gains.toml",
        help="PID gains matched to the MRC (`hydroarm tune tasks/tune_matched_pid.toml`) "
        "for the fair comparison (skipped if absent)",
    )
    p.add_argument(
        "--workers", type=int, default=None, help="episode processes (default: min(2, CPUs))"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_reproduce)

    p = sub.add_parser("view", help="watch a task run live in MuJoCo's viewer (needs a display)")
    p.add_argument("task", help="task file (TOML), e.g. tasks/line_disturbed.toml")
    p.add_argument("--controller", choices=controllers.names(), default=controllers.MRC)
    p.add_argument(
        "--speed",
        type=_number(float, 0.0, low_open=True),
        default=1.0,
        help="simulated seconds per wall-clock second (> 0; default 1: real time)",
    )
    p.set_defaults(func=_cmd_view)

    p = sub.add_parser("sweep", help="run a disturbance sweep (resumable) into a folder")
    p.add_argument("spec", help="sweep spec (TOML), e.g. tasks/sweep_current.toml")
    p.add_argument("--out", required=True, help="results folder (sweep.sqlite, episodes.csv)")
    _executor_args(p)
    p.add_argument("--retry-failed", action="store_true", help="run failed episodes again")
    p.add_argument(
        "--fresh",
        action="store_true",
        help="start over: move an existing DIR/sweep.sqlite aside (renamed, not deleted)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_sweep)

    p = sub.add_parser("sweep-report", help="statistics table and plots of a sweep folder")
    p.add_argument("dir", help="the sweep's results folder")
    p.add_argument("--metrics", default=None, help="comma-separated metrics (spec's default)")
    p.add_argument("--plots", default=None, help="folder for the plots (DIR/plots)")
    p.add_argument(
        "--report",
        default=None,
        help="file for the table (DIR/report.txt), e.g. for a read-only DIR",
    )
    p.set_defaults(func=_cmd_sweep_report)

    p = sub.add_parser("tune", help="Taguchi + genetic-algorithm gain tuning on ISE (§4.2)")
    p.add_argument("spec", help="tuning spec (TOML), e.g. tasks/tune_paper.toml")
    p.add_argument("--out", required=True, help="folder for best_gains.toml and plots")
    _executor_args(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_tune)

    p = sub.add_parser("validate", help="replay measured trials and compare (hinsdale)")
    p.add_argument(
        "dataset",
        choices=("hinsdale", "hinsdale-sim"),
        help="hinsdale: the 2023 pool trials; hinsdale-sim: the study's own simulations of "
        "them (its data/sim_trajs), replayed with the published configuration",
    )
    p.add_argument(
        "--data",
        default=None,
        help="folder of the trials, original or shipped form (default: data/hinsdale2023; "
        "hinsdale-sim: data/hinsdale2023/study_sim, or the study's data/sim_trajs)",
    )
    p.add_argument("--trials", nargs="+", metavar="CODE", help="trial codes (default: all)")
    p.add_argument(
        "--out", required=True, help="folder for validation.json (crosscheck.json) and figures"
    )
    p.add_argument(
        "--params",
        default=None,
        help="task file with a [hinsdale] table (default: tasks/hinsdale_identified.toml)",
    )
    p.add_argument("--published", action="store_true", help="the published configuration")
    p.add_argument(
        "--heave",
        action="store_true",
        help="also the table's heave set (net buoyancy, translational damping, pool "
        "current: fitted on the position); default: its attitude set alone, the heave "
        "as published",
    )
    p.add_argument(
        "--trim",
        action="store_true",
        help="each trial with its own trim: a constant moment making its measured initial "
        "state a rest; default parameters then tasks/hinsdale_trimmed.toml, identified "
        "with it (a table with trim = true has it already)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_validate)

    p = sub.add_parser("identify", help="fit the Hinsdale parameters on training trials")
    p.add_argument("--data", default=None, help="folder of the trials (default: shipped)")
    p.add_argument("--trials", nargs="+", metavar="CODE", help="training trials (003-0..009-1)")
    p.add_argument("--test", nargs="+", metavar="CODE", help="held-out trials (012-0..015-1)")
    p.add_argument("--out", required=True, help="the task-file table to write (.toml)")
    p.add_argument(
        "--max-iterations",
        type=_number(int, 2),
        default=6,
        help="the attitude stage's least-squares evaluations at most, the start's "
        "included, each with its Jacobian: >= 2, as 1 takes no step (6)",
    )
    p.add_argument(
        "--heave-iterations",
        type=_number(int, 0),
        default=8,
        help="the heave stage's evaluations at most, as --max-iterations (8; 0: no heave stage)",
    )
    p.add_argument(
        "--trim",
        action="store_true",
        help="every trial with its own trim (a moment making its measured start a rest); "
        "the attitude stage then fits cob_dz, rot_damping, link_drag, joint_lead",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_identify)
    return parser


def _executor_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--workers",
        type=_number(int, 1),
        default=_default_workers(),
        help="worker processes, >= 1 (CPUs)",
    )
    p.add_argument("--executor", choices=("local", "ray"), default="local")
    p.add_argument("--address", default=None, help="Ray cluster to join (default: start one)")


#: The errnos of a full disk (no space; over the user's quota): exit status 1, one line.
DISK_FULL = (errno.ENOSPC, errno.EDQUOT)


def _full_path(exc: OSError, args: argparse.Namespace) -> str:
    """The path of a full-disk error: the file it names, else the command's output.

    A file in a staging folder (:class:`hydroarm.outputs.Staging`) is named by its target.
    """
    from hydroarm.outputs import STAGING_PREFIX

    if exc.filename is not None:
        path = Path(os.fsdecode(exc.filename))
        parts = [p for p in path.parts if not p.startswith(STAGING_PREFIX)]
        return str(Path(*parts))
    for name in ("out", "report", "plots", "dir"):
        if getattr(args, name, None):
            return str(getattr(args, name))
    return "the output"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    # headless rendering unless the user chose otherwise; must precede importing mujoco
    os.environ.setdefault("MUJOCO_GL", "osmesa")
    argv = list(sys.argv[1:] if argv is None else argv)
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--plugin", action="append", default=[])
    try:
        for plugin in pre.parse_known_args(argv)[0].plugin:
            load_plugin(plugin)
    except UsageError as exc:
        print(f"hydroarm: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    parser = build_parser()  # after the plugins: their names are among the choices
    args = parser.parse_args(argv)
    from hydroarm.kinematics import WorkspaceError
    from hydroarm.outputs import OutputError
    from hydroarm.params import ParameterError
    from hydroarm.video import RenderError

    try:
        with _terminate_like_interrupt():
            return int(args.func(args))
    except (UsageError, WorkspaceError, ParameterError, OutputError) as exc:
        print(f"hydroarm: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except RenderError as exc:
        # the machine cannot render or encode: not the user's input, but no traceback
        print(f"hydroarm: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        if exc.errno not in DISK_FULL:
            raise
        # the machine cannot do it: one line, what was written before is left as it was
        print(
            f"hydroarm: error: {_full_path(exc, args)}: no space left on device; free "
            "some space and run the command again",
            file=sys.stderr,
        )
        return 1
    except Terminated as exc:
        print(f"hydroarm: terminated ({signal.Signals(exc.signum).name})", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:
        print("hydroarm: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
