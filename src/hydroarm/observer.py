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
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal, Self

import mujoco
import numpy as np

from hydroarm import plant
from hydroarm._checks import vector
from hydroarm.dynamics import AnalyticModel
from hydroarm.params import ParameterError

Diag = tuple[float, float, float]
Integrator = Literal["analytic", "mujoco"]
INTEGRATORS: tuple[str, ...] = ("analytic", "mujoco")


def diagonal(name: str, value: object, *, allow_zero: bool = False) -> Diag:
    """A gain diagonal: a scalar (the same for every joint) or 3 values, positive.

    Args:
        name: field name for the message.
        value: scalar or sequence of 3 numbers.
        allow_zero: accept 0 entries (e.g. an integral gain switched off).

    Raises:
        ParameterError: naming ``name``.
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{name} must be numeric, got {value!r}") from exc
    if arr.shape == ():
        arr = np.full(3, float(arr))
    if arr.shape != (3,):
        raise ParameterError(f"{name} must be a scalar or have 3 entries, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be finite, got {arr.tolist()}")
    if np.any(arr < 0.0) or (not allow_zero and np.any(arr == 0.0)):
        bound = ">= 0" if allow_zero else "> 0"
        raise ParameterError(f"{name} entries must be {bound}, got {arr.tolist()}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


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
        self._mj: tuple[mujoco.MjModel, mujoco.MjData] | None = None
        if integrator == "mujoco":
            mj_model = plant.build_model(
                model.arm,
                model.water,
                mode="paper",
                timestep=self.period / self.substeps,
                integrator="RK4",
                gravity=model.gravity,
            )
            self._mj = (mj_model, mujoco.MjData(mj_model))
        self.measurement_delay = int(measurement_delay)
        self._history: deque[np.ndarray] = deque(maxlen=self.measurement_delay + 1)
        self._tau_applied = np.zeros(3)
        self._L = np.array(gains.L)
        self._LD = np.array(gains.L_D)
        self._q = np.zeros(3)
        self._qd = np.zeros(3)
        self._err = np.zeros(3)
        self._err_rate = np.zeros(3)
        self._corr = np.zeros(3)
        self._ready = False

    def reset(self, q_meas0: np.ndarray) -> None:
        """Start at the first measurement q_meas0 (3,) [rad], at rest."""
        self._q = vector("q_meas0", q_meas0, 3)
        self._qd = np.zeros(3)
        self._err = np.zeros(3)
        self._err_rate = np.zeros(3)
        self._corr = np.zeros(3)
        self._tau_applied = np.zeros(3)
        self._history.clear()
        self._history.append(self._q.copy())
        self._ready = True

    def _check(self) -> None:
        if not self._ready:
            raise RuntimeError("call reset(q_meas0) first")

    def correct(self, q_meas: np.ndarray) -> None:
        """Take the measurement q_meas (3,) [rad] of this sample; set the correction."""
        self._check()
        q_meas = vector("q_meas", q_meas, 3)
        # the estimate at the instant the measurement was taken (oldest kept)
        err = q_meas - self._history[0]
        self._err_rate = (err - self._err) / self.period
        self._err = err
        self._corr = self._LD * self._err_rate + self._L * err

    def predict(self, tau_joint: np.ndarray) -> None:
        """Advance the estimate by one period under joint torque tau_joint (3,) [N·m]."""
        self._check()
        command = vector("tau_joint", tau_joint, 3)
        dt = self.period / self.substeps
        q, qd = self._q, self._qd
        for _ in range(self.substeps):
            if self.actuator_lag > 0.0:
                # exact mean over the substep of the lagged torque, then its end value
                decay = math.exp(-dt / self.actuator_lag)
                gap = self._tau_applied - command
                applied = command + gap * self.actuator_lag / dt * (1.0 - decay)
                self._tau_applied = command + gap * decay
            else:
                applied = self._tau_applied = command
            drive = applied + self._corr if self.correct_model else applied
            q, qd = self._step(q, qd, drive, dt)
        self._q, self._qd = q, qd
        self._history.append(q.copy())

    def _step(
        self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, dt: float
    ) -> tuple[np.ndarray, np.ndarray]:
        if self._mj is None:
            return self.model.step_rk4(q, qd, tau, dt)
        m, d = self._mj
        d.qpos[:], d.qvel[:], d.qfrc_applied[:] = q, qd, tau
        mujoco.mj_step(m, d)
        return d.qpos.copy(), d.qvel.copy()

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
