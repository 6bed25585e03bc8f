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

The registry :data:`CONTROLLERS` (name → :class:`ControllerEntry`) is what the rest of
hydroarm knows of controllers: task files read ``[controller.<name>]`` into the
entry's gains class, :func:`hydroarm.experiment.make_policy` calls its builder,
``hydroarm run --controller`` offers its names, sweeps and tuning accept them, and
the figures take its label and colour. A new controller is one module that defines
its law and gains and calls :func:`register` (README, "Extending hydroarm").
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal, Protocol

import numpy as np

from hydroarm import native, native_controller, trajectories
from hydroarm._checks import clip, vector
from hydroarm.adaptation import PayloadAdaptation, PayloadEstimator
from hydroarm.arms.dynamics import ArmDynamics
from hydroarm.drive import CommandFilter, DriveModel
from hydroarm.dynamics import AnalyticModel
from hydroarm.native_controller import LawSettings, NativePeriod, unsupported
from hydroarm.observer import (
    INTEGRATORS,
    PREDICTIONS,
    Diag,
    GainsMixin,
    Integrator,
    ObserverGains,
    PDObserver,
    Prediction,
    PredictorObserver,
    SampledGains,
    bandwidth_gains,
    diagonal,
    kalman_gains,
    sized,
    table2_gains,
)
from hydroarm.params import ParameterError, Payload, Water
from hydroarm.registry import Registry

if TYPE_CHECKING:  # the builders take an experiment; config imports this module
    from hydroarm.config import Experiment

OBSERVATION_KEYS = ("time", "joint_pos", "q_ref", "qd_ref", "qdd_ref")

Structure = Literal["reference", "luenberger"]
STRUCTURES: tuple[str, ...] = ("reference", "luenberger")
ObserverInit = Literal["measurement", "reference"]
ObserverKind = Literal["pd", "predictor"]
OBSERVER_KINDS: tuple[str, ...] = ("pd", "predictor")
ObserverDesign = Literal["bandwidth", "table2", "kalman"]
OBSERVER_DESIGNS: tuple[str, ...] = ("bandwidth", "table2", "kalman")
OBSERVER_INITS: tuple[str, ...] = ("measurement", "reference")


@dataclass(frozen=True)
class MRCGains(GainsMixin):
    """Gains of the MRC law (3.2), the paper's Table 2 (K_PR, K_DR).

    Attributes:
        K_P: proportional diagonal (3,) [1/s²], > 0 (it multiplies M(q̂)).
        K_D: derivative diagonal (3,) [1/s], > 0.
    """

    K_P: Diag = (5.0, 10.0, 12.0)
    K_D: Diag = (3.0, 5.0, 8.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "K_P", diagonal("K_P", self.K_P))
        object.__setattr__(self, "K_D", diagonal("K_D", self.K_D))

    @classmethod
    def paper(cls) -> MRCGains:
        """Table 2 as typeset: K_PR = diag(5, 10, 12), K_DR = diag(3, 5, 8).

        (docs/errata.md: the text extraction had suggested K_DR = diag(1, 1.5, 2).)
        """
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
    K_I: Diag = (1.0, 1.5, 2.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "K_P", diagonal("K_P", self.K_P))
        object.__setattr__(self, "K_D", diagonal("K_D", self.K_D))
        object.__setattr__(self, "K_I", diagonal("K_I", self.K_I, allow_zero=True))

    @classmethod
    def paper(cls) -> PIDGains:
        """Table 2 as typeset: K_P = diag(60, 80, 75), K_D = diag(35, 40, 50).

        K_I = diag(1, 1.5, 2) (docs/errata.md: the text extraction had suggested
        K_I = diag(3, 5, 8)).
        """
        return cls()


def _observation(
    obs: Mapping[str, Any], n: int = 3
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    missing = [k for k in OBSERVATION_KEYS if k not in obs]
    if missing:
        raise KeyError(f"observation lacks {missing}; needs {list(OBSERVATION_KEYS)}")
    t = float(obs["time"])
    if not math.isfinite(t):
        raise ValueError(f"observation time must be finite, got {t!r}")
    return (
        t,
        vector("joint_pos", obs["joint_pos"], n),
        vector("q_ref", obs["q_ref"], n),
        vector("qd_ref", obs["qd_ref"], n),
        vector("qdd_ref", obs["qdd_ref"], n),
    )


class _Synced:
    """A controller attribute that is brought up to date from the native period when read.

    Stored as ``_<name>``; reading it while the native period leads (``_stale``)
    first copies the period's state into the objects (``_sync``).
    """

    def __set_name__(self, owner: type, name: str) -> None:
        self.slot = "_" + name

    def __get__(self, obj: Any, owner: type | None = None) -> Any:
        if obj is None:
            return self
        if obj._stale:
            obj._sync()
        return getattr(obj, self.slot)

    def __set__(self, obj: Any, value: Any) -> None:
        setattr(obj, self.slot, value)


class ObserverController:
    """What both controllers share: observer, drive, torque limit, sample timing.

    Two observers can serve the law. By default the paper's continuous PD observer
    (:class:`~hydroarm.observer.PDObserver`), built here from ``observer_gains`` and
    the options below. With ``predictor`` given, the working design's sampled
    observer (:class:`~hydroarm.observer.PredictorObserver`), which carries its own
    drive model; then ``drive`` options apply: the law's joint torque becomes a
    command through :meth:`hydroarm.drive.DriveModel.invert` (``invert_lag``) or
    :meth:`~hydroarm.drive.DriveModel.command_for`, the MRC law cancels the
    observer's disturbance estimate d̂ and, with ``payload`` given, the model that
    observer and law carry takes the payload estimate over once per sample.

    Args:
        model: the model the observer (and the MRC law) carries.
        observer_gains: L, L_D of the PD observer (unused with ``predictor``).
        torque_limit: joint-side torque limit (3,) or scalar [N·m].
        period: control and measurement period [s].
        substeps: RK4 steps of the observer per period.
        actuator_lag: actuator time constant the PD observer models [s]
            (:class:`~hydroarm.observer.PDObserver`).
        measurement_delay: sensor latency the PD observer compensates [samples].
        structure: where the PD observer's term acts, "reference" (the paper's
            (2.7), the default) or "luenberger"; see the module docstring.
        observer_init: start the estimate at the first "measurement" (at rest) or
            at the "reference" q_d(0).
        observer_integrator: "analytic" or "mujoco" (see
            :class:`~hydroarm.observer.PDObserver`).
        predictor: the working design's observer, or None for the PD observer.
        invert_lag: with ``predictor``: invert the drive's lag over one period.
        payload: with ``predictor``: the payload estimator, or None.
        command_filter: with ``predictor``: the low-pass on the clipped command
            (:class:`~hydroarm.drive.CommandFilter`), or None; the predictor is told
            the filtered command, the one the drive gets.
        native: run each period in C (:mod:`hydroarm.native_controller`) where it
            applies (:attr:`native_reason` says why not); the objects' state
            (``predictor``, ``payload``, ``model``) is brought up to date whenever
            they are read.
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
        predictor: PredictorObserver | None = None,
        invert_lag: bool = False,
        payload: PayloadEstimator | None = None,
        predict_law: bool = False,
        command_filter: CommandFilter | None = None,
        native: bool = False,
    ) -> None:
        self._stale = False  # the native period holds a newer state than the objects
        self._native: NativePeriod | None = None
        self._native_period: NativePeriod | None = None
        self._native_loaded = False
        self._native_dropped: str | None = None
        self.native = bool(native)
        if observer_init not in OBSERVER_INITS:
            raise ParameterError(
                f"observer_init must be one of {OBSERVER_INITS}, got {observer_init!r}"
            )
        self.observer_init = observer_init
        if structure not in STRUCTURES:
            raise ParameterError(f"structure must be one of {STRUCTURES}, got {structure!r}")
        self.structure = structure
        n = self.n = model.n
        limit = np.array(torque_limit, dtype=float)
        if limit.shape == ():
            limit = np.full(n, float(limit))
        if limit.shape != (n,) or not np.all(np.isfinite(limit)) or np.any(limit <= 0):
            raise ParameterError(
                f"torque_limit must be a positive scalar or {n} positive values, "
                f"got {torque_limit!r}"
            )
        if predictor is None and payload is not None:
            raise ParameterError("payload adaptation needs the predictor observer")
        if predictor is None and command_filter is not None:
            raise ParameterError("the command filter needs the predictor observer")
        self.command_filter = command_filter
        self._model = model
        self._nominal_arm = model.arm
        self._nominal_model = model
        self.torque_limit = limit
        self.period = float(period)
        self._predictor = predictor
        self.invert_lag = bool(invert_lag)
        self.predict_law = bool(predict_law)
        self._payload = payload
        self._observer: PDObserver | PredictorObserver
        if predictor is not None:
            self._observer = predictor
            predictor.set_model(model)
        else:
            self._observer = PDObserver(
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
        self._saturated = np.zeros(n, dtype=bool)
        self._ready = False
        self._estimate = (np.zeros(n), np.zeros(n))

    # the objects the native period keeps up to date when read: the predictor observer
    # (None: the PD observer serves), the observer the law uses, the payload estimator
    # (or None) and the model observer and law carry now (its payload the estimate's)
    predictor: PredictorObserver | None = _Synced()  # type: ignore[assignment]
    observer: PDObserver | PredictorObserver = _Synced()  # type: ignore[assignment]
    payload: PayloadEstimator | None = _Synced()  # type: ignore[assignment]
    model: Any = _Synced()

    @property
    def native_reason(self) -> str | None:
        """Why the periods run in Python (None: they run in C), known after :meth:`reset`."""
        if self._native is not None:
            return None
        if not self.native:
            return "native is off"
        if self._native_dropped is not None:
            return self._native_dropped
        reason = self._unsupported()
        if reason is None and native_controller.library() is None:
            return f"the native library is unavailable ({native.unavailable_reason()})"
        return reason

    def _unsupported(self) -> str | None:
        """Why the native period cannot run this controller (None: it can)."""
        return unsupported(
            self._predictor,
            self._model,
            command_filter=self.command_filter,
            arm=self._nominal_arm if self._payload is not None else None,
        )

    def _law_settings(self) -> LawSettings:
        """The law's part of the period, for the native period (each controller's own)."""
        raise NotImplementedError

    def _bind_native(self) -> None:
        """Use the native period from this reset on, where it applies."""
        self._native = None
        self._native_dropped = None
        if not self.native:
            return
        if self._unsupported():
            return
        assert self._predictor is not None
        stale = self._native_period
        if stale is not None and stale.integrator is not self._predictor.model_integrator:
            self._native_period = None  # built for a model replaced since
        if self._native_period is None:
            lib = native_controller.library()
            if lib is None:
                return
            assert self._predictor is not None
            self._native_period = NativePeriod(
                self._law_settings(),
                self._predictor,
                self._payload,
                self._nominal_arm if self._payload is not None else None,
                lib,
            )
        self._native = self._native_period
        self._native_loaded = False

    def _native_load(self) -> None:
        """The native period takes the objects' state (after a reset or a read)."""
        assert self._native is not None and self._predictor is not None
        self._native.load(
            self._predictor.snapshot(),
            mass=self._payload.mass if self._payload is not None else 0.0,
            integral=self._native_integral(),
        )
        self._native_loaded = True

    def _native_integral(self) -> np.ndarray:
        return np.zeros(self.n)

    def _sync(self) -> None:
        """Bring the objects up to date from the native period; they lead from now on."""
        native_period = self._native
        assert native_period is not None and self._predictor is not None
        self._stale = False
        self._predictor.restore(native_period.state())
        if self._payload is not None:
            self._payload.mass = native_period.mass
            self._use_payload(native_period.mass)
        self._saturated = native_period.saturated
        self._estimate = native_period.estimate
        self._native_store()
        self._native_loaded = False

    def _native_store(self) -> None:
        """The controller's own state from the native period (the PID's integral)."""

    def _native_call(self, obs: Mapping[str, Any]) -> np.ndarray:
        """One period in C (see :mod:`hydroarm.native_controller`)."""
        native_period = self._native
        assert native_period is not None and self._predictor is not None
        if self._predictor.model_integrator is not native_period.integrator:
            # the model was replaced (PredictorObserver.use_integrator): Python from now on
            if self._stale:
                self._sync()
            self._native = None
            self._native_dropped = "its model was replaced after the start (use_integrator)"
            return type(self).__call__(self, obs)  # type: ignore[operator]
        if self._stale is False and not self._native_loaded:
            self._native_load()
        t = obs["time"]
        self._check_timing(t)
        try:
            command = native_period.step(
                obs["joint_pos"], obs["q_ref"], obs["qd_ref"], obs["qdd_ref"]
            )
        except (ValueError, KeyError):
            _observation(obs, self.n)  # names what is wrong with the observation
            raise
        self._last_time = float(t)
        self._stale = True
        return command

    def _start(self, obs: Mapping[str, Any]) -> None:
        if self._stale:
            self._sync()
        _, q_meas, q_ref, _, _ = _observation(obs, self.n)
        if self.payload is not None:
            self.payload.reset()
            self._use_payload(self.payload.mass)
        self.observer.reset(q_meas if self.observer_init == "measurement" else q_ref)
        self._last_time = None
        self._saturated = np.zeros(self.n, dtype=bool)
        self._estimate = self.observer.estimate
        if self.command_filter is not None:
            self.command_filter.reset()
        self._ready = True
        self._bind_native()

    def _use_payload(self, mass: float) -> None:
        if not isinstance(self.model, AnalyticModel):  # any arm's model (ArmDynamics)
            self.model = self.model.with_payload(mass)
            self.observer.set_model(self.model)  # type: ignore[union-attr]
            return
        arm = self._nominal_arm
        payload = None
        if mass > 0.0:
            radius = arm.payload.radius if arm.payload is not None else Payload(1.0).radius
            payload = Payload(mass, radius=radius)
        self.model = self._nominal_model.with_payload(payload)
        self.observer.set_model(self.model)  # type: ignore[union-attr]

    @property
    def payload_estimate(self) -> float:
        """The payload mass the controller's model carries now [kg] (nan without adaptation)."""
        if self._payload is None:
            return float("nan")
        if self._stale:
            return self._native.mass  # type: ignore[union-attr]
        return self._payload.mass

    def _check_timing(self, t: float) -> None:
        """Refuse a sample that does not come one ``period`` after the previous one."""
        if self._last_time is not None:
            dt = t - self._last_time
            if abs(dt - self.period) > 1e-6 * max(1.0, self.period):
                raise ValueError(
                    f"controller called {dt:.6g} s after the previous sample; "
                    f"it must be called every period = {self.period:.6g} s"
                )

    def _step_in(self, obs: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if not self._ready:
            raise RuntimeError("call reset(obs) before the first command")
        t, q_meas, q_ref, qd_ref, qdd_ref = _observation(obs, self.n)
        self._check_timing(t)
        self._last_time = t
        self.observer.correct(q_meas)
        self._estimate = self.observer.estimate
        return q_ref, qd_ref, qdd_ref

    def _model_terms(self) -> tuple[np.ndarray, np.ndarray]:
        """M(q̂) and b(q̂, q̂̇) of the model now, after this sample's payload update."""
        q_hat, qd_hat = self._estimate
        pred = self.predictor
        terms = self.model if pred is None else pred
        M, bias = terms.mass_matrix_and_bias(q_hat, qd_hat)
        if self.payload is None:
            return M, bias
        assert pred is not None
        disturbance = pred.disturbance
        qdd_hat = np.linalg.solve(M, pred.joint_torque + disturbance - bias)
        delta, shift = self.payload.update(q_hat, qd_hat, qdd_hat, disturbance)
        if delta == 0.0:
            return M, bias
        pred.shift_disturbance(shift)
        self._use_payload(self.payload.mass)
        return pred.mass_matrix_and_bias(q_hat, qd_hat)

    def _step_out(self, tau: np.ndarray) -> np.ndarray:
        limit = self.torque_limit
        if self.predictor is not None:
            drive = self.predictor.drive
            raw = self._command(tau)
            # the drive's limit is the driver's (ActuatorParams.command_limit)
            limit = np.minimum(limit, drive.limits)
            self._saturated = np.abs(raw) > limit
            command = clip(raw, -limit, limit)
            if self.command_filter is not None:
                command = self.command_filter(command)
            self.predictor.predict(command)
            return command
        if self.structure == "reference":
            # (2.7): the plant gets τ_RC + τ_RO, τ_RO = −L_D q̃̇_obs − L q̃_obs; the
            # model (the reference) runs on τ_RC alone
            total = tau - self.observer.correction  # type: ignore[union-attr]
            self._saturated = np.abs(total) > limit
            self.observer.predict(clip(tau, -limit, limit))
            return clip(total, -limit, limit)
        self._saturated = np.abs(tau) > limit
        tau = clip(tau, -limit, limit)
        self.observer.predict(tau)
        return tau

    def _command(self, tau: np.ndarray) -> np.ndarray:
        """The predictor's drive command (3,), not clipped, for the joint torque ``tau``."""
        assert self.predictor is not None
        drive = self.predictor.drive
        if self.invert_lag:
            return drive.inverse(self.predictor.joint_torque, tau)
        return tau / drive.gain

    @property
    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """The observer's (q̂ [rad], q̂̇ [rad/s]), each (3,), used by the last command."""
        if self._stale:
            return self._native.estimate  # type: ignore[union-attr]
        return self._estimate

    @property
    def saturated(self) -> np.ndarray:
        """Which joints' last command (3,) bool was clipped to the torque limit."""
        if self._stale:
            return self._native.saturated  # type: ignore[union-attr]
        return self._saturated.copy()


class MRCController(ObserverController):
    """The paper's observer-based backstepping ("MRC") controller, (3.2).

    With the predictor observer the law also cancels the disturbance estimate:
    τ = M(q̂)(q̈_d + K_P q̃ + K_D q̃̇) + b(q̂, q̂̇) − d̂.

    Args:
        model: the model the controller and its observer carry (nominal parameters).
        gains: K_P, K_D of (3.2).
        observer_gains: L, L_D of the observer.
        torque_limit: joint-side torque limit (3,) or scalar [N·m], e.g.
            :attr:`hydroarm.actuators.ActuatorParams.command_limit`.
        **options: the shared keyword options of the observer and its use
            (``period``, ``substeps``, ``actuator_lag``, ``measurement_delay``,
            ``structure``, ``observer_init``, ``observer_integrator``,
            ``predictor``, ``invert_lag``, ``payload``), documented in
            :class:`ObserverController`.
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
        self._KP = sized("[controller.mrc] K_P", gains.K_P, self.n)
        self._KD = sized("[controller.mrc] K_D", gains.K_D, self.n)
        self._ahead: tuple[DriveModel, bool, tuple[np.ndarray, float, float, np.ndarray]] | None
        self._ahead = None

    def reset(self, obs: Mapping[str, Any]) -> None:
        """Start at the first sample: the observer takes the measured position at rest."""
        self._start(obs)

    def __call__(self, obs: Mapping[str, Any]) -> np.ndarray:
        """Joint torque command (3,) [N·m] for this sample, clipped to the limit."""
        if self._native is not None:
            return self._native_call(obs)
        q_ref, qd_ref, qdd_ref = self._step_in(obs)
        q_hat, qd_hat = self._estimate
        M, bias = self._model_terms()
        tau = self._law(M, bias, q_hat, qd_hat, q_ref, qd_ref, qdd_ref)
        if self.predict_law and self.predictor is not None:
            tau = self._law_ahead(tau, M, q_ref, qd_ref, qdd_ref)
        return self._step_out(tau)

    def _law_settings(self) -> LawSettings:
        return LawSettings(
            law="mrc",
            period=self.period,
            K_P=self._KP,
            K_D=self._KD,
            K_I=np.zeros(self.n),
            torque_limit=self.torque_limit,
            invert_lag=self.invert_lag,
            predict_law=self.predict_law,
            anti_windup=False,
        )

    def _law(
        self,
        M: np.ndarray,
        bias: np.ndarray,
        q_hat: np.ndarray,
        qd_hat: np.ndarray,
        q_ref: np.ndarray,
        qd_ref: np.ndarray,
        qdd_ref: np.ndarray,
    ) -> np.ndarray:
        e, ed = q_ref - q_hat, qd_ref - qd_hat
        tau = M @ (qdd_ref + self._KP * e + self._KD * ed) + bias
        if self.predictor is not None:
            tau = tau - self.predictor.disturbance
        return tau

    def _law_ahead(
        self,
        tau_now: np.ndarray,
        M: np.ndarray,
        q_ref: np.ndarray,
        qd_ref: np.ndarray,
        qdd_ref: np.ndarray,
    ) -> np.ndarray:
        """The law's torque for the state one period ahead, where the drive reaches it.

        The command c0 of ``tau_now`` predicts the state at t + T (the observer's
        model, lag included); the law there, with the reference extrapolated by its
        own derivatives (q_d + Tq̇_d + T²/2 q̈_d, q̇_d + Tq̈_d), gives τ(c0); the
        command's own effect on that state is linear, Δq̂ = M⁻¹kΔc·s_q,
        Δq̂̇ = M⁻¹kΔc·s_v (:attr:`~hydroarm.observer.PredictorObserver.command_sensitivity`),
        so the law's torque for the command finally sent is τ(c0) + G(c − c0),
        G = −M(K_P s_q + K_D s_v)M⁻¹k, solved with the drive's inversion for c. The
        returned torque is the target that :meth:`_step_out` then inverts.
        """
        pred = self.predictor
        assert pred is not None
        drive, T = pred.drive, self.period
        c0 = self._command(tau_now)
        q1, qd1, _ = pred.predict_ahead(clip(c0, -self.torque_limit, self.torque_limit))
        M1, bias1 = pred.mass_matrix_and_bias(q1, qd1)
        q_ref1 = q_ref + T * qd_ref + 0.5 * T * T * qdd_ref
        qd_ref1 = qd_ref + T * qdd_ref
        tau0 = self._law(M1, bias1, q1, qd1, q_ref1, qd_ref1, qdd_ref)
        v, alpha, scale, scaled_eye = self._ahead_constants(pred)
        # −M diag(v) M⁻¹ k, the diagonal product as the column scaling it is
        G = (-M * v) @ np.linalg.inv(M) * drive.gain
        # c = inverse(τ), τ = τ0 + G(c − c0), with inverse(τ) = (τ − α τ̂_a)/scale
        # (or τ/k without inversion): solve for c, return its τ
        lagged = alpha * pred.joint_torque
        rhs = tau0 - G @ c0 - lagged
        c = np.linalg.solve(scaled_eye - G, rhs)
        return scale * c + lagged

    def _ahead_constants(
        self, pred: PredictorObserver
    ) -> tuple[np.ndarray, float, float, np.ndarray]:
        """The look-ahead's numbers that depend on the gains and the drive alone.

        (K_P s_q + K_D s_v, α, scale = k(1 − α), scale·I), computed once per drive and
        ``invert_lag`` (they were computed every period: the same operations, so the
        same numbers).
        """
        drive = pred.drive
        cached = self._ahead
        if cached is not None and cached[0] is drive and cached[1] == self.invert_lag:
            return cached[2]
        s_q, s_v = pred.command_sensitivity
        alpha = drive.alpha if self.invert_lag else 0.0
        scale = drive.gain * (1.0 - alpha)
        numbers = (self._KP * s_q + self._KD * s_v, alpha, scale, scale * np.eye(self.n))
        self._ahead = (drive, self.invert_lag, numbers)
        return numbers


class PIDController(ObserverController):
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
        self._KP = sized("[controller.pid] K_P", gains.K_P, self.n)
        self._KD = sized("[controller.pid] K_D", gains.K_D, self.n)
        self._KI = sized("[controller.pid] K_I", gains.K_I, self.n)
        self._integral = np.zeros(self.n)

    def reset(self, obs: Mapping[str, Any]) -> None:
        """Start at the first sample: observer at the measured position, integral zero."""
        self._start(obs)
        self._integral = np.zeros(self.n)

    @property
    def integral(self) -> np.ndarray:
        """∫q̃ dt (3,) [rad·s] so far."""
        if self._stale:
            self._sync()
        return self._integral.copy()

    def _law_settings(self) -> LawSettings:
        return LawSettings(
            law="pid",
            period=self.period,
            K_P=self._KP,
            K_D=self._KD,
            K_I=self._KI,
            torque_limit=self.torque_limit,
            invert_lag=self.invert_lag,
            predict_law=False,
            anti_windup=self.anti_windup,
        )

    def _native_integral(self) -> np.ndarray:
        return self._integral

    def _native_store(self) -> None:
        assert self._native is not None
        self._integral = self._native.integral

    def __call__(self, obs: Mapping[str, Any]) -> np.ndarray:
        """Joint torque command (3,) [N·m] for this sample, clipped to the limit."""
        if self._native is not None:
            return self._native_call(obs)
        q_ref, qd_ref, _ = self._step_in(obs)
        q_hat, qd_hat = self._estimate
        if self.payload is not None:
            self._model_terms()  # the shared observer's model follows the estimate
        e, ed = q_ref - q_hat, qd_ref - qd_hat
        grow = ~self._saturated if self.anti_windup else np.ones(self.n, dtype=bool)
        self._integral = self._integral + np.where(grow, e * self.period, 0.0)
        tau = self._KD * ed + self._KP * e + self._KI * self._integral
        return self._step_out(tau)


@dataclass(frozen=True)
class ControllerOptions:
    """How the controllers are implemented where the paper leaves it open.

    The defaults are the working design (docs/reproduction.md): the predictor
    observer at ω_o = 8 rad/s with the drive's lag and the sensor latency
    compensated, the lag inverted, the MRC law on the state one period ahead,
    disturbance estimate and payload adaptation on.
    :meth:`paper` gives the paper's literal reading.

    Attributes:
        structure: where the observer's PD term acts: "reference" (the paper's
            (2.7): the plant gets τ_RC + τ_RO and the model runs on τ_RC) or
            "luenberger" (the correction drives the model, the plant gets τ).
        model_actuator_lag: if True, the observer's model feeds its torque through
            the actuator's nominal first-order lag.
        compensate_sensor_delay: if True, each measurement is compared with the
            estimate at the instant it was taken (the sensor's nominal latency).
        substeps: RK4 steps of the observer per control period ("rk4" prediction).
        prediction: how the predictor observer predicts a period: "rk4" (the
            default: ``substeps`` RK4 steps of the model, the exact prediction the
            loop's analysis assumes) or "frozen" (one step with M and b held at the
            period's start and the drive's lag exact,
            :meth:`~hydroarm.observer.PredictorObserver.frozen_step`: one
            evaluation of M and b per prediction where ``substeps`` RK4 steps make
            four each; analysed as run by :func:`hydroarm.stability.frozen_model`).
        pid_anti_windup: conditional integration in the PID.
        observer_init: where the estimate starts, "measurement" or "reference".
        observer_integrator: where the controller's model is evaluated: "mujoco" (the
            default: the observer's RK4 and the law's M and bias on a ``paper``-mode
            MuJoCo model of the nominal arm, the analytic model's equations at native
            speed, held equal to it by the tests) or "analytic" (the analytic
            Newton–Euler model itself, the reference; the literal reading's choice).
        observer: "pd" (the paper's continuous PD observer, discretised as in
            :class:`~hydroarm.observer.PDObserver`) or "predictor" (the working
            design, :class:`~hydroarm.observer.PredictorObserver`; then
            ``model_actuator_lag`` and ``compensate_sensor_delay`` switch its drive
            lag and its Smith prediction, and ``structure`` does not apply).
        observer_gains: the predictor's correction gains: "bandwidth" (every error
            pole at z = exp(−ω_o T)) or "table2" (the poles of the paper's PD
            observer with Table 2's L, L_D at the trajectory's start) or "kalman" (the
            steady-state Kalman filter of the same sampled per-joint model,
            :func:`~hydroarm.observer.kalman_gains`: the measurement noise is
            ``[sensor] noise_std``, > 0; the process noise the two knobs below).
        observer_bandwidth: ω_o [rad/s] of "bandwidth", > 0.
        kalman_disturbance_noise: σ_a [rad/s²/√s] of "kalman", > 0 with the
            disturbance estimate: the disturbance acceleration (the torque the model
            lacks over the inertia: payload, current, model error) is a random walk
            of this intensity. Larger: faster, noisier estimate.
        kalman_velocity_noise: σ_v [rad/s/√s] of "kalman", ≥ 0 (> 0 without the
            disturbance estimate): a white acceleration on the velocity.
        disturbance_estimate: the predictor estimates a disturbance torque d̂ (an
            extended state) and the MRC law cancels it.
        invert_actuator_lag: the drive inverts its nominal lag over one period so
            that the joint torque reaches the law's value at the period's end.
        command_filter: cutoff f_c [Hz] of a low-pass on the drive command, ≥ 0 (0:
            none, the default); each stage's pole a = exp(−2π f_c T). Needs the
            predictor observer, which predicts with the filtered command
            (:class:`~hydroarm.drive.CommandFilter`, in the loop's analysis).
        command_filter_order: its number of equal first-order stages, ≥ 1.
        payload_adaptation: estimate the payload at the tool tip online
            (:mod:`hydroarm.adaptation`) and carry it in the model.
        payload_time_constant: τ_m [s] of the payload estimate, > 0.
        payload_known: the controller's model is told the plant's payload mass (a
            reading of §4.2, measured as a switch).
        predict_law: the MRC law is evaluated on the state predicted one period
            ahead, where the lag-inverting drive reaches its torque
            (:meth:`MRCController._law_ahead`); widens the plant inertia and lag the
            loop tolerates (``hydroarm.stability``).
        native: run the controller's period in C where it applies (the predictor
            observer on MuJoCo, an MJCF arm, no command filter:
            :mod:`hydroarm.native_controller`), else in Python; the two agree to
            rounding (tested over whole episodes). No effect on the paper arm.
    """

    structure: Structure = "reference"
    model_actuator_lag: bool = True
    compensate_sensor_delay: bool = True
    substeps: int = 5
    prediction: Prediction = "rk4"
    pid_anti_windup: bool = False
    observer_init: ObserverInit = "measurement"
    observer_integrator: Integrator = "mujoco"
    observer: ObserverKind = "predictor"
    observer_gains: ObserverDesign = "bandwidth"
    observer_bandwidth: float = 8.0
    kalman_disturbance_noise: float = 1.0
    kalman_velocity_noise: float = 0.0
    disturbance_estimate: bool = True
    invert_actuator_lag: bool = True
    command_filter: float = 0.0
    command_filter_order: int = 1
    payload_adaptation: bool = True
    payload_time_constant: float = 0.3
    payload_known: bool = False
    predict_law: bool = True
    native: bool = True

    @classmethod
    def paper(cls) -> ControllerOptions:
        """The paper's literal reading (``tasks/paper/``).

        The continuous PD observer of (2.7), no delay compensation, no disturbance
        estimate, no adaptation.
        """
        return cls(
            model_actuator_lag=False,
            compensate_sensor_delay=False,
            observer="pd",
            disturbance_estimate=False,
            invert_actuator_lag=False,
            payload_adaptation=False,
            predict_law=False,
            observer_integrator="analytic",
        )

    def __post_init__(self) -> None:
        if self.observer not in OBSERVER_KINDS:
            raise ParameterError(f"observer must be one of {OBSERVER_KINDS}, got {self.observer!r}")
        if self.observer_gains not in OBSERVER_DESIGNS:
            raise ParameterError(
                f"observer_gains must be one of {OBSERVER_DESIGNS}, got {self.observer_gains!r}"
            )
        for name in ("observer_bandwidth", "payload_time_constant"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ParameterError(f"{name} must be > 0, got {value!r}")
        for name in ("kalman_disturbance_noise", "kalman_velocity_noise"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise ParameterError(f"{name} must be >= 0, got {value!r}")
        if self.observer_gains == "kalman":
            if self.disturbance_estimate and self.kalman_disturbance_noise == 0:
                raise ParameterError(
                    'kalman_disturbance_noise must be > 0 with observer_gains = "kalman" '
                    "and disturbance_estimate (the disturbance state needs process noise)"
                )
            if not self.disturbance_estimate and self.kalman_velocity_noise == 0:
                raise ParameterError(
                    'kalman_velocity_noise must be > 0 with observer_gains = "kalman" '
                    "and no disturbance_estimate (the velocity state needs process noise)"
                )
        value = self.command_filter
        if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
            raise ParameterError(f"command_filter must be >= 0 Hz, got {value!r}")
        order = self.command_filter_order
        if isinstance(order, bool) or not isinstance(order, int) or order < 1:
            raise ParameterError(f"command_filter_order must be an integer >= 1, got {order!r}")
        if self.command_filter > 0 and self.observer != "predictor":
            raise ParameterError('command_filter needs observer = "predictor"')
        if self.payload_adaptation and self.observer != "predictor":
            raise ParameterError('payload_adaptation needs observer = "predictor"')
        if self.payload_adaptation and self.payload_known:
            raise ParameterError("payload_adaptation and payload_known exclude each other")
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
        if self.prediction not in PREDICTIONS:
            raise ParameterError(
                f"prediction must be one of {PREDICTIONS}, got {self.prediction!r}"
            )
        if self.prediction == "frozen" and self.observer != "predictor":
            raise ParameterError('prediction = "frozen" needs observer = "predictor"')


# --- the registry -------------------------------------------------------------------


class Policy(Protocol):
    """A controller: joint torque commands from observations only (the episode runner's view)."""

    def reset(self, obs: Mapping[str, Any]) -> None:
        """Start an episode at the first observation."""

    def __call__(self, obs: Mapping[str, Any]) -> np.ndarray:
        """Desired joint torques (3,) [N·m] for this observation."""

    @property
    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """The controller's estimate (q̂ [rad], q̂̇ [rad/s]), each (3,), of the last command."""


@dataclass(frozen=True)
class ControllerEntry:
    """A registered controller: what task files, runs, sweeps, tuning and plots need.

    Attributes:
        name: its name in task files (``[controller.<name>]``), on the command line
            and in results.
        gains: its gains class: a frozen dataclass of diagonals (3,) with
            ``paper()`` (the defaults), ``from_mapping`` and ``as_dict``
            (:class:`~hydroarm.observer.GainsMixin`); its fields are the task file's
            keys of ``[controller.<name>]``.
        build: the builder, experiment → policy (it reads the experiment's gains
            for this controller with ``exp.gains[name]``).
        label: the legend label of figures and reports.
        colour: its matplotlib colour in figures and video panes.
        tunable: the gains ``hydroarm tune`` varies (default: every field of
            ``gains``).
    """

    name: str
    gains: type
    build: Callable[[Experiment], Policy]
    label: str
    colour: str
    tunable: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        where = f"controller {self.name!r}{_origin(self.build)}"
        fields = _check_gains_class(self.gains, where)
        if not callable(self.build):
            raise ParameterError(f"{where}: the builder must be callable, got {self.build!r}")
        if not isinstance(self.label, str) or not self.label.strip():
            raise ParameterError(f"{where}: label must be a non-empty string, got {self.label!r}")
        if getattr(self.build, "__module__", None) != __name__:  # the shipped ones: a test
            from matplotlib.colors import is_color_like

            if not is_color_like(self.colour):
                raise ParameterError(
                    f"{where}: colour {self.colour!r} is not a matplotlib colour "
                    "(e.g. 'tab:green', '#2ca02c')"
                )
        if not all(isinstance(g, str) for g in self.tunable):
            raise ParameterError(f"{where}: tunable must name gains, got {self.tunable!r}")
        if not self.tunable:
            object.__setattr__(self, "tunable", fields)
        unknown = [g for g in self.tunable if g not in fields]
        if unknown:
            raise ParameterError(f"{where}: tunable gains {unknown} not in {fields}")


def _origin(obj: object) -> str:
    """`` (plugin FILE)`` for an object defined outside hydroarm, else ``""``."""
    import sys

    module = getattr(obj, "__module__", None) or ""
    if module == "hydroarm" or module.startswith("hydroarm."):
        return ""
    file = getattr(sys.modules.get(module), "__file__", None)
    return f" (plugin {file or module})" if (file or module) else ""


def _check_gains_class(gains: object, where: str) -> tuple[str, ...]:
    """The field names of a gains class, after checking it has what hydroarm uses.

    Raises:
        ParameterError: not a dataclass, no ``paper``/``from_mapping``/``as_dict``, or
            ``paper()`` fails or gives something else than an instance.
    """
    if not (isinstance(gains, type) and dataclasses.is_dataclass(gains)):
        raise ParameterError(f"{where}: gains must be a dataclass (a class), got {gains!r}")
    missing = [
        m for m in ("paper", "from_mapping", "as_dict") if not callable(getattr(gains, m, None))
    ]
    if missing:
        raise ParameterError(
            f"{where}: gains class {gains.__name__} has no {', '.join(missing)} "
            "(derive it from hydroarm.observer.GainsMixin and give it a paper() classmethod)"
        )
    try:
        defaults = gains.paper()
    except Exception as exc:
        raise ParameterError(
            f"{where}: {gains.__name__}.paper() failed: {type(exc).__name__}: {exc}"
        ) from exc
    if not isinstance(defaults, gains):
        raise ParameterError(
            f"{where}: {gains.__name__}.paper() must return a {gains.__name__}, got {defaults!r}"
        )
    return tuple(f.name for f in dataclasses.fields(gains))


def _describe(policy: object) -> str:
    """The controller a policy is, for messages: its registered name and plugin file."""
    cls = type(policy)
    module = cls.__module__
    names = [n for n, e in CONTROLLERS.items() if getattr(e.build, "__module__", None) == module]
    who = f"controller {names[0]!r}" if len(names) == 1 else f"controller {cls.__qualname__}"
    return who + _origin(cls)


class ControllerOutputError(ParameterError):
    """A controller (a plugin's) returned a torque or an estimate of the wrong kind."""


def checked_torque(policy: object, value: object, n: int = 3) -> np.ndarray:
    """A policy's torque command as a float array (n,), or a named error.

    Non-finite values pass: the episode runners call them a divergence.

    Raises:
        ControllerOutputError: None, not numbers, or not of shape (n,); the message
            names the controller and its plugin.
    """
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        array = None
    if value is None or array is None or array.shape != (n,):
        kind = "" if array is None else f" of shape {array.shape}"
        raise ControllerOutputError(
            f"{_describe(policy)} returned {value!r}{kind} as its torque; a controller must "
            f"return a float array of shape ({n},) [N·m]"
        )
    return array


def checked_estimate(policy: object, n: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """A policy's ``estimate`` (q̂, q̂̇) as two float arrays (n,), or a named error.

    Raises:
        ControllerOutputError: not a pair of arrays of shape (n,) (names the plugin).
    """
    value = policy.estimate  # type: ignore[attr-defined]
    try:
        # unpacked first, then each converted: a generator's conversion costs more than
        # both (this runs every control period), and the same values fail
        q_hat, qd_hat = value
        q_hat, qd_hat = np.asarray(q_hat, dtype=float), np.asarray(qd_hat, dtype=float)
        ok = q_hat.shape == qd_hat.shape == (n,)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ControllerOutputError(
            f"{_describe(policy)}: estimate is {value!r}; it must be (q_hat, qd_hat), two "
            f"float arrays of shape ({n},)"
        )
    return q_hat, qd_hat


#: name → entry, in registration order (the order of figures, reports and task files).
CONTROLLERS: Registry[ControllerEntry] = Registry("controller")


def register(
    name: str,
    *,
    gains: type,
    label: str,
    colour: str,
    tunable: tuple[str, ...] = (),
) -> Callable[[Callable[[Experiment], Policy]], Callable[[Experiment], Policy]]:
    """A decorator that registers its function as the builder of controller ``name``.

    Args:
        name: the controller's name (a TOML key: letters, digits, ``_``).
        gains: its gains class (see :class:`ControllerEntry`).
        label: legend label.
        colour: matplotlib colour.
        tunable: the gains the tuner varies (default: all).

    Raises:
        ParameterError: the name is taken or not a plain identifier; the gains class
            lacks ``paper``, ``from_mapping`` or ``as_dict`` (or ``paper()`` fails); the
            label is not a string or the colour not a matplotlib colour. The message
            names the controller and the plugin file.
    """

    def decorator(build: Callable[[Experiment], Policy]) -> Callable[[Experiment], Policy]:
        CONTROLLERS.add(name, ControllerEntry(name, gains, build, label, colour, tuple(tunable)))
        return build

    return decorator


def unregister(name: str) -> None:
    """Remove controller ``name`` from the registry (tests of added controllers)."""
    CONTROLLERS.remove(name)


def get(name: str) -> ControllerEntry:
    """The entry of controller ``name`` (a ParameterError listing the others if none)."""
    return CONTROLLERS.get_entry(name)


def names() -> tuple[str, ...]:
    """The registered controllers' names, in registration order."""
    return CONTROLLERS.names()


#: The paper's two controllers (the names the reproduction report compares).
MRC = "mrc"
PID = "pid"


def controller_model(exp: Experiment) -> AnalyticModel | ArmDynamics:
    """The model a controller carries: the nominal arm in still sea water.

    The controller knows neither the plant's uncertainty, payload nor current; with
    ``payload_known`` it is told the payload mass. The paper's arm: its
    :class:`AnalyticModel`; any other arm: :class:`~hydroarm.arms.dynamics.ArmDynamics`
    of its file.
    """
    env = exp.env
    arm = env.nominal_arm()
    if not env.is_paper_arm:
        model = ArmDynamics(arm, Water())
        if exp.options.payload_known and env.payload > 0:
            model = model.with_payload(env.payload)
        return model
    if exp.options.payload_known and env.payload > 0:
        arm = dataclasses.replace(arm, payload=Payload(env.payload))
    return AnalyticModel(arm, Water())


def observer_options(exp: Experiment, model: AnalyticModel) -> dict[str, Any]:
    """The keyword options of :class:`ObserverController` for the experiment.

    The torque limit, period and observer settings, and with ``observer =
    "predictor"`` the predictor (its gains, drive model and Smith delay), the lag
    inversion and the payload estimator.
    """
    env, opt = exp.env, exp.options
    delay = compensated_delay(exp)
    common: dict[str, Any] = dict(
        # the largest joint torque the driver can command before the motor saturates
        torque_limit=env.command_limit(),
        period=env.control_period,
        substeps=opt.substeps,
        structure=opt.structure,
        observer_init=opt.observer_init,
        observer_integrator=opt.observer_integrator,
        native=opt.native,
        actuator_lag=env.actuator.time_constant if opt.model_actuator_lag else 0.0,
        measurement_delay=delay,
    )
    if opt.observer == "predictor":
        common["predictor"] = PredictorObserver(
            model,
            predictor_gains(exp),
            DriveModel.of(
                env.actuator,
                model_lag=opt.model_actuator_lag,
                limit=None if env.is_paper_arm else env.command_limit(),
            ),
            substeps=opt.substeps,
            measurement_delay=delay,
            integrator=opt.observer_integrator,
            prediction=opt.prediction,
        )
        common["invert_lag"] = opt.invert_actuator_lag
        common["predict_law"] = opt.predict_law
        if opt.command_filter > 0:
            common["command_filter"] = CommandFilter(
                opt.command_filter, env.control_period, opt.command_filter_order
            )
        if opt.payload_adaptation:
            common["payload"] = PayloadEstimator(
                model.arm,
                PayloadAdaptation(time_constant=opt.payload_time_constant),
                period=env.control_period,
            )
    return common


def compensated_delay(exp: Experiment) -> int:
    """The sensor latency [samples] the experiment's observer compensates (0: none).

    The sensor's latency (``[sensor] response_time`` over its period, the "delay"
    model) with ``compensate_sensor_delay``, else 0.
    """
    env, opt = exp.env, exp.options
    if opt.compensate_sensor_delay and env.sensor.response_model == "delay":
        return env.sensor.delay_samples
    return 0


def predictor_gains(exp: Experiment) -> SampledGains:
    """The predictor observer's correction gains for the experiment's options.

    Raises:
        ParameterError: ``observer_gains = "kalman"`` with ``[sensor] noise_std`` = 0.
    """
    env, opt = exp.env, exp.options
    if opt.observer_gains == "table2":
        model = controller_model(dataclasses.replace(exp, options=ControllerOptions()))
        q0 = trajectories.initial_joints(
            env.nominal_arm(), env.path(), (0.0, 0.0, 0.0), elbow=env.elbow
        )
        return table2_gains(
            env.control_period,
            exp.observer,
            model.mass_matrix(q0),
            disturbance=opt.disturbance_estimate,
        )
    if opt.observer_gains == "kalman":
        if env.sensor.noise_std <= 0.0:
            raise ParameterError(
                '[sensor] noise_std must be > 0 rad with [controller] observer_gains = "kalman" '
                f"(the filter's measurement noise), got {env.sensor.noise_std!r}"
            )
        return kalman_gains(
            env.control_period,
            env.sensor.noise_std,
            opt.kalman_disturbance_noise,
            opt.kalman_velocity_noise,
            disturbance=opt.disturbance_estimate,
            n=env.n,
        )
    return bandwidth_gains(
        env.control_period, opt.observer_bandwidth, disturbance=opt.disturbance_estimate, n=env.n
    )


@register(MRC, gains=MRCGains, label="MRC (proposed)", colour="tab:blue")
def build_mrc(exp: Experiment) -> MRCController:
    """The MRC (3.2) with the experiment's gains, observer and options."""
    model = controller_model(exp)
    return MRCController(model, exp.gains[MRC], exp.observer, **observer_options(exp, model))


@register(PID, gains=PIDGains, label="PID", colour="tab:red", tunable=("K_P", "K_I", "K_D"))
def build_pid(exp: Experiment) -> PIDController:
    """The PID (4.1) with the experiment's gains, observer and options."""
    model = controller_model(exp)
    return PIDController(
        exp.gains[PID],
        exp.observer,
        model,
        anti_windup=exp.options.pid_anti_windup,
        **observer_options(exp, model),
    )
