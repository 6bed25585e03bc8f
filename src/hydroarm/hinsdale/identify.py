"""``hydroarm identify``: the uncertain parameters fitted to the training trials, in two stages.

Both stages use ``scipy.optimize.least_squares`` (trust-region reflective, within
:data:`~hydroarm.hinsdale.config.BOUNDS`) on the training trials only
(:data:`~hydroarm.hinsdale.data.TRAINING`), each trial weighted by 1/√n so that each
counts alike (the cost is the sum of the trials' mean squared errors):

1. The attitude set, :data:`~hydroarm.hinsdale.config.FITTED` (the centre-of-buoyancy
   offsets, the rotational damping's scale, the links' drag scale, the IMU's mounting
   roll and pitch, the joint record's clock offset), on the roll and pitch errors
   against the IMU [deg] (:func:`residuals`).
2. The heave set, :data:`~hydroarm.hinsdale.config.HEAVE` (a net-buoyancy offset, the
   translational damping's linear and quadratic scales, a horizontal current in the
   pool), the attitude set held at
   stage 1's values, on the position errors against motion capture (x, y, z in the
   pool frame, z up, [m], weighted by :data:`POSITION_WEIGHT`) together with the same
   roll and pitch errors (:func:`heave_residuals`), on the training trials that start
   freely (:data:`FORCED_START`).

Two stages rather than one fit of both: the attitude set is fitted as before, on the
attitude alone, so that the position's larger, slower errors (a start's transient
carried for 20 s) cannot pull it; the heave set then keeps the attitude errors in its
cost so that it cannot buy position at the attitude's expense (its damping and current
act at the vehicle's origin while the arm's links hang off it, and turn the vehicle a
little). The Jacobian is forward differences of the replays (counted
in the evaluations); the parameters' 1σ confidence is √diag(s²(JᵀJ)⁻¹) with s² the
residual variance — optimistic, since the errors of neighbouring samples are correlated
(a trial's error is mostly a slow wave), so read it as a lower bound.

With ``trim=True`` (``hydroarm identify --trim``) every replay carries its trial's own
trim (``Params.trim``, :func:`hydroarm.hinsdale.replay.trim_moment`), which sets the
attitude at rest in the first pose, and the attitude stage fits
:data:`~hydroarm.hinsdale.config.TRIMMED` (what shapes the response to the arm's
motion) instead of :data:`~hydroarm.hinsdale.config.FITTED`.

The result is a task-file table (:func:`write_table`): ``[hinsdale]`` (what
``validate`` reads), ``[hinsdale_confidence]`` and ``[hinsdale_fit]`` (the split, the
test trials' median RMSE before and after).
"""

from __future__ import annotations

import dataclasses
import math
import statistics
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from hydroarm import outputs
from hydroarm.hinsdale import config, data, model, replay
from hydroarm.hinsdale.config import Params
from hydroarm.params import ParameterError

#: Typical size of each parameter (least_squares' ``x_scale``) and its finite-difference step.
SCALE = {
    "cob_dx": 0.005,
    "cob_dy": 0.005,
    "cob_dz": 0.005,
    "rot_damping": 0.5,
    "link_drag": 0.5,
    "imu_roll": 0.01,
    "imu_pitch": 0.01,
    "joint_lead": 0.1,
    "buoyancy_offset": 0.05,
    "trans_linear": 20.0,
    "trans_quadratic": 20.0,
    "current_x": 0.005,
    "current_y": 0.005,
}
STEP = {k: v / 10.0 for k, v in SCALE.items()}
#: The heave stage's weight of the position errors against the attitude's [deg/m]: about
#: the training trials' median roll and pitch RMSE after the attitude stage (0.3°) over
#: their median position RMSE (0.06–0.08 m), so that either's typical error counts alike.
POSITION_WEIGHT = 5.0
#: A training trial starting faster than this [m/s] (the replay's initial velocity, a
#: line through the mocap's ±0.1 s) is left out of the heave stage: the free vehicle
#: rises at 1–3 cm/s, and the four that start at 6–16 cm/s (003-1, 005-1, 006-3, 009-1)
#: lose much of it within a second or two, a force of newtons the unactuated model does
#: not have (the thrusters running down, or the vehicle let go): fitted, they would set
#: the damping alone (99 % of the training trials' position MSE, published configuration).
FORCED_START = 0.05
#: A diverged replay's residual: far from any fit (deg for the attitude, m for the position).
DIVERGED = {"attitude": 1e3, "position": 10.0}


@dataclasses.dataclass(frozen=True)
class Stage:
    """One stage's least-squares result.

    Attributes:
        names: the parameters fitted.
        params: every parameter after it.
        sigma: parameter → 1σ [its unit].
        evaluations: replays of the training set made.
        cost_before: the training cost (Σ trial MSE, deg² or m²) at the start.
        cost_after: and at the end.
    """

    names: tuple[str, ...]
    params: Params
    sigma: dict
    evaluations: int
    cost_before: float
    cost_after: float


@dataclasses.dataclass(frozen=True)
class Fit:
    """What :func:`identify` found.

    Attributes:
        params: the fitted parameters (both stages).
        sigma: parameter → 1σ [its unit].
        evaluations: replays of the training set made by the attitude stage.
        cost_before: the attitude stage's training cost (Σ trial MSE, deg²) at the start.
        cost_after: and at its end.
        test_before: test trials' median roll, pitch RMSE [deg], published parameters.
        test_after: the same with the fitted ones (both stages).
        training: the trials fitted.
        test: the trials held out.
        heave_evaluations: replays of the training set made by the heave stage.
        position_cost_before: the heave stage's training cost at its start (Σ trial MSE
            of the attitude [deg²] and the weighted position [(deg/m · m)²]).
        position_cost_after: and at its end.
        test_attitude_stage: test trials' median roll, pitch RMSE [deg] after the
            attitude stage alone.
        test_position: test trials' median position RMSE [m]: published, after the
            attitude stage, after both.
        heave_training: the training trials the heave stage fitted (the free starts).
    """

    params: Params
    sigma: dict
    evaluations: int
    cost_before: float
    cost_after: float
    test_before: tuple[float, float]
    test_after: tuple[float, float]
    training: tuple[str, ...]
    test: tuple[str, ...]
    heave_evaluations: int = 0
    position_cost_before: float = math.nan
    position_cost_after: float = math.nan
    test_attitude_stage: tuple[float, float] = (math.nan, math.nan)
    test_position: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    heave_training: tuple[str, ...] = ()


def _attitude_error(r: replay.Replay) -> np.ndarray:
    err = np.degrees(r.sim - r.imu)
    if not np.all(np.isfinite(err)):
        err = np.full_like(err, DIVERGED["attitude"])
    return err.ravel() / math.sqrt(err.shape[0])


def _position_error(r: replay.Replay) -> np.ndarray:
    err = r.sim_pos - r.pos
    seen = np.all(np.isfinite(r.pos), axis=1)
    if r.diverged or not np.all(np.isfinite(r.sim_pos)):
        err = np.full_like(err, DIVERGED["position"])
    err[~seen] = 0.0
    return err.ravel() / math.sqrt(max(int(seen.sum()), 1))


def residuals(trials: Sequence[data.Trial], params: Params) -> np.ndarray:
    """Roll and pitch errors [deg] of every trial, each trial scaled by 1/√n."""
    p = model.build(params)
    return np.concatenate([_attitude_error(replay.replay(t, p)) for t in trials])


def position_residuals(trials: Sequence[data.Trial], params: Params) -> np.ndarray:
    """Position errors [m] (x, y, z of the pool frame, z up) of every trial, scaled by 1/√n.

    Samples in the mocap's drop-outs count zero (n is the trial's samples with mocap).
    """
    p = model.build(params)
    return np.concatenate([_position_error(replay.replay(t, p)) for t in trials])


def heave_residuals(trials: Sequence[data.Trial], params: Params) -> np.ndarray:
    """The heave stage's residuals: the attitude's [deg] and the weighted position's.

    :func:`residuals` and :func:`position_residuals` × :data:`POSITION_WEIGHT` [deg/m],
    from one replay per trial.
    """
    p = model.build(params)
    out = []
    for t in trials:
        r = replay.replay(t, p)
        out += [_attitude_error(r), POSITION_WEIGHT * _position_error(r)]
    return np.concatenate(out)


def start_speed(trial: data.Trial, p: model.Plant) -> float:
    """The speed [m/s] the replay of ``trial`` starts with (its initial velocity's norm)."""
    t0 = trial.window[0] + replay.MARGIN
    return float(np.linalg.norm(replay.initial_state(trial, p, t0)[1][:3]))


def free_starts(trials: Sequence[data.Trial]) -> list[data.Trial]:
    """The trials starting no faster than :data:`FORCED_START` (the heave stage's)."""
    p = model.build()
    return [t for t in trials if start_speed(t, p) <= FORCED_START]


def median_rmse(trials: Sequence[data.Trial], params: Params) -> tuple[float, float]:
    """The trials' median roll and pitch RMSE [deg] against the IMU."""
    roll, pitch, _ = median_scores(trials, params)
    return roll, pitch


def median_scores(trials: Sequence[data.Trial], params: Params) -> tuple[float, float, float]:
    """The trials' median roll, pitch RMSE [deg] and position RMSE [m]."""
    p = model.build(params)
    scores = [replay.scores(replay.replay(t, p)) for t in trials]
    return tuple(
        statistics.median(s[k] for s in scores)
        for k in ("roll_rmse_deg", "pitch_rmse_deg", "position_rmse_m")
    )


def fit_stage(
    residual: Callable[[Sequence[data.Trial], Params], np.ndarray],
    training: Sequence[data.Trial],
    base: Params,
    names: Sequence[str],
    *,
    max_iterations: int,
    progress: Callable[[int], None] | None = None,
) -> Stage:
    """Fit the parameters ``names`` of ``base`` to ``residual`` on ``training``.

    Args:
        residual: :func:`residuals`, :func:`position_residuals` or :func:`heave_residuals`.
        training: the trials fitted.
        base: the starting point; every other parameter is held.
        names: the parameters fitted (keys of :data:`SCALE`).
        max_iterations: at most this many Jacobians (each ``len(names)`` + 1 replays of
            the training set).
        progress: called with 1 after every replay of the training set.

    Raises:
        ValueError: ``max_iterations`` below 2 (``least_squares``' first evaluation is
            the start, so one would fit nothing).
    """
    if max_iterations < 2:
        raise ValueError(
            f"max_iterations = {max_iterations}: 2 or more (the first evaluation is the start)"
        )
    names = tuple(names)
    x0 = base.vector(names)
    lower = np.array([config.BOUNDS[f][0] for f in names])
    upper = np.array([config.BOUNDS[f][1] for f in names])
    step = np.array([STEP[f] for f in names])
    count = [0]
    cache: dict[bytes, np.ndarray] = {}

    def f(x: np.ndarray) -> np.ndarray:
        key = np.asarray(x, float).tobytes()
        if key not in cache:
            cache[key] = residual(training, base.with_vector(np.clip(x, lower, upper), names))
            count[0] += 1
            if progress is not None:
                progress(1)
        return cache[key]

    def jac(x: np.ndarray) -> np.ndarray:
        f0 = f(x)
        cols = []
        for i in range(x.size):
            h = step[i] if x[i] + step[i] <= upper[i] else -step[i]
            xi = x.copy()
            xi[i] += h
            cols.append((f(xi) - f0) / h)
        return np.stack(cols, axis=1)

    r0 = f(x0)
    sol = least_squares(
        f,
        x0,
        jac=jac,
        bounds=(lower, upper),
        x_scale=np.array([SCALE[n] for n in names]),
        max_nfev=max_iterations,
        method="trf",
    )
    J = sol.jac
    dof = max(sol.fun.size - x0.size, 1)
    s2 = float(sol.fun @ sol.fun) / dof
    try:
        cov = np.linalg.inv(J.T @ J) * s2
        sigma = {n: float(math.sqrt(max(cov[i, i], 0.0))) for i, n in enumerate(names)}
    except np.linalg.LinAlgError:
        sigma = {n: math.inf for n in names}
    return Stage(
        names=names,
        params=base.with_vector(np.clip(sol.x, lower, upper), names),
        sigma=sigma,
        evaluations=count[0],
        cost_before=float(r0 @ r0),
        cost_after=float(sol.fun @ sol.fun),
    )


def identify(
    training: Sequence[data.Trial],
    test: Sequence[data.Trial],
    *,
    start: Params | None = None,
    max_iterations: int = 6,
    heave_iterations: int = 8,
    trim: bool = False,
    progress: Callable[[int], None] | None = None,
) -> Fit:
    """Fit the attitude set, then the heave set, on ``training``; score ``test`` around it.

    Args:
        training: the trials fitted.
        test: trials held out (only scored).
        start: the starting point (default: the published configuration).
        max_iterations: the attitude stage's Jacobians at most (each ``len(FITTED)`` + 1
            replays of the training set), 2 or more.
        heave_iterations: the heave stage's (each ``len(HEAVE)`` + 1 replays); 0 skips it,
            else 2 or more.
        trim: every trial with its own trim, and the attitude stage fitting
            :data:`~hydroarm.hinsdale.config.TRIMMED` (``start``'s other values held).
        progress: called with 1 after every replay of the training set.

    Raises:
        ValueError: ``max_iterations`` below 2 or ``heave_iterations`` 1 (either stage
            would take no step), before anything is replayed.
    """
    if max_iterations < 2 or heave_iterations == 1:
        raise ValueError(
            f"max_iterations = {max_iterations}, heave_iterations = {heave_iterations}: "
            "each stage 2 or more (the first evaluation is the start; 0 skips the heave)"
        )
    base = Params() if start is None else start
    if trim:
        base = dataclasses.replace(base, trim=True)
    att = fit_stage(residuals, training, base, attitude_names(trim),
                    max_iterations=max_iterations, progress=progress)  # fmt: skip
    sigma = dict(att.sigma)
    fitted = att.params
    heave = None
    free = free_starts(training)
    if heave_iterations > 0 and free:
        heave = fit_stage(heave_residuals, free, fitted, config.HEAVE,
                          max_iterations=heave_iterations, progress=progress)  # fmt: skip
        fitted = heave.params
    sigma.update(heave.sigma if heave else {n: math.nan for n in config.HEAVE})
    before = median_scores(test, base)
    middle = median_scores(test, att.params)
    after = median_scores(test, fitted) if heave else middle
    return Fit(
        params=fitted,
        sigma=sigma,
        evaluations=att.evaluations,
        cost_before=att.cost_before,
        cost_after=att.cost_after,
        test_before=before[:2],
        test_after=after[:2],
        training=tuple(t.code for t in training),
        test=tuple(t.code for t in test),
        heave_evaluations=heave.evaluations if heave else 0,
        position_cost_before=heave.cost_before if heave else math.nan,
        position_cost_after=heave.cost_after if heave else math.nan,
        test_attitude_stage=middle[:2],
        test_position=(before[2], middle[2], after[2]),
        heave_training=tuple(t.code for t in free) if heave else (),
    )


def attitude_names(trim: bool) -> tuple[str, ...]:
    """The attitude stage's parameters: :data:`~.config.TRIMMED` with the trim, else FITTED."""
    return config.TRIMMED if trim else config.FITTED


def _toml_list(codes: Sequence[str]) -> str:
    return "[" + ", ".join(f'"{c}"' for c in codes) + "]"


def _toml_float(x: float) -> str:
    return repr(float(x)) if math.isfinite(x) else "nan"


def summary(fit: Fit) -> str:
    """One paragraph: the split, the costs and the test trials before and after."""
    text = (
        f"Fitted on {len(fit.training)} training trials ({fit.training[0]} … "
        f"{fit.training[-1]}) with {fit.evaluations} replays of them; training cost "
        f"(Σ trial MSE) {fit.cost_before:.3g} → {fit.cost_after:.3g} deg². Test trials "
        f"({len(fit.test)}, {fit.test[0]} … {fit.test[-1]}, not fitted): median RMSE roll "
        f"{fit.test_before[0]:.2f} → {fit.test_after[0]:.2f}°, pitch {fit.test_before[1]:.2f}"
        f" → {fit.test_after[1]:.2f}° (published → identified"
        + (", each trial with its own trim in both)." if fit.params.trim else ").")
    )
    if fit.heave_evaluations:
        p = fit.test_position
        text += (
            f" Heave set: on the {len(fit.heave_training)} training trials that start "
            f"freely (≤ {FORCED_START * 100:g} cm/s), {fit.heave_evaluations} more replays, "
            "training cost (attitude and "
            f"{POSITION_WEIGHT:g}°/m × position) {fit.position_cost_before:.3g} → "
            f"{fit.position_cost_after:.3g} deg²; test median "
            f"position RMSE {p[0]:.3f} → {p[2]:.3f} m (published → identified; "
            f"{p[1]:.3f} m with the attitude set alone), roll / pitch "
            f"{fit.test_attitude_stage[0]:.2f} / {fit.test_attitude_stage[1]:.2f}° with the "
            "attitude set alone."
        )
    return text


def write_table(fit: Fit, path: str | Path) -> None:
    """Write the task-file table of ``fit`` to ``path`` (atomically)."""
    lines = [
        "# Identified parameters of the Hinsdale 2023 configuration (hydroarm identify,",
        "# issue 18): `hydroarm validate hinsdale` reads [hinsdale]; --published ignores it.",
        "[hinsdale]",
    ]
    if fit.params.trim:
        lines[:2] = [
            "# Identified with each trial's own trim (hydroarm identify --trim, issue 18):",
            "# `hydroarm validate hinsdale --trim` reads [hinsdale]; --published ignores it.",
        ]
    lines += [f"{n} = {getattr(fit.params, n)!r}" for n in config.PARAMETERS]
    if fit.params.trim:
        lines += ["trim = true"]
    lines += ["", "# 1-sigma from the Jacobian (a lower bound: the errors are correlated)"]
    lines += ["[hinsdale_confidence]"]
    lines += [f"{n} = {_toml_float(fit.sigma[n])}" for n in config.PARAMETERS if n in fit.sigma]
    p = fit.test_position
    lines += [
        "",
        "[hinsdale_fit]",
        f"training = {_toml_list(fit.training)}",
        f"test = {_toml_list(fit.test)}",
        f"evaluations = {fit.evaluations}",
        f"training_cost_before_deg2 = {fit.cost_before!r}",
        f"training_cost_after_deg2 = {fit.cost_after!r}",
        f"test_median_rmse_before_deg = [{fit.test_before[0]!r}, {fit.test_before[1]!r}]",
        f"test_median_rmse_after_deg = [{fit.test_after[0]!r}, {fit.test_after[1]!r}]",
        f"heave_training = {_toml_list(fit.heave_training)}",
        f"heave_evaluations = {fit.heave_evaluations}",
        f"position_weight_deg_per_m = {POSITION_WEIGHT!r}",
        f"training_heave_cost_before_deg2 = {_toml_float(fit.position_cost_before)}",
        f"training_heave_cost_after_deg2 = {_toml_float(fit.position_cost_after)}",
        "test_median_rmse_attitude_stage_deg = "
        f"[{_toml_float(fit.test_attitude_stage[0])}, {_toml_float(fit.test_attitude_stage[1])}]",
        "test_median_position_rmse_m = "
        f"[{_toml_float(p[0])}, {_toml_float(p[1])}, {_toml_float(p[2])}]",
        f'summary = "{summary(fit)}"',
        "",
    ]
    with outputs.atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines), encoding="utf-8")


def _doc(path: str | Path) -> dict:
    from hydroarm.config import read_toml

    return read_toml(path, ParameterError)[1]


def read_confidence(path: str | Path) -> dict:
    """The ``[hinsdale_confidence]`` table of ``path`` (empty if absent)."""
    table = _doc(path).get("hinsdale_confidence", {})
    return {k: float(v) for k, v in table.items() if k in config.PARAMETERS}


def read_summary(path: str | Path) -> str:
    """The ``[hinsdale_fit] summary`` of ``path`` (empty if absent)."""
    return str(_doc(path).get("hinsdale_fit", {}).get("summary", ""))


def read_fit(path: str | Path) -> dict:
    """The ``[hinsdale_fit]`` table of ``path`` (empty if absent)."""
    return dict(_doc(path).get("hinsdale_fit", {}))
