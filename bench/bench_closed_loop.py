"""Benchmark of the closed loop: one MRC episode against the bare plant it runs.

Run from the repository root::

    PYTHONPATH=src python bench/bench_closed_loop.py [--quick] [--no-write]

All figures come from this one run. It prints them, one ratio per line, and rewrites
the section between the ``bench_closed_loop`` markers of docs/performance.md (created
if missing; the other sections are left alone). Timings are the best of several
interleaved repeats (the least disturbed by other load).

(a) Wall time of a full closed-loop episode, ``hydroarm.episode.run_episode`` with
    the MRC controller and its observer as the task file builds them (the working
    design: predictor observer, payload adaptation) on tasks/line_ideal.toml (10 s,
    RK4 plant step 1 ms, control period 100 ms), environment build included.
(b) The bare plant of that episode (the same compiled model, mode ``paper``,
    actuators configured, the native passive callback) stepped the same number of
    steps with ``mj_step(model, data, nstep)`` once per control period, replaying
    the episode's motor commands: what the plant alone costs.
(c) Where (a) goes, from a separately instrumented run: the policy (the
    observer's correction and model integration; the control law and adaptation;
    for the Alpha-class arm one C call per period, :mod:`hydroarm.native_controller`),
    the plant stepping (with the episode's recording, ``mj_step`` in chunks),
    the task (driver, sensor, reference, reward), the environment build, and the
    rest (dm_control's loop, the episode's bookkeeping and record arrays).
(d) The environment's own floor: the same episode with a policy that costs nothing
    (:class:`Replay`, the MRC episode's commands played back, open loop: the same
    plant trajectory bit for bit, checked). What the dm_control loop, the task
    (driver, sensor, reference, reward) and the recording cost over the bare plant,
    with no controller at all: no controller in Python can bring (a)/(b) below it.

The targets: (a)/(b) ≤ 2 for both controllers with the controller's model on MuJoCo
(issues 10, 17), on tasks/line_ideal.toml and, measured the same way beside it,
tasks/line_disturbed.toml, and the Alpha-class arm's tasks/alpha5/line_*.toml (MRC and
PID; beside them the same episodes with the exact prediction and with the period in
Python); the analytic model (a') is measured beside it. The figures
say whether they are met, and the spread of the ratio across the interleaved rounds.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import statistics
import time
from collections.abc import Callable, Mapping

import mujoco
import numpy as np
from perfdoc import ROOT, interleaved_samples, load_average, publish

from hydroarm import controllers, episode, experiment, native, observer, taskfile
from hydroarm.suite import ArmPhysics, TrackingTask, build_environment

TASK = ROOT / "tasks" / "line_ideal.toml"
#: The disturbed task, measured the same way beside it (the issue 17 target holds for both).
DISTURBED = ROOT / "tasks" / "line_disturbed.toml"
#: The Alpha-class arm's tasks (100 Hz control), measured the same way (issue 17).
ALPHA = (
    ROOT / "tasks" / "alpha5" / "line_ideal.toml",
    ROOT / "tasks" / "alpha5" / "line_disturbed.toml",
)
TARGET = 2.0


class Clock:
    """Accumulated wall time per name."""

    def __init__(self) -> None:
        self.total: dict[str, float] = {}

    def wrap(self, name: str, fn: Callable) -> Callable:
        """``fn`` timed into ``name``."""

        def timed(*args: object, **kwargs: object) -> object:
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.total[name] = self.total.get(name, 0.0) + time.perf_counter() - t0

        return timed


class Replay:
    """A policy that costs nothing: a recorded episode's commands, played back open loop.

    Its estimate is the measurement (no observer). Run on the task that recorded
    ``commands``, the plant follows the recorded episode's trajectory exactly.
    """

    def __init__(self, commands: np.ndarray) -> None:
        self.commands = commands
        self.k = 0
        self._q = np.zeros(commands.shape[1])

    def reset(self, obs: Mapping[str, np.ndarray]) -> None:
        self.k = 0
        self._q = np.asarray(obs["joint_pos"])

    def __call__(self, obs: Mapping[str, np.ndarray]) -> np.ndarray:
        self._q = obs["joint_pos"]
        command = self.commands[self.k]
        self.k += 1
        return command

    @property
    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        return self._q, np.zeros_like(self._q)


def replay_run(exp: taskfile.Experiment, recorded: episode.Episode) -> Callable[[], None]:
    """(d) The episode with :class:`Replay` of ``recorded``'s commands (checked to match)."""
    replayed, _ = episode.run_episode(exp.env, Replay(recorded.command))
    if not np.array_equal(replayed.q, recorded.q):
        raise RuntimeError(f"{exp.source}: the replay left the recorded trajectory")

    def run() -> None:
        episode.run_episode(exp.env, Replay(recorded.command))

    return run


class TimedPolicy:
    """A policy proxy that times each call (the whole control step)."""

    def __init__(self, policy: episode.Policy, clock: Clock) -> None:
        self._policy = policy
        self._call = clock.wrap("policy", policy.__call__)
        self.reset = clock.wrap("policy", policy.reset)

    def __call__(self, obs: Mapping[str, np.ndarray]) -> np.ndarray:
        return self._call(obs)

    @property
    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        return self._policy.estimate


def episode_run(exp: taskfile.Experiment, controller: str = controllers.MRC) -> Callable[[], None]:
    """(a) One full episode of ``controller``, uninstrumented."""

    def run() -> None:
        episode.run_episode(exp.env, experiment.make_policy(exp, controller))

    return run


def instrumented_run(exp: taskfile.Experiment, clocks: list[Clock]) -> Callable[[], float]:
    """(c) One full episode with its parts timed; appends its Clock to ``clocks``."""

    def run() -> float:
        clock = Clock()
        t0 = time.perf_counter()
        policy = experiment.make_policy(exp, controllers.MRC)
        clock.total["controller"] = time.perf_counter() - t0
        # the model integration: in the predictor's correction (re-prediction through
        # the latency) and command step, in the PD observer's prediction
        for name in ("correct", "predict"):
            setattr(policy.observer, name, clock.wrap("observer", getattr(policy.observer, name)))
        saved = {
            (ArmPhysics, "step"): ArmPhysics.step,
            (TrackingTask, "before_step"): TrackingTask.before_step,
            (TrackingTask, "get_observation"): TrackingTask.get_observation,
            (TrackingTask, "get_reward"): TrackingTask.get_reward,
            (episode, "build_environment"): episode.build_environment,
        }
        names = {
            (ArmPhysics, "step"): "plant",
            (TrackingTask, "before_step"): "task",
            (TrackingTask, "get_observation"): "task",
            (TrackingTask, "get_reward"): "task",
            (episode, "build_environment"): "build",
        }
        try:
            for (owner, attr), fn in saved.items():
                setattr(owner, attr, clock.wrap(names[owner, attr], fn))
            t1 = time.perf_counter()
            episode.run_episode(exp.env, TimedPolicy(policy, clock))  # type: ignore[arg-type]
            elapsed = time.perf_counter() - t1 + clock.total["controller"]
        finally:
            for (owner, attr), fn in saved.items():
                setattr(owner, attr, fn)
        clock.total["episode"] = elapsed
        clocks.append(clock)
        return elapsed

    return run


def model_work_per_period(exp: taskfile.Experiment) -> tuple[float, float]:
    """The controller's model work per control period, counted in one episode.

    (RK4 steps of its MuJoCo model, evaluations of M and b): the observer's
    re-prediction through the latency and the law's look-ahead each run ``substeps``
    RK4 steps ("rk4" prediction; work of the plant's kind) or one M and b evaluation
    ("frozen"). Counted on the Python period (``native = false``); the native one
    makes the same calls but one (it reuses the estimate's M and b for the frozen
    look-ahead).
    """
    count = [0, 0]
    steps = observer.ModelIntegrator.steps
    terms = observer.ModelIntegrator.mass_matrix_and_bias

    def counted(self: observer.ModelIntegrator, q: np.ndarray, qd: np.ndarray, taus: list):
        count[0] += len(taus)
        return steps(self, q, qd, taus)

    def counted_terms(self: observer.ModelIntegrator, q: np.ndarray, qd: np.ndarray):
        count[1] += 1
        return terms(self, q, qd)

    python = dataclasses.replace(exp, options=dataclasses.replace(exp.options, native=False))
    observer.ModelIntegrator.steps = counted  # type: ignore[method-assign]
    observer.ModelIntegrator.mass_matrix_and_bias = counted_terms  # type: ignore[method-assign]
    try:
        ep, _ = episode.run_episode(python.env, experiment.make_policy(python, controllers.MRC))
    finally:
        observer.ModelIntegrator.steps = steps  # type: ignore[method-assign]
        observer.ModelIntegrator.mass_matrix_and_bias = terms  # type: ignore[method-assign]
    periods = len(ep.control_time)
    return count[0] / periods, count[1] / periods


def bare_plant_run(exp: taskfile.Experiment, motor_commands: np.ndarray) -> Callable[[], float]:
    """(b) The episode's plant alone: nstep mj_step per control period, timed."""
    env, task = build_environment(exp.env)
    model = env.physics.model.ptr
    nstep = round(exp.env.control_period / exp.env.timestep)
    data = mujoco.MjData(model)

    def run() -> float:
        mujoco.mj_resetData(model, data)
        data.qpos[:] = task.q0
        mujoco.mj_forward(model, data)
        t0 = time.perf_counter()
        for ctrl in motor_commands:
            data.ctrl[:] = ctrl
            mujoco.mj_step(model, data, nstep)
        elapsed = time.perf_counter() - t0
        if not np.all(np.isfinite(data.qpos)):
            raise RuntimeError("the bare plant diverged")
        return elapsed

    return run


def breakdown(
    clocks: list[Clock], periods: int, t_bare: float, *, native_period: bool = False
) -> tuple[list[str], dict]:
    """(c): the table of the least disturbed instrumented run (warm-up out), its parts [s].

    With ``native_period`` the policy is one C call per period (observer, law,
    adaptation and drive together), reported as one row.
    """
    clock = min(clocks[1:] or clocks, key=lambda c: c.total["episode"]).total
    parts = {k: clock.get(k, 0.0) for k in ("observer", "policy", "plant", "task", "build")}
    parts["controller"] = clock.get("controller", 0.0)
    parts["episode"] = t_inst = clock["episode"]
    parts["rest"] = t_inst - sum(
        parts[k] for k in ("policy", "plant", "task", "build", "controller")
    )

    def row(name: str, seconds: float) -> str:
        return (
            f"| {name} | {seconds * 1e3:.1f} | {seconds / periods * 1e3:.3f} "
            f"| {100 * seconds / t_inst:.1f} % |"
        )

    if native_period:
        policy_rows = [
            row("policy: the period in C (observer, law, adaptation, drive)", parts["policy"])
        ]
        observer_text = ""
    else:
        policy_rows = [
            row("policy: observer (correction, model integration)", parts["observer"]),
            row(
                "policy: control law (3.2), adaptation, drive",
                parts["policy"] - parts["observer"],
            ),
        ]
        observer_text = f", its observer {parts['observer'] / t_bare:.1f}×"
    rows = [
        "| part | total [ms] | per control period [ms] | share |",
        "|---|---:|---:|---:|",
        *policy_rows,
        row("plant stepping (`mj_step` in chunks, recording)", parts["plant"]),
        row("task: driver, sensor, reference, reward", parts["task"]),
        row("environment build (plant compile, path check)", parts["build"]),
        row("controller build (its MuJoCo model, gains)", parts["controller"]),
        row("rest: dm_control loop, bookkeeping, records", parts["rest"]),
        f"| **episode** | {t_inst * 1e3:.1f} | {t_inst / periods * 1e3:.3f} | 100 % |",
        "",
        f"The plant inside the episode costs {parts['plant'] / t_bare:.2f}× the bare "
        "`mj_step` loop (the recording's chunks and row copies); the policy alone is "
        f"{parts['policy'] / t_bare:.2f}× the bare plant{observer_text}.",
    ]
    return rows, parts


def main() -> int:
    """Run the benchmark, print the figures and update docs/performance.md."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    parser.add_argument("--no-write", action="store_true", help="do not touch the docs")
    args = parser.parse_args()
    repeats = 1 if args.quick else 5
    load_before = load_average()

    exp = taskfile.load(TASK)
    env = exp.env
    periods = round(env.duration / env.control_period)
    nstep = round(env.control_period / env.timestep)
    steps = periods * nstep
    ep, _ = episode.run_episode(
        env, experiment.make_policy(exp, controllers.MRC)
    )  # warm-up, commands
    if len(ep.motor_command) != periods:
        raise RuntimeError(f"expected {periods} control periods, got {len(ep.motor_command)}")
    backend = "native" if native.available() else "Python (native unavailable)"

    analytic = dataclasses.replace(
        exp, options=dataclasses.replace(exp.options, observer_integrator="analytic")
    )
    disturbed = taskfile.load(DISTURBED)
    ep_d, _ = episode.run_episode(disturbed.env, experiment.make_policy(disturbed, controllers.MRC))
    alpha = [taskfile.load(path) for path in ALPHA]
    probe = experiment.make_policy(alpha[0], controllers.MRC)
    episode.run_episode(dataclasses.replace(alpha[0].env, duration=0.02), probe)
    alpha_native = probe.native_reason is None
    alpha_runs = {}
    exact_change = {}
    for k, exp_a in enumerate(alpha):
        ep_a, _ = episode.run_episode(exp_a.env, experiment.make_policy(exp_a, controllers.MRC))
        # the same episode with the exact prediction (5 RK4 steps of the model per
        # prediction), and the shipped one with the period in Python
        exact = dataclasses.replace(
            exp_a, options=dataclasses.replace(exp_a.options, prediction="rk4")
        )
        python = dataclasses.replace(
            exp_a, options=dataclasses.replace(exp_a.options, native=False)
        )
        ep_x, _ = episode.run_episode(exact.env, experiment.make_policy(exact, controllers.MRC))
        shipped_m = experiment.episode_metrics(exp_a.env, ep_a)
        exact_m = experiment.episode_metrics(exact.env, ep_x)
        exact_change[k] = (shipped_m["task_rms_after_cut"], exact_m["task_rms_after_cut"])
        alpha_runs[f"exact_alpha{k}"] = episode_run(exact)
        alpha_runs[f"python_alpha{k}"] = episode_run(python)
        alpha_runs[f"episode_alpha{k}"] = episode_run(exp_a)
        alpha_runs[f"pid_alpha{k}"] = episode_run(exp_a, controllers.PID)
        alpha_runs[f"bare_alpha{k}"] = bare_plant_run(exp_a, ep_a.motor_command)
        alpha_runs[f"replay_alpha{k}"] = replay_run(exp_a, ep_a)
    clocks: list[Clock] = []
    clocks_alpha: list[Clock] = []
    samples = interleaved_samples(
        {
            **alpha_runs,
            "episode": episode_run(exp),
            "bare": bare_plant_run(exp, ep.motor_command),
            "replay": replay_run(exp, ep),
            "episode_disturbed": episode_run(disturbed),
            "bare_disturbed": bare_plant_run(disturbed, ep_d.motor_command),
            "replay_disturbed": replay_run(disturbed, ep_d),
            "episode_analytic": episode_run(analytic),
            "episode_pid": episode_run(exp, controllers.PID),
            "instrumented": instrumented_run(exp, clocks),
            "instrumented_alpha0": instrumented_run(alpha[0], clocks_alpha),
        },
        repeats,
    )
    best = {name: min(values) for name, values in samples.items()}

    def spread(episode_key: str, bare_key: str) -> tuple[float, float, float]:
        """Per round: (a)/(b) measured side by side; (min, median, max) over the rounds."""
        ratios = [e / b for e, b in zip(samples[episode_key], samples[bare_key], strict=True)]
        return min(ratios), statistics.median(ratios), max(ratios)

    def seconds(key: str) -> str:
        values = samples[key]
        return f"{min(values):.3f} / {statistics.median(values):.3f} / {max(values):.3f}"

    def floor_text(replay_key: str, bare_key: str) -> str:
        """(d)/(b): the bests' ratio, and the per-round median in brackets."""
        lo, mid, _ = spread(replay_key, bare_key)
        return f"{best[replay_key] / best[bare_key]:.2f} ({mid:.2f})"

    spread_ideal, spread_disturbed = (
        spread("episode", "bare"),
        spread("episode_disturbed", "bare_disturbed"),
    )
    ratio_disturbed = best["episode_disturbed"] / best["bare_disturbed"]
    alpha_rows, alpha_ratios, steps_text, alpha_variants = [], [], [], []
    for k, path in enumerate(ALPHA):
        lo, mid, hi = spread(f"episode_alpha{k}", f"bare_alpha{k}")
        r = best[f"episode_alpha{k}"] / best[f"bare_alpha{k}"]
        r_pid = best[f"pid_alpha{k}"] / best[f"bare_alpha{k}"]
        pid_lo, pid_mid, pid_hi = spread(f"pid_alpha{k}", f"bare_alpha{k}")
        name = path.relative_to(ROOT).as_posix()
        floor = floor_text(f"replay_alpha{k}", f"bare_alpha{k}")
        alpha_rows.append(
            f"| `{name}` | {seconds(f'episode_alpha{k}')} | {seconds(f'bare_alpha{k}')} "
            f"| {r:.2f} | {lo:.2f} / {mid:.2f} / {hi:.2f} | {floor} |"
        )
        alpha_rows.append(
            f"| `{name}`, PID | {seconds(f'pid_alpha{k}')} | {seconds(f'bare_alpha{k}')} "
            f"| {r_pid:.2f} | {pid_lo:.2f} / {pid_mid:.2f} / {pid_hi:.2f} | |"
        )
        alpha_ratios.append(
            f"alpha5 {path.stem} episode / bare plant (a)/(b): {r:.2f}; per round min "
            f"{lo:.2f} median {mid:.2f} max {hi:.2f}; PID {r_pid:.2f} (per round median "
            f"{pid_mid:.2f}); replay (no controller) / bare plant (d)/(b): {floor}"
        )
        r_exact = best[f"exact_alpha{k}"] / best[f"bare_alpha{k}"]
        alpha_variants.append(
            f"`{name}`: with the exact prediction {r_exact:.2f}× "
            f"(its task RMS after 2 s {exact_change[k][1] * 1e3:.2g} mm against the shipped "
            f"{exact_change[k][0] * 1e3:.2g} mm), with the period in Python "
            f"{best[f'python_alpha{k}'] / best[f'bare_alpha{k}']:.2f}×"
        )
    for path, exp_s in ((TASK, exp), *zip(ALPHA, alpha, strict=True)):
        plant_steps = round(exp_s.env.control_period / exp_s.env.timestep)
        model_steps, evaluations = model_work_per_period(exp_s)
        steps_text.append(
            f"`{path.relative_to(ROOT).as_posix()}` ({exp_s.options.prediction}) "
            f"{plant_steps} plant steps, {model_steps:.1f} model steps, "
            f"{evaluations:.1f} evaluations of M and b"
        )
    t_ep, t_bare = best["episode"], best["bare"]
    t_analytic, t_pid = best["episode_analytic"], best["episode_pid"]
    table_c, parts = breakdown(clocks, periods, t_bare)
    t_inst, t_obs, t_policy = parts["episode"], parts["observer"], parts["policy"]
    t_plant, t_task, t_build, t_rest = parts["plant"], parts["task"], parts["build"], parts["rest"]
    periods_a = round(alpha[0].env.duration / alpha[0].env.control_period)
    table_c_alpha, _ = breakdown(
        clocks_alpha, periods_a, best["bare_alpha0"], native_period=alpha_native
    )
    ratio = t_ep / t_bare
    ratio_loop = (t_ep - t_build) / t_bare
    rtf = env.duration / t_ep

    lines = [
        f"Task `tasks/line_ideal.toml`: {env.duration:g} s, plant step {env.timestep * 1e3:g} ms "
        f"(RK4, mode `{env.mode}`), control period {env.control_period * 1e3:g} ms: "
        f"{periods} control periods, {steps} plant steps; MRC with the "
        f"`{exp.options.observer}` observer ({exp.options.substeps} RK4 substeps per "
        f"period), payload adaptation {'on' if exp.options.payload_adaptation else 'off'}; "
        f"passive callback: {backend}.",
        "",
        "### (a), (b) Episode against the bare plant",
        "",
        "| run | wall [s] | real-time factor |",
        "|---|---:|---:|",
        f"| (a) closed-loop episode (`run_episode`, build included) | {t_ep:.3f} | {rtf:.1f} |",
        f"| (b) bare plant, `mj_step` × {nstep} per period, {periods} periods | {t_bare:.3f} "
        f"| {env.duration / t_bare:.1f} |",
        f'| (a\') the same with the analytic model (`observer_integrator = "analytic"`) '
        f"| {t_analytic:.3f} | {env.duration / t_analytic:.1f} |",
        f"| (a'') the PID on the same observer and drive (shipped settings) | {t_pid:.3f} "
        f"| {env.duration / t_pid:.1f} |",
        "",
        f"Ratio (a)/(b): **{ratio:.2f}**, PID (a'')/(b): **{t_pid / t_bare:.2f}** (target "
        f"≤ {TARGET:g}: {'met' if max(ratio, t_pid / t_bare) <= TARGET else 'not met'}); "
        f"without the environment build {ratio_loop:.2f}. With the analytic model "
        f"(a')/(b): {t_analytic / t_bare:.1f}. Real-time factor = simulated s / wall s.",
        "",
        "### The spread: (a)/(b) per round, every task",
        "",
        "Each round runs every figure once, interleaved; the ratio of a round is its episode "
        "over its bare plant, measured side by side. Wall times best / median / worst.",
        "",
        "| task | (a) episode [s] | (b) bare plant [s] | (a)/(b) of the bests "
        "| (a)/(b) per round: min / median / max | (d)/(b): no controller (median) |",
        "|---|---:|---:|---:|---:|---:|",
        f"| `tasks/line_ideal.toml` | {seconds('episode')} | {seconds('bare')} | {ratio:.2f} "
        f"| {spread_ideal[0]:.2f} / {spread_ideal[1]:.2f} / {spread_ideal[2]:.2f} "
        f"| {floor_text('replay', 'bare')} |",
        f"| `tasks/line_disturbed.toml` | {seconds('episode_disturbed')} "
        f"| {seconds('bare_disturbed')} | {ratio_disturbed:.2f} "
        f"| {spread_disturbed[0]:.2f} / {spread_disturbed[1]:.2f} / {spread_disturbed[2]:.2f} "
        f"| {floor_text('replay_disturbed', 'bare_disturbed')} |",
        *alpha_rows,
        "",
        "(d) is the same episode with a policy that costs nothing (the MRC episode's "
        "commands played back open loop, the plant's trajectory checked equal): the "
        "dm_control loop, the task's driver, sensor, reference and reward, and the "
        "recording, with no controller. No controller in Python brings (a)/(b) below it.",
        "",
        'The MJCF arms\' tasks run the "frozen" prediction (one step per period, M '
        "and b held: `[controller] prediction`) and their controller's period in C "
        f"(`hydroarm.native_controller`{'' if alpha_native else ': unavailable in this run'}). "
        "The same episodes otherwise: " + "; ".join(alpha_variants) + ".",
        "",
        "The controller's model work per control period (counted): "
        + "; ".join(steps_text)
        + ". An RK4 model step is the plant's kind of work (four evaluations with the "
        "passive callback): with the exact prediction at 100 Hz on a 1 ms plant (10 plant "
        "steps, 10 model steps of 2 ms) the model alone costs about the plant; the frozen "
        "step needs one evaluation per prediction.",
        "",
        "### (c) Where the episode's time goes (instrumented run)",
        "",
        f"`tasks/line_ideal.toml` ({periods} control periods of {env.control_period * 1e3:g} ms):",
        "",
        *table_c,
        "",
        f"`{ALPHA[0].relative_to(ROOT).as_posix()}` ({periods_a} control periods of "
        f"{alpha[0].env.control_period * 1e3:g} ms, {alpha[0].env.timestep * 1e3:g} ms plant "
        "steps):",
        "",
        *table_c_alpha,
    ]
    ratios = [
        f"episode / bare plant (a)/(b): {ratio:.2f} (target <= {TARGET:g}: "
        f"{'met' if ratio <= TARGET else 'not met'})",
        f"episode without build / bare plant: {ratio_loop:.2f}",
        f"per-round episode / bare plant, line_ideal: min {spread_ideal[0]:.2f} median "
        f"{spread_ideal[1]:.2f} max {spread_ideal[2]:.2f}",
        f"disturbed episode / bare plant (a)/(b): {ratio_disturbed:.2f}; per round min "
        f"{spread_disturbed[0]:.2f} median {spread_disturbed[1]:.2f} max {spread_disturbed[2]:.2f}",
        *alpha_ratios,
        f"replay (no controller) / bare plant (d)/(b), line_ideal: {floor_text('replay', 'bare')}",
        f"replay (no controller) / bare plant (d)/(b), line_disturbed: "
        f"{floor_text('replay_disturbed', 'bare_disturbed')}",
        f"PID episode / bare plant: {t_pid / t_bare:.2f}",
        f"episode with the analytic model / bare plant: {t_analytic / t_bare:.2f}",
        f"real-time factor of the episode (simulated s / wall s): {rtf:.2f}",
        f"real-time factor of the bare plant: {env.duration / t_bare:.2f}",
        f"policy / episode: {t_policy / t_inst:.3f}",
        f"observer / policy: {t_obs / t_policy:.3f}",
        f"plant stepping / episode: {t_plant / t_inst:.3f}",
        f"rest (task, build, bookkeeping) / episode: {(t_task + t_build + t_rest) / t_inst:.3f}",
        f"plant stepping in the episode / bare plant: {t_plant / t_bare:.2f}",
    ]

    header = [
        "## Closed-loop benchmark (`bench/bench_closed_loop.py`)",
        "",
        f"Measured {time.strftime('%Y-%m-%d')} in one run: {platform.platform()}, "
        f"{os.cpu_count()} cores, Python {platform.python_version()}, "
        f"mujoco {mujoco.__version__}{', quick run' if args.quick else ''}. Best of "
        f"{repeats} interleaved repeats (the spread below); load average before / after: "
        f"{load_before} / {load_average()} (above 0: other processes shared the "
        f"{os.cpu_count()} cores, and the figures are provisional).",
        "",
    ]
    publish("bench_closed_loop", header + lines, ratios, write=not args.no_write)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
