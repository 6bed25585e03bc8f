"""The reproduction report (``hydroarm reproduce`` → docs/reproduction.md).

Runs the paper's four tasks with both controllers, checks each claim of §4.2
against the measured numbers, and measures how much the outcome depends on each
reading of an ambiguous passage (actuator delay model, control rate, transmission,
observer initialisation, where the observer's PD term acts), then shows a setting
under which the claims do hold. Nothing in the report is typed in by hand: every
number comes from the runs made while generating it.
"""

from __future__ import annotations

import dataclasses
import datetime
import platform
import time
import tomllib
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np

from hydroarm import experiment, taskfile
from hydroarm.controllers import MRCGains, PIDGains
from hydroarm.dynamics import AnalyticModel
from hydroarm.episode import DivergedError, run_episode
from hydroarm.params import Water
from hydroarm.taskfile import Experiment

TASK_FILES = ("line_ideal", "line_disturbed", "circle_ideal", "circle_disturbed")
CUT = experiment.TRANSIENT_CUTOFF

#: Thresholds of the claim checks, written into the report.
CONVERGED_FINAL = 0.01  # m, final task error
EQUAL_RATIO = 2.0  # ideal: task ISE of the two controllers within this factor
QUIET_TORQUE = 1.0  # N·m, motor torque after the initial stage


@dataclasses.dataclass(frozen=True)
class Outcome:
    """What the report needs of one episode."""

    task_rms_after: float
    task_final: float
    task_max: float
    task_ise: float
    motor_peak: float
    motor_peak_after: float
    saturated_before: float
    saturated_after: float
    observer_rms: float
    diverged: bool = False


def _outcome(exp: Experiment, name: str) -> Outcome:
    env = exp.env
    try:
        ep, _ = run_episode(env, experiment.make_policy(exp, name))
    except DivergedError:
        nan = float("nan")
        return Outcome(nan, nan, nan, nan, nan, nan, nan, nan, nan, diverged=True)
    met = experiment.episode_metrics(env, ep)
    err = np.linalg.norm(ep.p_des - ep.p, axis=1)
    after = ep.time >= CUT
    sat = np.abs(ep.motor) >= env.actuator.saturation * (1 - 1e-9)
    return Outcome(
        task_rms_after=met["task_rms_after_cut"],
        task_final=float(err[-1]),
        task_max=met["task_max"],
        task_ise=met["task_ise"],
        motor_peak=met["motor_peak"],
        motor_peak_after=float(np.abs(ep.motor[after]).max()),
        saturated_before=float(sat[~after].any(axis=1).mean()),
        saturated_after=float(sat[after].any(axis=1).mean()),
        observer_rms=met["observer_rms"],
    )


def _run(exp: Experiment, tick: Callable[[int], None]) -> dict[str, Outcome]:
    out = {}
    for name in experiment.CONTROLLERS:
        out[name] = _outcome(exp, name)
        tick(1)
    return out


def _with(
    exp: Experiment,
    *,
    actuator: dict | None = None,
    sensor: dict | None = None,
    options: dict | None = None,
    env: dict | None = None,
) -> Experiment:
    e = exp.env
    new_env = dataclasses.replace(
        e,
        actuator=dataclasses.replace(e.actuator, **(actuator or {})),
        sensor=dataclasses.replace(e.sensor, **(sensor or {})),
        **(env or {}),
    )
    return dataclasses.replace(
        exp, env=new_env, options=dataclasses.replace(exp.options, **(options or {}))
    )


def _rate(exp: Experiment, period: float) -> Experiment:
    """The same experiment with the controller, sensor and latency at ``period``."""
    return _with(
        exp, actuator={"control_period": period}, sensor={"period": period, "response_time": period}
    )


def working(exp: Experiment) -> Experiment:
    """The setting under which the claims are checked again (see the report)."""
    fast = _rate(exp, 0.02)
    return _with(
        fast,
        actuator={"delay": 0.001, "compensate_efficiency": True},
        options={"model_actuator_lag": True, "compensate_sensor_delay": True},
    )


# --- claims ----------------------------------------------------------------------------


def _fmt(x: float, digits: int = 3) -> str:
    if x != x:  # NaN
        return "diverged"
    return f"{x:.{digits}g}"


def _claims(res: dict[str, dict[str, Outcome]]) -> list[tuple[str, str, str]]:
    """(claim, measured, verdict) rows from the four tasks' outcomes."""
    rows = []
    for traj in ("line", "circle"):
        ideal, dist = res.get(f"{traj}_ideal"), res.get(f"{traj}_disturbed")
        if ideal:
            a, b = ideal["mrc"].task_ise, ideal["pid"].task_ise
            ratio = max(a, b) / min(a, b) if min(a, b) > 0 else float("inf")
            ok = ratio <= EQUAL_RATIO and all(
                o.task_final < CONVERGED_FINAL for o in ideal.values()
            )
            rows.append(
                (
                    f"{traj}, ideal: both controllers almost equal (task ISE within "
                    f"{EQUAL_RATIO:g}× and both converge)",
                    f"ISE MRC {_fmt(a)} / PID {_fmt(b)} m²·s; final error MRC "
                    f"{_fmt(ideal['mrc'].task_final)} / PID {_fmt(ideal['pid'].task_final)} m",
                    "holds" if ok else "does not hold",
                )
            )
        if dist:
            m, p = dist["mrc"].task_rms_after, dist["pid"].task_rms_after
            rows.append(
                (
                    f"{traj}, disturbed: the proposed controller adapts better (lower task "
                    f"RMS error after {CUT:g} s)",
                    f"MRC {_fmt(m)} m, PID {_fmt(p)} m",
                    "holds" if m < p else "does not hold",
                )
            )
            for name, o in dist.items():
                rows.append(
                    (
                        f"{traj}, disturbed, {name.upper()}: motor torques within "
                        f"±{QUIET_TORQUE:g} N·m after the initial stage (t ≥ {CUT:g} s)",
                        f"peak {_fmt(o.motor_peak_after)} N·m",
                        "holds" if o.motor_peak_after <= QUIET_TORQUE else "does not hold",
                    )
                )
                rows.append(
                    (
                        f"{traj}, disturbed, {name.upper()}: saturation ±5 N·m reached in the "
                        f"initial stage only",
                        f"saturated {100 * o.saturated_before:.0f} % of t < {CUT:g} s, "
                        f"{100 * o.saturated_after:.0f} % after",
                        "holds"
                        if o.saturated_before > 0 and o.saturated_after == 0
                        else "does not hold",
                    )
                )
        for cond, group in (("ideal", ideal), ("disturbed", dist)):
            if not group:
                continue
            for name, o in group.items():
                rows.append(
                    (
                        f"{traj}, {cond}, {name.upper()}: errors converge (final task error "
                        f"< {CONVERGED_FINAL:g} m)",
                        f"{_fmt(o.task_final)} m",
                        "holds" if o.task_final < CONVERGED_FINAL else "does not hold",
                    )
                )
    return rows


def _claims_table(res: dict[str, dict[str, Outcome]]) -> list[str]:
    lines = ["| claim of §4.2 | measured | verdict |", "| --- | --- | --- |"]
    for claim, measured, verdict in _claims(res):
        lines.append(f"| {claim} | {measured} | **{verdict}** |")
    return lines


def _results_table(res: dict[str, dict[str, Outcome]]) -> list[str]:
    lines = [
        f"| task | controller | task RMS after {CUT:g} s [m] | final [m] | max [m] | "
        f"motor peak [N·m] | motor peak after {CUT:g} s [N·m] | saturated before / after "
        f"{CUT:g} s | observer RMS [rad] |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for task, group in res.items():
        for name, o in group.items():
            lines.append(
                f"| {task} | {name.upper()} | {_fmt(o.task_rms_after)} | {_fmt(o.task_final)} "
                f"| {_fmt(o.task_max)} | {_fmt(o.motor_peak)} | {_fmt(o.motor_peak_after)} | "
                f"{100 * o.saturated_before:.0f} % / {100 * o.saturated_after:.0f} % | "
                f"{_fmt(o.observer_rms)} |"
            )
    return lines


def _summary(res: dict[str, dict[str, Outcome]], where: str) -> str:
    rows = _claims(res)
    held = [c for c, _, v in rows if v == "holds"]
    if not held:
        return f"**Plainly: {where}, none of the {len(rows)} checks holds.**"
    if len(held) == len(rows):
        return f"**{where.capitalize()}, all {len(rows)} checks hold.**"
    return (
        f"**{where.capitalize()}, {len(held)} of the {len(rows)} checks hold:** "
        + "; ".join(held)
        + "."
    )


def _tuned_section(
    tuned: Path | None, res: dict[str, dict[str, Outcome]] | None, exp: Experiment
) -> list[str]:
    if res is None or tuned is None:
        return []
    g = with_gains(exp, tuned)

    def diag(v: tuple[float, ...]) -> str:
        return "diag(" + ", ".join(f"{x:.4g}" for x in v) + ")"

    return [
        "## 5. With gains tuned on this plant (Taguchi + GA, §4.2)",
        "",
        f"The gains of `{tuned}`, written by `hydroarm tune tasks/tune_paper.toml` "
        "(procedure and run: `docs/tuning.md`): MRC K_P = "
        f"{diag(g.mrc.K_P)}, K_D = {diag(g.mrc.K_D)}; PID K_P = {diag(g.pid.K_P)}, "
        f"K_I = {diag(g.pid.K_I)}, K_D = {diag(g.pid.K_D)}; everything else as in "
        "section 1 (the paper's settings).",
        "",
        *_results_table(res),
        "",
        *_claims_table(res),
        "",
        _summary(res, "with the tuned gains"),
        "",
    ]


# --- analytic stability checks ---------------------------------------------------------------


def _lag_roots(exp: Experiment) -> list[str]:
    """Largest real part of the roots of τs³ + s² + K_D s + K_P per joint."""
    tau = exp.env.actuator.delay
    lines = []
    for j in range(3):
        kp, kd = exp.mrc.K_P[j], exp.mrc.K_D[j]
        re = max(np.roots([tau, 1.0, kd, kp]).real)
        routh = kd > tau * kp
        lines.append(
            f"| joint {j + 1} | {kp:g} | {kd:g} | {_fmt(re)} | "
            f"{'stable' if routh else 'unstable'} (K_D {'>' if routh else '≤'} τ·K_P = "
            f"{tau * kp:g}) |"
        )
    return lines


def _payload_paragraph(exp: Experiment) -> str:
    """How far the observer's PD term must be stretched to hold the unknown payload."""
    from hydroarm import trajectories
    from hydroarm.params import ArmParams

    env = exp.env
    traj = env.trajectory()
    q_end = trajectories.JointReference(env.nominal_arm(), traj, elbow=env.elbow).sample(
        env.duration
    )[0]
    nominal = AnalyticModel(ArmParams.paper(), Water()).restoring(q_end)
    loaded = AnalyticModel(ArmParams.paper(payload=env.payload), Water()).restoring(q_end)
    extra = loaded - nominal
    L = np.array(exp.observer.L)

    def vec(v: np.ndarray) -> str:
        return ", ".join(_fmt(float(np.round(x, 9)) + 0.0) for x in v)

    return (
        f"**The unknown payload and the observer's stiffness.** Neither controller's model "
        f"knows the {env.payload:g} kg payload. At the end of the line it needs "
        f"({vec(extra)}) N·m more at the joints; the only "
        "feedback from the measured joints is the observer's PD term, whose stiffness "
        f"L = diag({', '.join(f'{x:g}' for x in L)}) N·m/rad balances that only at an "
        f"observer error of about ({vec(extra / L)}) rad, "
        "and the weight's own negative stiffness adds to it. No integral acts on the "
        "measured error (in the default structure the PID's integral acts on the model's "
        "error), so with Table 2's "
        "observer gains a large steady error under the payload is structural."
    )


def _pid_sampling(exp: Experiment) -> list[str]:
    """Eigenvalues of the sampled derivative action I − T M⁻¹ K_D at the line's start."""
    env = exp.env
    model = AnalyticModel(env.nominal_arm(), Water())
    from hydroarm import trajectories

    q0 = trajectories.initial_joints(
        env.nominal_arm(), env.trajectory(), env.initial_error, elbow=env.elbow
    )
    M = model.mass_matrix(q0)
    lines = []
    for period in (0.1, 0.05, 0.02):
        eig = np.linalg.eigvals(np.eye(3) - period * np.linalg.solve(M, np.diag(exp.pid.K_D)))
        worst = float(np.max(np.abs(eig)))
        lines.append(
            f"| {period * 1000:g} ms | {', '.join(_fmt(float(e.real)) for e in sorted(eig.real))}"
            f" | {'stable' if worst < 1 else 'unstable'} |"
        )
    return lines


# --- the report ------------------------------------------------------------------------------


def with_gains(exp: Experiment, path: Path) -> Experiment:
    """``exp`` with the ``[controller.mrc]`` / ``[controller.pid]`` gains of a TOML file.

    Such a file is what ``hydroarm tune`` writes (``best_gains.toml``).
    """
    doc = tomllib.loads(path.read_text())
    ctrl = doc.get("controller", {})
    return dataclasses.replace(
        exp,
        mrc=MRCGains.from_mapping(ctrl.get("mrc", exp.mrc.as_dict())),
        pid=PIDGains.from_mapping(ctrl.get("pid", exp.pid.as_dict())),
    )


def generate(
    *,
    tasks_dir: Path = Path("tasks"),
    tuned: Path | None = None,
    progress: Callable[[int], None] | None = None,
    set_total: Callable[[int], None] | None = None,
) -> str:
    """Run everything and return the Markdown report.

    Args:
        tasks_dir: folder of the paper's task files.
        tuned: a gains file from ``hydroarm tune``; if given (and present), the four
            tasks are run with those gains too (section 5).
        progress: called with 1 per episode.
        set_total: called once with the number of episodes.
    """
    started = time.perf_counter()
    tick = progress or (lambda _n: None)
    base = {name: taskfile.load(tasks_dir / f"{name}.toml") for name in TASK_FILES}
    line_ideal, line_dist = base["line_ideal"], base["line_disturbed"]
    variants: list[tuple[str, str, Callable[[Experiment], Experiment]]] = [
        ("actuator delay", "first-order lag, τ = 0.2 s (paper reading, default)", lambda e: e),
        (
            "actuator delay",
            "dead time 0.2 s",
            lambda e: _with(e, actuator={"delay_model": "transport"}),
        ),
        ("actuator delay", "none (τ = 1 ms)", lambda e: _with(e, actuator={"delay": 0.001})),
        ("control rate", "50 ms", lambda e: _rate(e, 0.05)),
        ("control rate", "20 ms", lambda e: _rate(e, 0.02)),
        ("transmission", "gear 50", lambda e: _with(e, actuator={"gear_ratio": 50.0})),
        ("transmission", "gear 200", lambda e: _with(e, actuator={"gear_ratio": 200.0})),
        (
            "observer initialisation",
            "at q_d(0)",
            lambda e: _with(e, options={"observer_init": "reference"}),
        ),
        (
            "observer PD term",
            "drives the model (Luenberger)",
            lambda e: _with(e, options={"structure": "luenberger"}),
        ),
        (
            "observer model",
            "with actuator lag and sensor latency",
            lambda e: _with(
                e, options={"model_actuator_lag": True, "compensate_sensor_delay": True}
            ),
        ),
    ]
    use_tuned = tuned is not None and tuned.exists()
    total = 2 * (len(TASK_FILES) * (3 if use_tuned else 2) + len(variants) * 2)
    if set_total is not None:
        set_total(total)

    paper = {name: _run(exp, tick) for name, exp in base.items()}
    sens = []
    for knob, value, change in variants:
        sens.append((knob, value, _run(change(line_ideal), tick), _run(change(line_dist), tick)))
    fixed = {name: _run(working(exp), tick) for name, exp in base.items()}
    tuned_res = (
        {name: _run(with_gains(exp, tuned), tick) for name, exp in base.items()}
        if use_tuned
        else None
    )

    w = working(line_ideal)
    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    out = [
        "# Reproduction of the paper's results",
        "",
        f"Generated by `hydroarm reproduce` on {now} (mujoco {mujoco.__version__}, "
        f"Python {platform.python_version()}, {platform.machine()}). Every number below "
        "comes from the runs made to write this file; regenerate it with "
        f"`hydroarm reproduce` (this run: {total} episodes in "
        f"{(time.perf_counter() - started) / 60:.1f} min).",
        "",
        "The paper's tasks are `tasks/line_ideal.toml`, `tasks/line_disturbed.toml`, "
        "`tasks/circle_ideal.toml` and `tasks/circle_disturbed.toml`: Table 2 gains, "
        "100 ms control period, 200 ms actuator delay (read as a first-order lag), 95 % "
        "efficiency, ±5 N·m motor saturation behind a gear of 100 (not in the paper, "
        "`docs/errata.md`), joint sensors every 100 ms with 100 ms latency, and in the "
        "disturbed condition 10 % parameter uncertainty, a 10 kg payload, a 0.5 m/s "
        "current at 45° side slip and 45° attack and N(0.01, 0.01²) rad sensor noise on "
        "MuJoCo's own fluid model (mode `mujoco`). The ideal condition runs on the plant "
        "whose hydrodynamics equal the controller's model (mode `paper`). Initial "
        "task-space error (0.1, 0.3, 0.25) m (desired − actual). Metrics: task error "
        "‖p_d − p‖ sampled every 10 ms; motor torque is the command on the motor side. "
        "The runs are deterministic for their seeds, but those whose loops are unstable "
        "are chaotic: their third digits change with floating-point round-off (a "
        "different order of operations in the model).",
        "",
        "## 1. With the paper's settings",
        "",
        *_results_table(paper),
        "",
        *_claims_table(paper),
        "",
        _summary(paper, "with the paper's settings"),
        "",
        "## 2. Why: two stability limits the paper's settings cross",
        "",
        "**The 200 ms actuator lag and the MRC gains.** The backstepping law makes the "
        "error of the (model) joint obey ë + K_D ė + K_P e = 0. Behind a first-order lag "
        "of time constant τ the loop's characteristic polynomial is "
        "τs³ + s² + K_D s + K_P, which by the Routh criterion is stable only if "
        "K_D > τ·K_P. Table 2's lightly damped gains (damping ratios 0.22–0.29) fail it "
        "on two joints:",
        "",
        "| joint | K_P [1/s²] | K_D [1/s] | largest real part of the roots [1/s] | Routh |",
        "| --- | --- | --- | --- | --- |",
        *_lag_roots(line_ideal),
        "",
        "**The 100 ms sampling and the PID derivative gains.** Between samples the "
        "derivative action on a held torque updates the velocity by (I − T M⁻¹ K_D); "
        "its eigenvalues must lie in (−1, 1). With the controller's model at the line's "
        "start configuration:",
        "",
        "| control period T | eigenvalues of I − T M⁻¹ K_D | sampled derivative action |",
        "| --- | --- | --- |",
        *_pid_sampling(line_ideal),
        "",
        _payload_paragraph(line_dist),
        "",
        "## 3. How much each reading matters (line, one knob changed from section 1)",
        "",
        "Task RMS error after the initial stage [m] and motor peak after it [N·m].",
        "",
        "| knob | value | ideal MRC | ideal PID | disturbed MRC | disturbed PID |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for knob, value, ideal, dist in sens:
        cells = [
            f"{_fmt(g[c].task_rms_after)} m, {_fmt(g[c].motor_peak_after)} N·m"
            for g in (ideal, dist)
            for c in ("mrc", "pid")
        ]
        out.append(f"| {knob} | {value} | " + " | ".join(cells) + " |")
    out += [
        "",
        "## 4. A setting under which the claims are checked again",
        "",
        f"The same four tasks with the controller, sensor and latency at "
        f"{w.env.control_period * 1000:g} ms instead of 100 ms, the actuator lag "
        f"reduced to {w.env.actuator.delay * 1000:g} ms, the drive compensating its known "
        "efficiency, and the observer's model aware of the actuator lag and the sensor "
        "latency (everything else, gains included, as in section 1):",
        "",
        *_results_table(fixed),
        "",
        *_claims_table(fixed),
        "",
        _summary(fixed, "in this setting"),
        "",
        *_tuned_section(tuned, tuned_res, base["line_ideal"]),
        "## 6. Readings of the paper used here",
        "",
        "Each is a knob of the task files; the reasons are in `docs/errata.md`.",
        "",
        "- Actuator delay: first-order lag (default) or dead time (`[actuator] "
        "delay_model`); transmission gear 100 (`gear_ratio`); efficiency a loss unless "
        "`compensate_efficiency`.",
        "- Sensor response time: a latency of one sample (`[sensor] response_model`).",
        "- Observer: (2.7) says the manipulator's input is τ_RC + τ_RO, so by default the "
        "observer's PD term τ_RO acts on the plant and the model runs on τ_RC "
        '(`[controller] structure = "reference"`); `"luenberger"` feeds it to the '
        "model instead. q̃̇_obs is the backward difference of q̃_obs between samples; the "
        "model is integrated with RK4 substeps; it starts at the first measurement "
        "(`observer_init`).",
        "- Table 2: PID K_P = diag(60, 80, 75), K_D = diag(35, 40, 50), K_I = diag(3, 5, 8); "
        "MRC K_P = diag(5, 10, 12), K_D = diag(1, 1.5, 2); observer L = diag(10, 16, 18), "
        "L_D = diag(8, 10, 11).",
        "- The initial task-space error is desired − actual (the other sign puts the "
        "start out of reach).",
        "",
    ]
    return "\n".join(out)
