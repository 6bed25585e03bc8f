"""The working design's controller period in C (``native/controller.c``), bound here.

At 100 Hz with a plant step of 1 ms (the Reach-Alpha-class arm's tasks) a control period
has ten cheap plant steps and, in Python, about a hundred small numpy operations of the
controller: the Python alone cost more than the plant (docs/performance.md). The C
period does the same operations in the same order on the same MuJoCo model and data:
the predictor observer's correction and prediction
(:class:`~hydroarm.observer.PredictorObserver`, both predictions, "rk4" and
"frozen"), the payload estimate (:mod:`hydroarm.adaptation`), the MRC law (3.2) one
period ahead or the PID (4.1), and the lag-inverting drive
(:class:`~hydroarm.drive.DriveModel`). Its small linear systems are solved by
Gaussian elimination where numpy calls LAPACK, so the two agree to rounding, not bit
for bit (the tests hold whole episodes equal within 1e-9 rad).

What it covers (:func:`unsupported` names the first thing that is not): the
predictor observer on the controller's MuJoCo model (``observer_integrator =
"mujoco"``) of an MJCF arm (:class:`~hydroarm.arms.dynamics.ArmDynamics`, not the
paper arm's analytic model, whose payload regressor is its closed-form Jacobian), no
command filter, at most :data:`MAX_JOINTS` joints and a compensated latency below
:data:`MAX_DELAY` samples. :class:`hydroarm.controllers.ObserverController` uses it
where it applies and ``[controller] native`` is true (the default), else runs its
Python; without the native library (no compiler, ``HYDROARM_NATIVE=0``) it runs its
Python too.

The C context holds the state between samples; :meth:`NativePeriod.load` and
:meth:`NativePeriod.state` move it from and to the Python objects.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from typing import Literal

import mujoco
import numpy as np

from hydroarm import native
from hydroarm._checks import NonFiniteError
from hydroarm.adaptation import PayloadEstimator
from hydroarm.arms.dynamics import ArmDynamics
from hydroarm.arms.model import ArmModel
from hydroarm.observer import ModelIntegrator, PredictorObserver, PredictorState

#: HX_NMAX and HX_QMAX of controller.c
MAX_JOINTS = 16
MAX_DELAY = 8

_OK, _DIVERGED, _SINGULAR, _BADINPUT = 0, 1, 2, 3

_D = ctypes.c_double
_INTS = (
    "n",
    "delay",
    "substeps",
    "frozen",
    "pid",
    "invert_lag",
    "predict_law",
    "adapt",
    "anti_windup",
    "estimates_d",
    "payload_body",
    "tool_site",
    "site_body",
    "npending",
    "has_next",
    "samples",
)
_SCALARS = (
    "T",
    "lag",
    "gain",
    "alpha",
    "s_q",
    "s_v",
    "adapt_gain",
    "max_mass",
    "gravity",
    "radius",
    "mass",
)
_ARRAYS = (
    ("kp", MAX_JOINTS),
    ("kd", MAX_JOINTS),
    ("ki", MAX_JOINTS),
    ("lq", MAX_JOINTS),
    ("lv", MAX_JOINTS),
    ("la", MAX_JOINTS),
    ("limit", MAX_JOINTS),
    ("torque_limit", MAX_JOINTS),
    ("base", 3 * MAX_JOINTS),
    ("next_base", 3 * MAX_JOINTS),
    ("now", 3 * MAX_JOINTS),
    ("pending", MAX_DELAY * MAX_JOINTS),
    ("dhat", MAX_JOINTS),
    ("err", MAX_JOINTS),
    ("integral", MAX_JOINTS),
    ("saturated", MAX_JOINTS),
    ("estimate", 2 * MAX_JOINTS),
)
_POINTERS = ("m", "dstep", "dterms", "km", "kdata")


class Context(ctypes.Structure):
    """controller.c's ``hx_ctl``, field by field (its comments give the units)."""

    _fields_ = (
        [(name, ctypes.c_int) for name in _INTS]
        + [(name, _D) for name in _SCALARS]
        + [(name, _D * size) for name, size in _ARRAYS]
        + [(name, ctypes.c_void_p) for name in _POINTERS]
    )


@dataclass(frozen=True)
class LawSettings:
    """The law's part of a controller period, as the Python controller holds it.

    Attributes:
        law: "mrc" (3.2) or "pid" (4.1).
        period: control period T [s].
        K_P: (n,) [1/s²] (MRC) or [N·m/rad] (PID).
        K_D: (n,) [1/s] (MRC) or [N·m·s/rad] (PID).
        K_I: (n,) [N·m/(rad·s)] (PID; zeros for the MRC).
        torque_limit: the joint-side torque limit (n,) [N·m].
        invert_lag: the drive inverts its lag over one period.
        predict_law: (MRC) the law on the state one period ahead.
        anti_windup: (PID) conditional integration.
    """

    law: Literal["mrc", "pid"]
    period: float
    K_P: np.ndarray
    K_D: np.ndarray
    K_I: np.ndarray
    torque_limit: np.ndarray
    invert_lag: bool
    predict_law: bool
    anti_windup: bool


def unsupported(
    predictor: PredictorObserver | None,
    model: object,
    *,
    command_filter: object = None,
    arm: object = None,
) -> str | None:
    """Why the native period cannot run this controller, or None if it can.

    Args:
        predictor: the controller's predictor observer (None: the PD observer's).
        model: the model it carries.
        command_filter: its command filter, if any.
        arm: the nominal arm (the payload regressor's kinematics), if it estimates one.
    """
    if predictor is None:
        return "it runs the paper's PD observer (the native period is the predictor's)"
    if command_filter is not None:
        return "it has a command filter"
    if not isinstance(model, ArmDynamics):
        return "its model is the paper arm's analytic model"
    integrator = predictor.model_integrator
    if not isinstance(integrator, ModelIntegrator) or integrator.mujoco is None:
        return 'its model is not evaluated on MuJoCo (observer_integrator = "mujoco")'
    if predictor.n > MAX_JOINTS:
        return f"it has {predictor.n} joints, more than {MAX_JOINTS}"
    if predictor.measurement_delay >= MAX_DELAY:
        return f"it compensates {predictor.measurement_delay} samples, {MAX_DELAY} or more"
    if integrator.mujoco[0].nv != predictor.n:
        return "its model has degrees of freedom besides the joints"
    if isinstance(arm, ArmModel) and arm.model.nv != predictor.n:
        return "its arm's file has degrees of freedom besides the chain's joints"
    return None


class NativePeriod:
    """One controller's period in C: its context, loaded from and stored to Python.

    Args:
        settings: the law's settings.
        predictor: the controller's predictor observer (its model on MuJoCo).
        payload: its payload estimator, or None.
        arm: the nominal arm (the payload regressor's kinematics), with ``payload``.
        library: the loaded native library (:func:`hydroarm.native.load`).

    Raises:
        ValueError: the library's context is not this binding's (a stale build).
    """

    def __init__(
        self,
        settings: LawSettings,
        predictor: PredictorObserver,
        payload: PayloadEstimator | None,
        arm: ArmModel | None,
        library: ctypes.CDLL,
    ) -> None:
        if library.hydroarm_ctl_size() != ctypes.sizeof(Context):
            raise ValueError(
                f"native controller context is {library.hydroarm_ctl_size()} bytes, "
                f"the binding's {ctypes.sizeof(Context)}: rebuild (python -m hydroarm.native)"
            )
        self._step = library.hydroarm_ctl_step
        self.n = n = predictor.n
        self.predictor = predictor
        self.payload = payload
        c = self.context = Context()
        drive = predictor.drive
        s_q, s_v = predictor.command_sensitivity
        c.n, c.delay = n, predictor.measurement_delay
        c.substeps, c.frozen = predictor.substeps, int(predictor.prediction == "frozen")
        c.pid = int(settings.law == "pid")
        c.invert_lag, c.predict_law = int(settings.invert_lag), int(settings.predict_law)
        c.anti_windup = int(settings.anti_windup)
        l_q, l_v, l_a = predictor.gain_vectors
        c.estimates_d = int(bool(np.any(l_a)))
        c.T, c.lag, c.gain, c.alpha = settings.period, drive.lag, drive.gain, drive.alpha
        c.s_q, c.s_v = s_q, s_v
        limit = np.minimum(settings.torque_limit, drive.limits) * np.ones(n)
        for name, values in (
            ("kp", settings.K_P),
            ("kd", settings.K_D),
            ("ki", settings.K_I),
            ("lq", l_q),
            ("lv", l_v),
            ("la", l_a),
            ("limit", limit),
            ("torque_limit", settings.torque_limit),
        ):
            self._view(name, n)[:] = values
        integrator = predictor.model_integrator
        assert isinstance(integrator, ModelIntegrator) and integrator.mujoco is not None
        #: the integrator whose model and data the context points to
        self.integrator = integrator
        self._models = integrator.mujoco  # kept alive with the context's pointers
        m, d_step, d_terms = self._models
        c.m, c.dstep, c.dterms = m._address, d_step._address, d_terms._address
        c.payload_body = integrator.payload_body
        c.adapt = int(payload is not None)
        if payload is not None:
            if arm is None or c.payload_body < 0:
                raise ValueError("the payload estimate needs the arm and a payload body")
            self._arm_data = (arm.model, mujoco.MjData(arm.model))
            c.km, c.kdata = arm.model._address, self._arm_data[1]._address
            c.tool_site = arm.tool_site_id
            c.site_body = int(arm.model.site_bodyid[arm.tool_site_id])
            c.adapt_gain, c.max_mass = payload.gain, payload.settings.max_mass
            c.gravity = payload.gravity
            # the payload body's sphere (ArmDynamics.with_payload: the unit payload's radius)
            unit = predictor.model.with_payload(1.0).payload
            assert unit is not None
            c.radius = unit.radius
        self._inputs = np.zeros(4 * n)
        self._command = np.zeros(n)
        self._inputs_ptr = self._inputs.ctypes.data
        self._command_ptr = self._command.ctypes.data
        self._ctx_ptr = ctypes.addressof(c)
        self._estimate = self._view("estimate", 2 * n)
        self._saturated = self._view("saturated", n)
        self._integral = self._view("integral", n)
        self._dhat = self._view("dhat", n)
        self._now = self._view("now", 3 * n)

    def _view(self, name: str, size: int) -> np.ndarray:
        """A numpy view of the context's array ``name``, its first ``size`` entries."""
        return np.ctypeslib.as_array(getattr(self.context, name))[:size]

    def load(self, state: PredictorState, *, mass: float, integral: np.ndarray) -> None:
        """Take the Python objects' state: the predictor's, the payload mass, the integral."""
        n, c = self.n, self.context
        self._view("base", 3 * n)[:] = np.concatenate(state.base)
        if state.next_base is not None:
            self._view("next_base", 3 * n)[:] = np.concatenate(state.next_base)
        c.has_next = int(state.next_base is not None)
        pending = self._view("pending", MAX_DELAY * n)
        for k, command in enumerate(state.pending):
            pending[k * n : (k + 1) * n] = command
        c.npending = len(state.pending)
        self._now[:] = np.concatenate(state.now)
        self._estimate[:] = self._now[: 2 * n]
        self._dhat[:] = state.disturbance
        self._view("err", n)[:] = state.error
        c.samples = state.samples
        c.mass = float(mass)
        self._integral[:] = integral
        self._saturated[:] = 0.0

    def state(self) -> PredictorState:
        """The predictor's state now, as :meth:`PredictorObserver.snapshot` gives it."""
        n, c = self.n, self.context

        def split(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            return x[:n].copy(), x[n : 2 * n].copy(), x[2 * n : 3 * n].copy()

        pending = self._view("pending", MAX_DELAY * n)
        return PredictorState(
            base=split(self._view("base", 3 * n)),
            next_base=split(self._view("next_base", 3 * n)) if c.has_next else None,
            pending=tuple(pending[k * n : (k + 1) * n].copy() for k in range(c.npending)),
            now=split(self._now),
            disturbance=self._dhat.copy(),
            error=self._view("err", n).copy(),
            samples=int(c.samples),
        )

    @property
    def mass(self) -> float:
        """The payload estimate now [kg]."""
        return float(self.context.mass)

    @property
    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """(q̂ [rad], q̂̇ [rad/s]) the last command used, copies."""
        n = self.n
        return self._estimate[:n].copy(), self._estimate[n:].copy()

    @property
    def saturated(self) -> np.ndarray:
        """Which joints' last command was clipped (n,) bool."""
        return self._saturated != 0.0

    @property
    def integral(self) -> np.ndarray:
        """The PID's ∫q̃ dt (n,) [rad·s], a copy."""
        return self._integral.copy()

    def step(
        self, q_meas: np.ndarray, q_ref: np.ndarray, qd_ref: np.ndarray, qdd_ref: np.ndarray
    ) -> np.ndarray:
        """One period: the clipped command (n,) [N·m] for this reading and reference.

        Raises:
            NonFiniteError: the controller's model diverged.
            numpy.linalg.LinAlgError: a singular inertia.
            ValueError: a non-finite input (the caller checks its inputs first to
                name it; this is the last guard).
        """
        n, inputs = self.n, self._inputs
        inputs[:n] = q_meas
        inputs[n : 2 * n] = q_ref
        inputs[2 * n : 3 * n] = qd_ref
        inputs[3 * n :] = qdd_ref
        rc = self._step(self._ctx_ptr, self._inputs_ptr, self._command_ptr)
        if rc != _OK:
            if rc == _DIVERGED:
                raise NonFiniteError(
                    "the controller's model diverged (native period: its state became "
                    "non-finite or MuJoCo found it unstable)"
                )
            if rc == _SINGULAR:
                raise np.linalg.LinAlgError("Singular matrix (native controller period)")
            raise ValueError("non-finite reading or reference (native controller period)")
        return self._command.copy()


def library() -> ctypes.CDLL | None:
    """The native library, or None (:func:`hydroarm.native.load`: it warns once why)."""
    return native.load()
