"""The paper's two controllers on top of the PD observer: MRC (3.2) and PID (4.1).

Both are policies on observations; they never read the plant's state. An observation
is a mapping with the keys

``"time"``
    time of the sample [s];
``"joint_pos"``
    the measured joint angles (3,) [rad] (noisy, delayed: what the sensors give);
``"q_ref"``, ``"qd_ref"``, ``"qdd_ref"``
    the joint reference q_d (3,) [rad], q̇_d (3,) [rad/s], q̈_d (3,) [rad/s²].

Use: ``reset(obs)`` at the first sample (it starts the observer at the measured
position, at rest), then ``ctrl(obs)`` at *every* sample, the first included, one
``period`` apart. Each call takes the measurement into the observer, computes the
joint torque command [N·m] from the estimate (q̂, q̂̇), clips it to ±``torque_limit``
(joint side) and advances the observer over the coming period with that clipped
torque (§4.2: both controllers use the same observer, driven by the torque
commanded). The command is meant to be held over the period.

MRC (the paper's "model reference control", (3.2)):

    τ_RC = M(q̂)(q̈_d + K_P q̃ + K_D q̃̇) + C(q̂, q̂̇)q̂̇ + D(q̂, q̂̇)q̂̇ + g(q̂),
    q̃ = q_d − q̂,  q̃̇ = q̇_d − q̂̇.

PID (4.1), on the same estimates:

    τ = K_D q̃̇ + K_P q̃ + K_I ∫q̃ dt,

the integral a running sum q̃_k·period (the integral up to and including this
sample).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from hydroarm._checks import vector
from hydroarm.dynamics import AnalyticModel
from hydroarm.observer import (
    INTEGRATORS,
    Diag,
    GainsMixin,
    Integrator,
    ObserverGains,
    PDObserver,
    diagonal,
)
from hydroarm.params import ParameterError

OBSERVATION_KEYS = ("time", "joint_pos", "q_ref", "qd_ref", "qdd_ref")

Structure = Literal["reference", "luenberger"]
STRUCTURES: tuple[str, ...] = ("reference", "luenberger")
ObserverInit = Literal["measurement", "reference"]
OBSERVER_INITS: tuple[str, ...] = ("measurement", "reference")


@dataclass(frozen=True)
class MRCGains(GainsMixin):
    """Gains of the MRC law (3.2), the paper's Table 2 (K_PR, K_DR).

    Attributes:
        K_P: proportional diagonal (3,) [1/s²], > 0 (it multiplies M(q̂)).
        K_D: derivative diagonal (3,) [1/s], > 0.
    """

    K_P: Diag = (5.0, 10.0, 12.0)
    K_D: Diag = (1.0, 1.5, 2.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "K_P", diagonal("K_P", self.K_P))
        object.__setattr__(self, "K_D", diagonal("K_D", self.K_D))

    @classmethod
    def paper(cls) -> MRCGains:
        """Table 2: K_PR = diag(5, 10, 12), K_DR = diag(1, 1.5, 2)."""
        return cls()


@dataclass(frozen=True)
class PIDGains(GainsMixin):
    """Gains of the PID law (4.1), the paper's Table 2.

    Attributes:
        K_P: proportional diagonal (3,) [N·m/rad], > 0.
        K_D: derivative diagonal (3,) [N·m·s/rad], > 0.
        K_I: integral diagonal (3,) [N·m/(rad·s)], ≥ 0.
    """

    K_P: Diag = (60.0, 80.0, 75.0)
    K_D: Diag = (35.0, 40.0, 50.0)
    K_I: Diag = (3.0, 5.0, 8.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "K_P", diagonal("K_P", self.K_P))
        object.__setattr__(self, "K_D", diagonal("K_D", self.K_D))
        object.__setattr__(self, "K_I", diagonal("K_I", self.K_I, allow_zero=True))

    @classmethod
    def paper(cls) -> PIDGains:
        """Table 2: K_P = diag(60, 80, 75), K_D = diag(35, 40, 50), K_I = diag(3, 5, 8)."""
        return cls()


def _observation(
    obs: Mapping[str, Any],
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    missing = [k for k in OBSERVATION_KEYS if k not in obs]
    if missing:
        raise KeyError(f"observation lacks {missing}; needs {list(OBSERVATION_KEYS)}")
    t = float(obs["time"])
    if not math.isfinite(t):
        raise ValueError(f"observation time must be finite, got {t!r}")
    return (
        t,
        vector("joint_pos", obs["joint_pos"], 3),
        vector("q_ref", obs["q_ref"], 3),
        vector("qd_ref", obs["qd_ref"], 3),
        vector("qdd_ref", obs["qdd_ref"], 3),
    )


class _ObserverController:
    """What both controllers share: observer, torque limit, sample timing.

    Args:
        model: the model the observer (and the MRC law) carries.
        observer_gains: L, L_D of the observer.
        torque_limit: joint-side torque limit (3,) or scalar [N·m].
        period: control and measurement period [s].
        substeps: RK4 steps of the observer per period.
        actuator_lag: actuator time constant the observer models [s]
            (:class:`~hydroarm.observer.PDObserver`).
        measurement_delay: sensor latency the observer compensates [samples].
        structure: where the observer's PD term acts, "reference" (the paper's
            (2.7), the default) or "luenberger"; see the module docstring.
        observer_init: start the estimate at the first "measurement" (at rest) or
            at the "reference" q_d(0).
        observer_integrator: "analytic" or "mujoco" (see
            :class:`~hydroarm.observer.PDObserver`).
    """

    def __init__(
        self,
        model: AnalyticModel,
        observer_gains: ObserverGains,
        *,
        torque_limit: np.ndarray | float,
        period: float = 0.1,
        substeps: int = 5,
        actuator_lag: float = 0.0,
        measurement_delay: int = 0,
        structure: Structure = "reference",
        observer_init: ObserverInit = "measurement",
        observer_integrator: Integrator = "analytic",
    ) -> None:
        if observer_init not in OBSERVER_INITS:
            raise ParameterError(
                f"observer_init must be one of {OBSERVER_INITS}, got {observer_init!r}"
            )
        self.observer_init = observer_init
        if structure not in STRUCTURES:
            raise ParameterError(f"structure must be one of {STRUCTURES}, got {structure!r}")
        self.structure = structure
        limit = np.array(torque_limit, dtype=float)
        if limit.shape == ():
            limit = np.full(3, float(limit))
        if limit.shape != (3,) or not np.all(np.isfinite(limit)) or np.any(limit <= 0):
            raise ParameterError(
                f"torque_limit must be a positive scalar or 3 positive values, got {torque_limit!r}"
            )
        self.model = model
        self.torque_limit = limit
        self.period = float(period)
        self.observer = PDObserver(
            model,
            observer_gains,
            period=period,
            substeps=substeps,
            actuator_lag=actuator_lag,
            measurement_delay=measurement_delay,
            correct_model=structure == "luenberger",
            integrator=observer_integrator,
        )
        self._last_time: float | None = None
        self._saturated = np.zeros(3, dtype=bool)
        self._ready = False

    def _start(self, obs: Mapping[str, Any]) -> None:
        _, q_meas, q_ref, _, _ = _observation(obs)
        self.observer.reset(q_meas if self.observer_init == "measurement" else q_ref)
        self._last_time = None
        self._saturated = np.zeros(3, dtype=bool)
        self._ready = True

    def _step_in(self, obs: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if not self._ready:
            raise RuntimeError("call reset(obs) before the first command")
        t, q_meas, q_ref, qd_ref, qdd_ref = _observation(obs)
        if self._last_time is not None:
            dt = t - self._last_time
            if abs(dt - self.period) > 1e-6 * max(1.0, self.period):
                raise ValueError(
                    f"controller called {dt:.6g} s after the previous sample; "
                    f"it must be called every period = {self.period:.6g} s"
                )
        self._last_time = t
        self.observer.correct(q_meas)
        return q_ref, qd_ref, qdd_ref

    def _step_out(self, tau: np.ndarray) -> np.ndarray:
        limit = self.torque_limit
        if self.structure == "reference":
            # (2.7): the plant gets τ_RC + τ_RO, τ_RO = −L_D q̃̇_obs − L q̃_obs; the
            # model (the reference) runs on τ_RC alone
            total = tau - self.observer.correction
            self._saturated = np.abs(total) > limit
            self.observer.predict(np.clip(tau, -limit, limit))
            return np.clip(total, -limit, limit)
        self._saturated = np.abs(tau) > limit
        tau = np.clip(tau, -limit, limit)
        self.observer.predict(tau)
        return tau

    @property
    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """The observer's (q̂ [rad], q̂̇ [rad/s]), each (3,), used by the last command."""
        return self._estimate

    @property
    def saturated(self) -> np.ndarray:
        """Which joints' last command (3,) bool was clipped to the torque limit."""
        return self._saturated.copy()


class MRCController(_ObserverController):
    """The paper's observer-based backstepping ("MRC") controller, (3.2).

    Args:
        model: the model the controller and its observer carry (nominal parameters).
        gains: K_P, K_D of (3.2).
        observer_gains: L, L_D of the observer.
        torque_limit: joint-side torque limit (3,) or scalar [N·m], e.g.
            :attr:`hydroarm.actuators.ActuatorParams.command_limit`.
        **options: the shared keyword options of the observer and its use
            (``period``, ``substeps``, ``actuator_lag``, ``measurement_delay``,
            ``structure``, ``observer_init``, ``observer_integrator``), documented
            in :class:`_ObserverController`.
    """

    def __init__(
        self,
        model: AnalyticModel,
        gains: MRCGains,
        observer_gains: ObserverGains,
        *,
        torque_limit: np.ndarray | float,
        **options: Any,
    ) -> None:
        super().__init__(model, observer_gains, torque_limit=torque_limit, **options)
        self.gains = gains
        self._KP = np.array(gains.K_P)
        self._KD = np.array(gains.K_D)
        self._estimate = (np.zeros(3), np.zeros(3))

    def reset(self, obs: Mapping[str, Any]) -> None:
        """Start at the first sample: the observer takes the measured position at rest."""
        self._start(obs)
        self._estimate = self.observer.estimate

    def __call__(self, obs: Mapping[str, Any]) -> np.ndarray:
        """Joint torque command (3,) [N·m] for this sample, clipped to the limit."""
        q_ref, qd_ref, qdd_ref = self._step_in(obs)
        q_hat, qd_hat = self.observer.estimate
        self._estimate = (q_hat, qd_hat)
        e, ed = q_ref - q_hat, qd_ref - qd_hat
        M, bias = self.model.mass_matrix_and_bias(q_hat, qd_hat)
        tau = M @ (qdd_ref + self._KP * e + self._KD * ed) + bias
        return self._step_out(tau)


class PIDController(_ObserverController):
    """The paper's PID comparison controller (4.1) on the PD observer's estimates.

    Args:
        gains: K_P, K_D, K_I of (4.1).
        observer_gains: L, L_D of the observer (the same as the MRC's, §4.2).
        model: the model the observer runs (the PID law itself uses none).
        torque_limit: joint-side torque limit (3,) or scalar [N·m].
        anti_windup: if True, the integral is not updated on a joint whose command
            was clipped at the previous sample (conditional integration); the paper
            has none, so the default is False.
        **options: the shared keyword options, as for :class:`MRCController`.
    """

    def __init__(
        self,
        gains: PIDGains,
        observer_gains: ObserverGains,
        model: AnalyticModel,
        *,
        torque_limit: np.ndarray | float,
        anti_windup: bool = False,
        **options: Any,
    ) -> None:
        super().__init__(model, observer_gains, torque_limit=torque_limit, **options)
        self.gains = gains
        self.anti_windup = bool(anti_windup)
        self._KP = np.array(gains.K_P)
        self._KD = np.array(gains.K_D)
        self._KI = np.array(gains.K_I)
        self._integral = np.zeros(3)
        self._estimate = (np.zeros(3), np.zeros(3))

    def reset(self, obs: Mapping[str, Any]) -> None:
        """Start at the first sample: observer at the measured position, integral zero."""
        self._start(obs)
        self._integral = np.zeros(3)
        self._estimate = self.observer.estimate

    @property
    def integral(self) -> np.ndarray:
        """∫q̃ dt (3,) [rad·s] so far."""
        return self._integral.copy()

    def __call__(self, obs: Mapping[str, Any]) -> np.ndarray:
        """Joint torque command (3,) [N·m] for this sample, clipped to the limit."""
        q_ref, qd_ref, _ = self._step_in(obs)
        q_hat, qd_hat = self.observer.estimate
        self._estimate = (q_hat, qd_hat)
        e, ed = q_ref - q_hat, qd_ref - qd_hat
        grow = ~self._saturated if self.anti_windup else np.ones(3, dtype=bool)
        self._integral = self._integral + np.where(grow, e * self.period, 0.0)
        tau = self._KD * ed + self._KP * e + self._KI * self._integral
        return self._step_out(tau)


@dataclass(frozen=True)
class ControllerOptions:
    """How the controllers are implemented where the paper leaves it open.

    Attributes:
        structure: where the observer's PD term acts: "reference" (the paper's
            (2.7): the plant gets τ_RC + τ_RO and the model runs on τ_RC) or
            "luenberger" (the correction drives the model, the plant gets τ).
        model_actuator_lag: if True, the observer's model feeds its torque through
            the actuator's nominal first-order lag.
        compensate_sensor_delay: if True, each measurement is compared with the
            estimate at the instant it was taken (the sensor's nominal latency).
        substeps: RK4 steps of the observer per control period.
        pid_anti_windup: conditional integration in the PID.
        observer_init: where the estimate starts, "measurement" or "reference".
        observer_integrator: "analytic" (RK4 of the analytic model, the default) or
            "mujoco" (MuJoCo's RK4 on the same equations, at native speed).
    """

    structure: Structure = "reference"
    model_actuator_lag: bool = False
    compensate_sensor_delay: bool = False
    substeps: int = 5
    pid_anti_windup: bool = False
    observer_init: ObserverInit = "measurement"
    observer_integrator: Integrator = "analytic"

    def __post_init__(self) -> None:
        if self.observer_init not in OBSERVER_INITS:
            raise ParameterError(
                f"observer_init must be one of {OBSERVER_INITS}, got {self.observer_init!r}"
            )
        if self.structure not in STRUCTURES:
            raise ParameterError(f"structure must be one of {STRUCTURES}, got {self.structure!r}")
        if int(self.substeps) != self.substeps or self.substeps < 1:
            raise ParameterError(f"substeps must be an integer >= 1, got {self.substeps!r}")
        if self.observer_integrator not in INTEGRATORS:
            raise ParameterError(
                f"observer_integrator must be one of {INTEGRATORS}, "
                f"got {self.observer_integrator!r}"
            )
