"""The proportional-derivative state observer of the paper's (3.2).

Only joint positions are measured; the observer estimates positions and velocities
(q̂, q̂̇) for the controller by running the arm's model with a PD correction.

**Sign reading.** The paper writes the observer input τ_RO = −L_D q̃̇_obs − L q̃_obs with
q̃_obs = q − q̂. Fed to the model with that sign, the correction would push q̂ *away*
from the measurement and the observer error would grow. We read it as the correction
that pulls q̂ towards q (the sign that makes the paper's Lyapunov argument (3.6)–(3.10)
work, i.e. τ_RO as written with q̃_obs = q̂ − q):

    M(q̂) q̂̈ + C(q̂, q̂̇) q̂̇ + D(q̂, q̂̇) q̂̇ + g(q̂) = τ + L_D q̃̇_obs + L q̃_obs,
    q̃_obs = q − q̂,

with τ the joint torque the controller commands. The correction acts on the model
only, never on the plant. With an exact model the observer error obeys
M ë ≈ −L_D ė − L e (plus the difference of the damping terms, which is dissipative):
a damped oscillator that converges for any positive diagonal L, L_D.

**Discretisation.** Positions arrive every ``period`` (the paper's 100 ms).

* :meth:`PDObserver.correct` at a sample t_k: q̃_obs,k = q_meas,k − q̂(t_k) and
  q̃̇_obs,k = (q̃_obs,k − q̃_obs,k−1)/period, the backward difference of the observer
  error between samples (no velocity is measured; the difference of the errors, not
  of the measurements alone, is the derivative the paper's q̃̇_obs names, and its lag
  of half a period is small next to the observer's time scales of seconds). The
  correction torque L_D q̃̇_obs,k + L q̃_obs,k is then held until the next sample.
* :meth:`PDObserver.predict` integrates the model from t_k to t_k + period with
  ``substeps`` classical RK4 steps (:meth:`hydroarm.dynamics.AnalyticModel.step_rk4`),
  the commanded torque and the correction held constant over the period (the
  controller's zero-order hold).
* :meth:`PDObserver.reset` starts from the first measurement at rest: q̂ = q_meas,0,
  q̂̇ = 0, and q̃_obs = 0 as the "previous" error of the first backward difference.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal, Self

import mujoco
import numpy as np

from hydroarm import plant
from hydroarm._checks import NonFiniteError, all_finite, triple, vector
from hydroarm.arms.model import ArmModel, with_payload
from hydroarm.drive import DriveModel, command_sensitivity
from hydroarm.dynamics import AnalyticModel
from hydroarm.params import ParameterError

Diag = tuple[float, ...]
Integrator = Literal["analytic", "mujoco"]
INTEGRATORS: tuple[str, ...] = ("analytic", "mujoco")
Prediction = Literal["rk4", "frozen"]
#: how :class:`PredictorObserver` predicts one period: "rk4" (``substeps`` RK4 steps of
#: the model, exact for the stability analysis) or "frozen" (one step with M(q̂) and
#: b(q̂, q̂̇) held at the period's start, the drive's lag integrated exactly;
#: :meth:`PredictorObserver.frozen_step`)
PREDICTIONS: tuple[str, ...] = ("rk4", "frozen")


def diagonal(name: str, value: object, *, allow_zero: bool = False) -> Diag:
    """A gain diagonal: a scalar (the same for each of the paper's 3 joints) or n values.

    A sequence may have any length n ≥ 1, one value per joint of the arm; the
    controller refuses one whose length is not its arm's (:func:`sized`).

    Args:
        name: field name for the message.
        value: scalar or sequence of n numbers.
        allow_zero: accept 0 entries (e.g. an integral gain switched off).

    Raises:
        ParameterError: naming ``name`` (:func:`hydroarm._checks.vector`'s messages).
    """
    bound = {"at_least": 0.0} if allow_zero else {"above": 0.0}
    if np.ndim(value) == 0:
        return triple(name, value, ParameterError, broadcast=True, **bound)
    size = max(1, len(value)) if isinstance(value, list | tuple | np.ndarray) else 3
    return tuple(float(x) for x in vector(name, value, size, ParameterError, **bound))


def sized(name: str, value: tuple[float, ...], n: int) -> np.ndarray:
    """A gain diagonal as an array (n,) for an arm of n joints, or a named error."""
    if len(value) != n:
        raise ParameterError(
            f"{name} has {len(value)} values, the arm has {n} joints: give {n} values"
            + (' (or [controller] gains = "design")' if n != 3 else "")
        )
    return np.array(value, dtype=float)


class GainsMixin:
    """``from_mapping`` and ``as_dict`` for frozen dataclasses of gain diagonals."""

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> Self:
        """Build from a mapping (e.g. a TOML table) of field names to diagonals.

        Keys match the field names case-insensitively (``K_P`` or ``k_p``); fields
        missing from the mapping keep their ``paper()`` values.

        Raises:
            ParameterError: an unknown key, named, or an invalid value.
        """
        names = {f.name.lower(): f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
        unknown = [k for k in mapping if str(k).lower() not in names]
        if unknown:
            raise ParameterError(
                f"unknown {cls.__name__} key(s) {unknown}; expected {sorted(names.values())}"
            )
        changes = {names[str(k).lower()]: v for k, v in mapping.items()}
        return dataclasses.replace(cls.paper(), **changes)  # type: ignore[attr-defined]

    def as_dict(self) -> dict[str, list[float]]:
        """The gains as a plain dict of lists (JSON/TOML-ready)."""
        return {f.name: list(getattr(self, f.name)) for f in dataclasses.fields(self)}  # type: ignore[arg-type]


@dataclass(frozen=True)
class ObserverGains(GainsMixin):
    """Diagonal gains of the PD observer, the paper's Table 2.

    Attributes:
        L: proportional gain diagonal (3,) [N·m/rad], > 0.
        L_D: derivative gain diagonal (3,) [N·m·s/rad], > 0.
    """

    L: Diag = (10.0, 16.0, 18.0)
    L_D: Diag = (8.0, 10.0, 11.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "L", diagonal("L", self.L))
        object.__setattr__(self, "L_D", diagonal("L_D", self.L_D))

    @classmethod
    def paper(cls) -> ObserverGains:
        """Table 2: L = diag(10, 16, 18), L_D = diag(8, 10, 11)."""
        return cls()


_UNSTABLE = (
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
)


_BADQPOS, _BADQVEL, _BADQACC = (int(w) for w in _UNSTABLE)


def _instability_warnings(number: np.ndarray) -> int:
    """How many times MuJoCo found a data's state unstable (and reset it).

    Args:
        number: the data's warning counters, ``data.warning.number``.
    """
    counts = number.tolist()  # one read of the counters (twice per model prediction)
    return counts[_BADQPOS] + counts[_BADQVEL] + counts[_BADQACC]


class ModelIntegrator:
    """The observer's model: one integration step, and M and b, on either backend.

    "analytic": the classical RK4 of :meth:`AnalyticModel.step_rk4` and the model's
    own :meth:`~AnalyticModel.mass_matrix_and_bias`. "mujoco": MuJoCo's RK4 at the same
    step on a ``paper``-mode model of the same arm and water, whose equations are the
    analytic model's to round-off (the same method on the same equations, at native
    speed), and M, b from one ``mj_forward`` (M with the added mass from
    ``mj_fullM``, b = ``qfrc_bias`` − ``qfrc_passive``). A payload (e.g. an online
    estimate) is carried by :meth:`set_model`; on MuJoCo it is the payload body's mass
    and inertia, changed at run time.

    Args:
        model: the analytic model (the reference; its arm, water and gravity define
            the MuJoCo model too).
        timestep: integration step [s], > 0.
        integrator: "analytic" or "mujoco".
    """

    def __init__(self, model: AnalyticModel, *, timestep: float, integrator: Integrator) -> None:
        if integrator not in INTEGRATORS:
            raise ParameterError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
        self.timestep = float(timestep)
        self.integrator = integrator
        self._mj: tuple[mujoco.MjModel, mujoco.MjData, mujoco.MjData] | None = None
        self._payload_body = -1
        self.model = model
        self.set_model(model)

    def set_model(self, model: AnalyticModel) -> None:
        """Run ``model`` from now on (its payload may differ; arm and water may not)."""
        self.model = model
        if self.integrator != "mujoco":
            return
        payload = model.payload
        if self._mj is None:
            if isinstance(model.arm, ArmModel):  # any arm: its robot file, no scene
                base, water, gravity = model.arm, model.water, model.gravity
                timestep = self.timestep

                def build() -> mujoco.MjModel:
                    arm = base if payload is not None else _with_unit_payload(base)
                    return plant.build_arm_model(
                        arm,
                        water,
                        mode="paper",
                        timestep=timestep,
                        integrator="RK4",
                        gravity=gravity,
                        scene=False,
                    )

                # an ArmModel is its own key (compared by identity; the file's arm is
                # one object per process): the model of the same arm is compiled once
                mj_model = plant.compiled(
                    ("controller", base, payload is None, water, timestep, gravity), build
                )  # fmt: skip
            else:
                arm = model.arm if payload is not None else _with_unit_payload(model.arm)
                water, timestep, gravity = model.water, self.timestep, model.gravity
                mj_model = plant.compiled(
                    ("controller", arm, water, timestep, gravity),
                    lambda: plant.build_model(
                        arm, water, mode="paper", timestep=timestep, integrator="RK4",
                        gravity=gravity,
                    ),
                )  # fmt: skip
            self._mj = (mj_model, mujoco.MjData(mj_model), mujoco.MjData(mj_model))
            d, e = self._mj[1], self._mj[2]
            self._views = (d.qpos, d.qvel, d.qfrc_applied, d.warning.number)
            self._terms_views = (e.qpos, e.qvel, e.qfrc_bias, e.qfrc_passive)
            self._payload_body = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, "payload")
        m = self._mj[0]
        m.body_mass[self._payload_body] = 0.0 if payload is None else payload.mass
        m.body_inertia[self._payload_body] = 0.0 if payload is None else payload.inertia

    @property
    def mujoco(self) -> tuple[mujoco.MjModel, mujoco.MjData, mujoco.MjData] | None:
        """("mujoco") the model and its two data, for the steps and for M and b; else None.

        The payload body's mass and inertia in the model are the current model's
        (:meth:`set_model`); :mod:`hydroarm.native_controller` runs on these three.
        """
        return self._mj

    @property
    def payload_body(self) -> int:
        """The id of the payload body in :attr:`mujoco`'s model (−1 without it)."""
        return self._payload_body

    def step(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One step of ``timestep`` under joint torque τ (3,) [N·m]: the new (q, q̇)."""
        return self.steps(q, qd, (tau,))

    def steps(
        self, q: np.ndarray, qd: np.ndarray, taus: Sequence[np.ndarray]
    ) -> tuple[np.ndarray, np.ndarray]:
        """``len(taus)`` steps of ``timestep``, step k under joint torque taus[k] (n,) [N·m].

        Returns:
            The new (q [rad], q̇ [rad/s]), each (n,).

        Raises:
            NonFiniteError: the model diverged (MuJoCo found its state unstable and
                reset it, or the state is not finite) in any of the steps.
        """
        if self._mj is None:
            for tau in taus:
                q, qd = self.model.step_rk4(q, qd, tau, self.timestep)
            return q, qd
        m, d, _ = self._mj
        # the data's arrays, looked up once (each attribute read makes a new view)
        qpos, qvel, applied, warnings = self._views
        qpos[:], qvel[:] = q, qd
        bad = _instability_warnings(warnings)
        step = mujoco.mj_step
        for tau in taus:
            applied[:] = tau
            step(m, d)
        # MuJoCo resets a step whose state or acceleration is not finite (and warns):
        # the model has diverged, which must end the episode, not restart it quietly
        if _instability_warnings(warnings) != bad or not all_finite(qpos, qvel):
            raise NonFiniteError(
                "the controller's model diverged (MuJoCo found its state unstable; "
                f"largest |q̇| {float(np.max(np.abs(qd))):.3g} rad/s at the start, "
                f"|τ| {float(np.max(np.abs(taus))):.3g} N·m)"
            )
        return qpos.copy(), qvel.copy()

    def mass_matrix_and_bias(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """M(q) (n, n) [kg·m²] and b(q, q̇) (n,) [N·m]; tests hold the backends equal."""
        if self._mj is None:
            return self.model.mass_matrix_and_bias(q, qd)
        m, _, d = self._mj
        qpos, qvel, bias, passive = self._terms_views
        qpos[:], qvel[:] = q, qd
        # the stages of mj_forward that make M (with the added mass, from the passive
        # callback) and b: its actuation, acceleration, constraint forces and sensors
        # would be thrown away (the same M and b, tested)
        mujoco.mj_fwdPosition(m, d)
        mujoco.mj_fwdVelocity(m, d)
        return plant.joint_inertia(m, d), bias - passive


class PDObserver:
    """Discrete PD observer of joint positions and velocities (see the module docstring).

    Args:
        model: the model the observer runs (nominal parameters, still water or not).
        gains: observer gains.
        period: time between two measurements [s], > 0.
        substeps: RK4 steps per period, ≥ 1.
        actuator_lag: time constant [s] of the first-order actuator lag the model's
            input torque passes through (0: the commanded torque acts at once).
        measurement_delay: latency of the measurements in samples: each one is
            compared with the estimate that many samples earlier (0: with the
            current estimate).
        correct_model: if True (a Luenberger-type observer) the correction torque
            drives the model; if False the model runs on the input torque alone and
            the correction is for the caller to apply to the plant (the paper's
            (2.7) reading, see :mod:`hydroarm.controllers`).
        integrator: how the model is integrated between samples: "analytic" (RK4
            of :meth:`AnalyticModel.step_rk4`) or "mujoco" (MuJoCo's RK4 at the same
            step on a ``paper``-mode model of the same arm and water, whose equations
            are the analytic model's to round-off: the same method on the same
            equations, at native speed).
    """

    def __init__(
        self,
        model: AnalyticModel,
        gains: ObserverGains,
        *,
        period: float = 0.1,
        substeps: int = 10,
        actuator_lag: float = 0.0,
        measurement_delay: int = 0,
        correct_model: bool = True,
        integrator: Integrator = "analytic",
    ) -> None:
        period = float(period)
        if integrator not in INTEGRATORS:
            raise ParameterError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
        if not (math.isfinite(actuator_lag) and actuator_lag >= 0.0):
            raise ParameterError(f"actuator_lag must be >= 0 s, got {actuator_lag!r}")
        if int(measurement_delay) != measurement_delay or measurement_delay < 0:
            raise ParameterError(
                f"measurement_delay must be an integer >= 0, got {measurement_delay!r}"
            )
        if not (math.isfinite(period) and period > 0.0):
            raise ParameterError(f"period must be > 0 s, got {period!r}")
        if int(substeps) != substeps or substeps < 1:
            raise ParameterError(f"substeps must be an integer >= 1, got {substeps!r}")
        self.model = model
        self.gains = gains
        self.period = period
        self.substeps = int(substeps)
        self.actuator_lag = float(actuator_lag)
        self.correct_model = bool(correct_model)
        self.integrator = integrator
        self._model = ModelIntegrator(
            model, timestep=self.period / self.substeps, integrator=integrator
        )
        self._lag = DriveModel(lag=self.actuator_lag, period=self.period)
        self.measurement_delay = int(measurement_delay)
        self._history: deque[np.ndarray] = deque(maxlen=self.measurement_delay + 1)
        n = self.n = model.n
        self._tau_applied = np.zeros(n)
        self._L = sized("[observer] L", gains.L, n)
        self._LD = sized("[observer] L_D", gains.L_D, n)
        self._q = np.zeros(n)
        self._qd = np.zeros(n)
        self._err = np.zeros(n)
        self._err_rate = np.zeros(n)
        self._corr = np.zeros(n)
        self._ready = False

    def reset(self, q_meas0: np.ndarray) -> None:
        """Start at the first measurement q_meas0 (3,) [rad], at rest."""
        n = self.n
        self._q = vector("q_meas0", q_meas0, n)
        self._qd = np.zeros(n)
        self._err = np.zeros(n)
        self._err_rate = np.zeros(n)
        self._corr = np.zeros(n)
        self._tau_applied = np.zeros(n)
        self._history.clear()
        self._history.append(self._q.copy())
        self._ready = True

    def _check(self) -> None:
        if not self._ready:
            raise RuntimeError("call reset(q_meas0) first")

    def correct(self, q_meas: np.ndarray) -> None:
        """Take the measurement q_meas (3,) [rad] of this sample; set the correction."""
        self._check()
        q_meas = vector("q_meas", q_meas, self.n)
        # the estimate at the instant the measurement was taken (oldest kept)
        err = q_meas - self._history[0]
        self._err_rate = (err - self._err) / self.period
        self._err = err
        self._corr = self._LD * self._err_rate + self._L * err

    def predict(self, tau_joint: np.ndarray) -> None:
        """Advance the estimate by one period under joint torque tau_joint (3,) [N·m]."""
        self._check()
        command = vector("tau_joint", tau_joint, self.n)
        dt = self.period / self.substeps
        q, qd = self._q, self._qd
        for _ in range(self.substeps):
            # exact mean over the substep of the lagged torque, then its end value
            applied, self._tau_applied = self._lag.advance(self._tau_applied, command, dt)
            drive = applied + self._corr if self.correct_model else applied
            q, qd = self._model.step(q, qd, drive)
        self._q, self._qd = q, qd
        self._history.append(q.copy())

    @property
    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """(q̂ [rad], q̂̇ [rad/s]), each (3,), copies."""
        return self._q.copy(), self._qd.copy()

    @property
    def error(self) -> np.ndarray:
        """Last observer error q̃_obs = q_meas − q̂ (3,) [rad] at the last sample."""
        return self._err.copy()

    @property
    def correction(self) -> np.ndarray:
        """Correction torque L_D q̃̇_obs + L q̃_obs (3,) [N·m] held over this period."""
        return self._corr.copy()


# --- the working design: a sampled PD observer that predicts through the delays ----


@dataclass(frozen=True)
class SampledGains:
    """Correction gains of :class:`PredictorObserver`, per joint, dimensionless per sample.

    At a sample, with the innovation ν = q_meas − q̂ [rad] (at the instant the
    measurement refers to), the estimate is corrected by q̂ += l_q ν [rad],
    q̂̇ += l_v ν [rad/s] and the disturbance acceleration â += l_a ν [rad/s²]
    (the disturbance torque by d̂ += M(q̂) l_a ν).

    Attributes:
        l_q: position gain (3,) [1].
        l_v: velocity gain (3,) [1/s].
        l_a: disturbance gain (3,) [1/s²] (zeros: no disturbance estimate).
    """

    l_q: Diag
    l_v: Diag

    l_a: Diag | None = None

    def __post_init__(self) -> None:
        n = len(self.l_q)
        if self.l_a is None:
            object.__setattr__(self, "l_a", (0.0,) * n)
        for name in ("l_q", "l_v", "l_a"):
            arr = vector(name, getattr(self, name), n)
            object.__setattr__(self, name, tuple(float(x) for x in arr))


def sampled_transition(period: float, *, disturbance: bool) -> tuple[np.ndarray, np.ndarray]:
    """Per-joint transition Φ and output row H of the observer's error model.

    The state is (q [rad], q̇ [rad/s]) and, with ``disturbance``, a constant
    acceleration a [rad/s²] the model lacks; over one period T of exact prediction,
    an error evolves by Φ = [[1, T, T²/2], [0, 1, T], [0, 0, 1]] (or its upper 2×2).

    Returns:
        (Φ (n, n), H (1, n)), n = 3 or 2.
    """
    T = float(period)
    phi = np.array([[1.0, T, 0.5 * T * T], [0.0, 1.0, T], [0.0, 0.0, 1.0]])
    n = 3 if disturbance else 2
    return phi[:n, :n], np.eye(1, n)


def design_sampled_gains(
    period: float, poles: np.ndarray, *, disturbance: bool = True
) -> tuple[float, float, float]:
    """One joint's (l_q, l_v, l_a) that place the error poles of the sampled observer.

    The prior error (just before a correction) evolves as
    ẽ_{k+1} = Φ (I − l H) ẽ_k = (Φ − (Φ l) H) ẽ_k. Ackermann's formula
    (python-control's ``place_acker``, exact for repeated poles, which a
    single-output system allows) places the eigenvalues of Φ − K H on the dual
    pair (Φᵀ, Hᵀ); then l = Φ⁻¹ K.

    Args:
        period: sample period T [s].
        poles: the wanted z-plane poles, 3 (with disturbance) or 2, |z| < 1.
        disturbance: include the disturbance state.

    Returns:
        (l_q, l_v, l_a) with l_a = 0 without disturbance.
    """
    import control

    phi, H = sampled_transition(period, disturbance=disturbance)
    poles = np.asarray(poles, dtype=complex)
    if poles.shape != (phi.shape[0],) or np.any(np.abs(poles) >= 1.0):
        raise ParameterError(
            f"need {phi.shape[0]} observer poles inside the unit circle, got {poles.tolist()}"
        )
    K = np.asarray(control.place_acker(phi.T, H.T, poles)).reshape(-1)
    gains = np.linalg.solve(phi, K.real)
    l_a = float(gains[2]) if disturbance else 0.0
    return float(gains[0]), float(gains[1]), l_a


def bandwidth_gains(
    period: float, bandwidth: float, *, disturbance: bool = True, n: int = 3
) -> SampledGains:
    """Gains placing every error pole at z = exp(−bandwidth·T), the same on each joint.

    Args:
        period: sample period T [s].
        bandwidth: the observer's error decay rate ω_o [rad/s], > 0.
        disturbance: estimate the disturbance too.
        n: the number of joints.
    """
    if not (math.isfinite(bandwidth) and bandwidth > 0.0):
        raise ParameterError(f"observer bandwidth must be > 0 rad/s, got {bandwidth!r}")
    order = 3 if disturbance else 2
    z = math.exp(-bandwidth * period)
    l_q, l_v, l_a = design_sampled_gains(period, np.full(order, z), disturbance=disturbance)
    return SampledGains((l_q,) * n, (l_v,) * n, (l_a,) * n)


def kalman_process_noise(
    period: float,
    disturbance_noise: float,
    velocity_noise: float = 0.0,
    *,
    disturbance: bool = True,
) -> np.ndarray:
    """The per-sample process noise covariance Q of :func:`sampled_transition`'s model.

    Continuous white noise, integrated exactly over one period T: the disturbance
    acceleration a is a random walk, ȧ = w_a, with intensity σ_a² [(rad/s²)²/s], and
    the velocity takes a white acceleration w_v, intensity σ_v² [(rad/s)²/s]:
    Q = σ_a² [[T⁵/20, T⁴/8, T³/6], [T⁴/8, T³/3, T²/2], [T³/6, T²/2, T]]
    + σ_v² [[T³/3, T²/2, 0], [T²/2, T, 0], [0, 0, 0]] (the upper 2×2 of the second
    term without the disturbance state).

    Args:
        period: sample period T [s].
        disturbance_noise: σ_a [rad/s²/√s], ≥ 0 (unused without ``disturbance``).
        velocity_noise: σ_v [rad/s/√s], ≥ 0.
        disturbance: include the disturbance state.

    Returns:
        Q (3, 3) or (2, 2) [rad², rad²/s, …].
    """
    T = float(period)
    sa2, sv2 = float(disturbance_noise) ** 2, float(velocity_noise) ** 2
    q = sa2 * np.array(
        [
            [T**5 / 20.0, T**4 / 8.0, T**3 / 6.0],
            [T**4 / 8.0, T**3 / 3.0, T**2 / 2.0],
            [T**3 / 6.0, T**2 / 2.0, T],
        ]
    )
    q += sv2 * np.array([[T**3 / 3.0, T**2 / 2.0, 0.0], [T**2 / 2.0, T, 0.0], [0.0, 0.0, 0.0]])
    n = 3 if disturbance else 2
    return q[:n, :n]


def kalman_design(
    period: float,
    measurement_std: float,
    disturbance_noise: float,
    velocity_noise: float = 0.0,
    *,
    disturbance: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """One joint's steady-state Kalman gain of the sampled observer, and its covariance.

    The model is the pole design's (:func:`sampled_transition`: x_{k+1} = Φ x_k + w_k,
    y_k = H x_k + v_k), Q of :func:`kalman_process_noise`, R = σ_y². The prior
    covariance P solves the filtering DARE
    P = Φ P Φᵀ − Φ P Hᵀ (H P Hᵀ + R)⁻¹ H P Φᵀ + Q (scipy's ``solve_discrete_are`` on
    the dual pair (Φᵀ, Hᵀ)); the correction at a sample is the filter's update
    l = P Hᵀ (H P Hᵀ + R)⁻¹, so the prior error evolves by Φ (I − l H), the map the
    pole design places.

    Args:
        period: sample period T [s].
        measurement_std: the reading's noise σ_y [rad], > 0.
        disturbance_noise: σ_a [rad/s²/√s] (see :func:`kalman_process_noise`).
        velocity_noise: σ_v [rad/s/√s].
        disturbance: include the disturbance state.

    Returns:
        (l (3,) (l_q [1], l_v [1/s], l_a [1/s²]; l_a = 0 without disturbance),
        P (n, n) the prior covariance).

    Raises:
        ParameterError: σ_y not > 0, a process noise < 0, or none on the model's
            states (σ_a = 0 with the disturbance, σ_v = 0 without it).
    """
    import scipy.linalg

    if not (math.isfinite(measurement_std) and measurement_std > 0.0):
        raise ParameterError(
            f"the Kalman design needs a measurement noise std > 0 rad, got {measurement_std!r}"
        )
    for name, value in (
        ("disturbance_noise", disturbance_noise),
        ("velocity_noise", velocity_noise),
    ):
        if not (math.isfinite(value) and value >= 0.0):
            raise ParameterError(f"{name} must be >= 0, got {value!r}")
    if (disturbance and disturbance_noise == 0.0) or (not disturbance and velocity_noise == 0.0):
        raise ParameterError(
            "the Kalman design needs process noise on the model's last state: "
            "disturbance_noise > 0 with the disturbance estimate, velocity_noise > 0 without"
        )
    phi, H = sampled_transition(period, disturbance=disturbance)
    Q = kalman_process_noise(period, disturbance_noise, velocity_noise, disturbance=disturbance)
    R = np.array([[float(measurement_std) ** 2]])
    P = scipy.linalg.solve_discrete_are(phi.T, H.T, Q, R)
    P = 0.5 * (P + P.T)
    gain = (P @ H.T / (H @ P @ H.T + R)).reshape(-1)
    l_vec = np.zeros(3)
    l_vec[: gain.size] = gain
    return l_vec, P


def kalman_gains(
    period: float,
    measurement_std: float,
    disturbance_noise: float,
    velocity_noise: float = 0.0,
    *,
    disturbance: bool = True,
    n: int = 3,
) -> SampledGains:
    """The steady-state Kalman gains (:func:`kalman_design`), the same on each joint.

    Args:
        period: sample period T [s].
        measurement_std: the reading's noise σ_y [rad], > 0.
        disturbance_noise: σ_a [rad/s²/√s].
        velocity_noise: σ_v [rad/s/√s].
        disturbance: estimate the disturbance too.
        n: the number of joints.
    """
    l_vec, _ = kalman_design(
        period, measurement_std, disturbance_noise, velocity_noise, disturbance=disturbance
    )
    l_q, l_v, l_a = (float(x) for x in l_vec)
    return SampledGains((l_q,) * n, (l_v,) * n, (l_a,) * n)


def table2_gains(
    period: float,
    gains: ObserverGains,
    inertia: np.ndarray,
    *,
    disturbance: bool = True,
    disturbance_rate: float | None = None,
) -> SampledGains:
    """Gains whose error poles are those of the paper's continuous PD observer.

    Joint j of the continuous observer (3.2) with Table 2's L, L_D has the error
    dynamics m_j ë + L_D,j ė + L_j e = 0, m_j the diagonal of the inertia at a
    stated configuration; its roots s map to z = exp(sT). The disturbance pole
    (if any) sits at z = exp(−r T), r = ``disturbance_rate`` [rad/s], by default the
    slower root's decay rate.

    Args:
        period: sample period T [s].
        gains: the PD observer's L, L_D.
        inertia: the joint-space inertia (3, 3) [kg·m²] the roots are taken at.
        disturbance: estimate the disturbance too.
        disturbance_rate: decay rate of the disturbance pole [rad/s].
    """
    inertia = np.asarray(inertia, dtype=float)
    cols: list[tuple[float, float, float]] = []
    for j in range(inertia.shape[0]):
        roots = np.roots([inertia[j, j], gains.L_D[j], gains.L[j]])
        z = list(np.exp(roots * period))
        if disturbance:
            rate = disturbance_rate if disturbance_rate is not None else float(-roots.real.max())
            z.append(math.exp(-rate * period))
        cols.append(design_sampled_gains(period, np.array(z), disturbance=disturbance))
    l_q, l_v, l_a = zip(*cols, strict=True)
    return SampledGains(l_q, l_v, l_a)  # type: ignore[arg-type]


@dataclass(frozen=True)
class PredictorState:
    """A :class:`PredictorObserver`'s state between two samples (copies).

    Attributes:
        base: (q̂ [rad], q̂̇ [rad/s], τ̂_a [N·m]) at the instant the next reading
            refers to, each (n,).
        next_base: the base advanced by the first pending command, if computed.
        pending: the commands (n,) [N·m] sent since the base, oldest first.
        now: (q̂, q̂̇, τ̂_a) now.
        disturbance: d̂ (n,) [N·m].
        error: the last innovation (n,) [rad].
        samples: the readings taken so far.
    """

    base: tuple[np.ndarray, np.ndarray, np.ndarray]
    next_base: tuple[np.ndarray, np.ndarray, np.ndarray] | None
    pending: tuple[np.ndarray, ...]
    now: tuple[np.ndarray, np.ndarray, np.ndarray]
    disturbance: np.ndarray
    error: np.ndarray
    samples: int


class PredictorObserver:
    """The sampled PD observer of the working design, predicting through the delays.

    It runs the arm's model between samples and corrects it at each sample from the
    position error alone (the paper's structure: model plus PD correction), but

    * **in discrete time**: the correction is applied to the state at the sample
      (position, velocity and, optionally, a disturbance torque d̂ the model lacks)
      with gains placed so that the sampled error dynamics are stable
      (:func:`design_sampled_gains`); no backward difference is taken, the velocity
      correction comes from the same position innovation;
    * **at the right instant** (a Smith predictor): a reading delayed by n samples
      corrects the estimate at the instant it refers to; that estimate is then
      re-predicted to now through the n commands sent since;
    * **with the drive's lag**: the model's input torque passes through the
      nominal first-order lag of :class:`hydroarm.drive.DriveModel` from the
      clipped commands actually sent.

    The model's equation between samples: M(q̂) q̂̈ + b(q̂, q̂̇) = τ̂_a + d̂, with τ̂_a
    the drive's predicted joint torque and d̂ held.

    Args:
        model: the model the observer runs; :meth:`set_model` replaces it (payload
            adaptation), keeping the estimate.
        gains: sampled correction gains.
        drive: the drive model (lag, gain, limit, period).
        substeps: RK4 steps per period, ≥ 1 ("rk4" prediction).
        measurement_delay: latency of a reading in samples, ≥ 0.
        integrator: "analytic" (the model's RK4) or "mujoco" (MuJoCo's RK4 on a
            ``paper``-mode model of the same arm; see :class:`PDObserver`).
        prediction: "rk4" (``substeps`` RK4 steps per period) or "frozen" (one
            step per period, :meth:`frozen_step`).
    """

    def __init__(
        self,
        model: AnalyticModel,
        gains: SampledGains,
        drive: DriveModel,
        *,
        substeps: int = 5,
        measurement_delay: int = 0,
        integrator: Integrator = "analytic",
        prediction: Prediction = "rk4",
    ) -> None:
        if integrator not in INTEGRATORS:
            raise ParameterError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
        if prediction not in PREDICTIONS:
            raise ParameterError(f"prediction must be one of {PREDICTIONS}, got {prediction!r}")
        if int(measurement_delay) != measurement_delay or measurement_delay < 0:
            raise ParameterError(
                f"measurement_delay must be an integer >= 0, got {measurement_delay!r}"
            )
        if int(substeps) != substeps or substeps < 1:
            raise ParameterError(f"substeps must be an integer >= 1, got {substeps!r}")
        self.n = model.n
        self.gains = gains
        self.drive = drive
        self.period = drive.period
        self.substeps = int(substeps)
        self.measurement_delay = int(measurement_delay)
        self.integrator = integrator
        self.prediction = prediction
        self._lq = sized("observer l_q", gains.l_q, self.n)
        self._lv = sized("observer l_v", gains.l_v, self.n)
        self._la = sized("observer l_a", gains.l_a, self.n)
        self._estimates_disturbance = bool(np.any(self._la))
        self._model = ModelIntegrator(
            model, timestep=self.period / self.substeps, integrator=integrator
        )
        self.model = model
        self._base = (np.zeros(self.n), np.zeros(self.n), np.zeros(self.n))  # q, q̇, τ_a at t_b
        self._next_base: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._pending: deque[np.ndarray] = deque()  # commands sent at t_b, t_b+1, …
        self._now = (np.zeros(self.n), np.zeros(self.n), np.zeros(self.n))
        self._d = np.zeros(self.n)
        self._err = np.zeros(self.n)
        self._samples = 0
        self._ready = False

    def set_model(self, model: AnalyticModel) -> None:
        """Run ``model`` from now on (e.g. with an updated payload estimate)."""
        self.model = model
        self._model.set_model(model)

    @property
    def model_integrator(self) -> Any:
        """What evaluates the model: the :class:`ModelIntegrator` or :meth:`use_integrator`'s."""
        return self._model

    @property
    def gain_vectors(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(l_q, l_v, l_a), each (n,): the correction gains sized to the arm."""
        return self._lq.copy(), self._lv.copy(), self._la.copy()

    @property
    def ready(self) -> bool:
        """Whether :meth:`reset` has been called."""
        return self._ready

    def snapshot(self) -> PredictorState:
        """The state between samples, copied (:meth:`restore` puts it back)."""
        self._check()

        def copy(t: tuple[np.ndarray, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            return tuple(np.array(x, dtype=float) for x in t)  # type: ignore[return-value]

        return PredictorState(
            base=copy(self._base),
            next_base=None if self._next_base is None else copy(self._next_base),
            pending=tuple(np.array(c, dtype=float) for c in self._pending),
            now=copy(self._now),
            disturbance=self._d.copy(),
            error=self._err.copy(),
            samples=self._samples,
        )

    def restore(self, state: PredictorState) -> None:
        """Continue from ``state`` (of :meth:`snapshot`, or of the native period)."""
        self._check()
        if len(state.pending) > self.measurement_delay:
            raise ParameterError(
                f"{len(state.pending)} pending commands, more than the "
                f"measurement_delay {self.measurement_delay}"
            )
        self._base = tuple(x.copy() for x in state.base)  # type: ignore[assignment]
        self._next_base = (
            None if state.next_base is None else tuple(x.copy() for x in state.next_base)
        )  # type: ignore[assignment]
        self._pending = deque(c.copy() for c in state.pending)
        self._now = tuple(x.copy() for x in state.now)  # type: ignore[assignment]
        self._d = state.disturbance.copy()
        self._err = state.error.copy()
        self._samples = int(state.samples)

    def use_integrator(self, integrator: ModelIntegrator) -> None:
        """Evaluate the model with ``integrator`` from now on, in place of the built one.

        Anything with :class:`ModelIntegrator`'s ``step``, ``mass_matrix_and_bias``
        and ``set_model`` (with the same timestep, ``period / substeps``): the arm on
        a floating base (:class:`hydroarm.uvms.arm_model.FloatingBaseIntegrator`).
        """
        integrator.set_model(self.model)
        self._model = integrator

    def mass_matrix_and_bias(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """M(q) (n, n) [kg·m²] and b(q, q̇) (n,) [N·m] of the model the observer runs."""
        return self._model.mass_matrix_and_bias(q, qd)

    def reset(self, q_meas0: np.ndarray) -> None:
        """Start at the first reading q_meas0 (n,) [rad], at rest, drive idle, d̂ = 0."""
        q0 = vector("q_meas0", q_meas0, self.n)
        self._base = (q0.copy(), np.zeros(self.n), np.zeros(self.n))
        self._next_base = None
        self._pending = deque()
        self._now = (q0.copy(), np.zeros(self.n), np.zeros(self.n))
        self._d = np.zeros(self.n)
        self._err = np.zeros(self.n)
        self._samples = 0
        self._ready = True

    def _check(self) -> None:
        if not self._ready:
            raise RuntimeError("call reset(q_meas0) first")

    def correct(self, q_meas: np.ndarray) -> None:
        """Take this sample's reading (n,) [rad]; the estimate now is then available.

        The reading refers to ``measurement_delay`` samples ago; readings that refer
        to before the start (the sensor's primed delay line) are skipped.
        """
        self._check()
        q_meas = vector("q_meas", q_meas, self.n)
        refers_to = self._samples - self.measurement_delay
        self._samples += 1
        q, qd, tau_a = self._base
        if refers_to >= 0:
            # the base is at the instant the reading refers to
            err = q_meas - q
            self._err = err
            if self._estimates_disturbance:
                M, _ = self.mass_matrix_and_bias(q, qd)
                self._d = self._d + M @ (self._la * err)
            q = q + self._lq * err
            qd = qd + self._lv * err
            self._base = (q, qd, tau_a)
        # re-predict to now through the commands sent since the base
        state = self._base
        self._next_base = None
        for i, command in enumerate(self._pending):
            state = self._advance(state, command)
            if i == 0:
                self._next_base = state
        self._now = state

    def predict(self, command: np.ndarray) -> None:
        """Record the (clipped) command (n,) [N·m] sent now, held over the coming period."""
        self._check()
        command = vector("command", command, self.n)
        self._pending.append(command)
        if len(self._pending) > self.measurement_delay:
            first = self._pending.popleft()
            if self._next_base is not None:
                self._base = self._next_base
            else:
                self._base = self._advance(self._base, first)
            self._next_base = None

    def predict_ahead(self, command: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The estimate one period from now if ``command`` (n,) [N·m] is held over it.

        Returns (q̂ [rad], q̂̇ [rad/s], τ̂_a [N·m]) at t + T, each (n,); the observer's
        state is not changed.
        """
        self._check()
        return self._advance(self._now, vector("command", command, self.n))

    @property
    def command_sensitivity(self) -> tuple[float, float]:
        """(s_q [s²], s_v [s]): how a held command change moves the state in one period.

        A change Δc held over T changes the joint torque by kΔc(1 − e^(−t/τ)); with the
        inertia M taken constant over the period, q̂̇(t+T) moves by M⁻¹kΔc·s_v and q̂(t+T)
        by M⁻¹kΔc·s_q, s_v = T − τ(1 − α), s_q = T²/2 − τT + τ²(1 − α), α = e^(−T/τ)
        (s_v = T, s_q = T²/2 without lag).
        """
        _, s_q, s_v = command_sensitivity(self.period, self.drive.lag)
        return s_q, s_v

    def set_joint_torque(self, joint_torque: np.ndarray) -> None:
        """Start with the drive at ``joint_torque`` (n,) [N·m] instead of idle.

        Call right after :meth:`reset`, for a run that starts from a steady state with
        the drives already holding the arm (the drives know their own output).
        """
        self._check()
        tau = vector("joint_torque", joint_torque, self.n)
        self._base = (self._base[0], self._base[1], tau.copy())
        self._now = (self._now[0], self._now[1], tau.copy())

    def shift_disturbance(self, delta: np.ndarray) -> None:
        """Add ``delta`` (n,) [N·m] to d̂ (a re-labelling when the model changes)."""
        self._d = self._d + vector("delta", delta, self.n)

    def frozen_step(
        self, state: tuple[np.ndarray, np.ndarray, np.ndarray], command: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One period from ``state`` (q̂, q̂̇, τ̂_a) under a held ``command``, M and b frozen.

        M = M(q̂) and b = b(q̂, q̂̇) are taken at the period's start and held; the
        drive's torque τ̂_a(t) = kc + (τ̂_a − kc) e^(−t/τ) is integrated exactly, so
        with a = M⁻¹(kc + d̂ − b) and g = M⁻¹(τ̂_a − kc):

            q̂̇⁺ = q̂̇ + T a + (T − s_v) g,
            q̂⁺ = q̂ + T q̂̇ + T²/2 a + (T²/2 − s_q) g,
            τ̂_a⁺ = kc + α (τ̂_a − kc),

        (s_q, s_v) the :attr:`command_sensitivity`, α = e^(−T/τ). One evaluation of
        M and b instead of four per RK4 substep; its linearisation is
        :func:`hydroarm.stability.frozen_model` (the loop's analysis with it).

        Returns:
            (q̂ [rad], q̂̇ [rad/s], τ̂_a [N·m]) at the period's end, each (n,).
        """
        q, qd, tau_a = state
        M, bias = self._model.mass_matrix_and_bias(q, qd)
        drive, T = self.drive, self.period
        target = drive.gain * command
        gap = tau_a - target
        s_q, s_v = self.command_sensitivity
        acc = np.linalg.solve(M, np.column_stack((target + self._d - bias, gap)))
        a, g = acc[:, 0], acc[:, 1]
        half = 0.5 * T * T
        qd_new = qd + T * a + (T - s_v) * g
        q_new = q + T * qd + half * a + (half - s_q) * g
        if not all_finite(q_new, qd_new):
            raise NonFiniteError(
                f"the controller's model diverged (largest |q̇| {float(np.max(np.abs(qd))):.3g}"
                f" rad/s at the start, |command| {float(np.max(np.abs(command))):.3g} N·m)"
            )
        return q_new, qd_new, target + drive.alpha * gap

    def _advance(
        self, state: tuple[np.ndarray, np.ndarray, np.ndarray], command: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self.prediction == "frozen":
            return self.frozen_step(state, command)
        q, qd, tau_a = state
        dt = self.period / self.substeps
        means, tau_a = self.drive.advance_steps(tau_a, command, dt, self.substeps)
        taus = means + self._d  # (substeps, n)
        if isinstance(self._model, ModelIntegrator):  # the substeps in one native loop
            q, qd = self._model.steps(q, qd, taus)
        else:
            for tau in taus:
                q, qd = self._model.step(q, qd, tau)
        return q, qd, tau_a

    @property
    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """(q̂ [rad], q̂̇ [rad/s]) now, each (n,), copies."""
        return self._now[0].copy(), self._now[1].copy()

    @property
    def joint_torque(self) -> np.ndarray:
        """The drive's predicted joint torque τ̂_a (n,) [N·m] now."""
        return self._now[2].copy()

    @property
    def disturbance(self) -> np.ndarray:
        """The disturbance torque estimate d̂ (n,) [N·m]."""
        return self._d.copy()

    @property
    def error(self) -> np.ndarray:
        """The last innovation q_meas − q̂ (n,) [rad], at the instant the reading refers to."""
        return self._err.copy()


def _with_unit_payload(arm: Any) -> Any:
    if isinstance(arm, ArmModel):
        return with_payload(arm, 1.0)
    from hydroarm.params import Payload

    return dataclasses.replace(arm, payload=Payload(1.0))
