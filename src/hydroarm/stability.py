"""Linear stability of the observers and of the sampled closed loop.

Everything here is a *linear, discrete-time* analysis at the control period T
(the paper's 0.1 s): spectral radii ρ of one-period transition matrices (ρ < 1:
asymptotically stable), classical loop margins and robustness bounds found by
bisection on ρ. Units are SI: q [rad], q̇ [rad/s], torques and commands [N·m]
(joint side), T and time constants [s], masses [kg], inertias [kg·m²].

Three objects are analysed.

* **The old PD observer** (:class:`hydroarm.observer.PDObserver`, Luenberger
  structure, exact model): the error e = q − q̂ between samples obeys ë = −M⁻¹ c_k
  under the held correction c_k = L ε_k + L_D (ε_k − ε_{k−1})/T, ε_k the error the
  observer sees at sample k (:func:`pd_observer_matrix`). The inertia M(q) couples
  the joints, so its ρ depends on the configuration (:func:`along_trajectory`).
* **The working design's predictor observer**
  (:class:`hydroarm.observer.PredictorObserver`): per joint the prior error evolves
  by Φ (I − l H) (:func:`hydroarm.observer.sampled_transition`), independent of the
  configuration by construction (the disturbance gain is scaled by M(q̂) in the
  code, so the per-joint error model carries no inertia).
* **The full closed loop** (:func:`closed_loop_matrix`): plant (inertia, restoring
  stiffness, linear damping, first-order actuator lag), sensor latency, sampling,
  the predictor observer with its Smith prediction through the pending commands and
  its drive model, the MRC law cancelling d̂, and the drive's lag inversion,
  linearised at a configuration q0 about the static equilibrium in which the
  actuators hold the restoring torque (gravity minus buoyancy).

The closed loop's state just before the controller's call at t_k, in this order, for
an arm of m joints (m = 3 for the paper's):

* plant (δq, δq̇, δτ_a) at t_k (3m);
* the sensor's delay line δq(t_{k−1}), …, δq(t_{k−n_s}) (m n_s), n_s the true
  latency in samples; the reading is y_k = δq(t_{k−n_s});
* the observer's base (q̂_b, q̂̇_b, τ̂_a,b), referring to t_{k−n}, n the latency the
  controller compensates (3m);
* the disturbance estimate d̂ (m, held at 0 when the gains have l_a = 0);
* the pending commands c_{k−n}, …, c_{k−1} (m n);
* the actuators' dead-time queue c_{k−n_d}, …, c_{k−1} (m n_d, none without a dead
  time n_d [periods]): the plant's input is c_{k−n_d};
* the command filter's stages y_{k−1} (m·o, none without ``[controller]
  command_filter``, o its order): the law's command c passes through o stages
  y = a y_{k−1} + (1 − a) x, a = exp(−2π f_c T), and the last stage's output is the
  command c_k sent (to the plant, the pending list, the dead-time queue), as in
  :class:`hydroarm.drive.CommandFilter`.

Any arm: the closed-loop functions (:func:`closed_loop_matrix`, :func:`loop_margins`,
the ``largest_*``/``smallest_lag``/:func:`inertia_range` bounds, :func:`current_radius`,
:func:`plant_inertia_ratio`) take ``arm=`` an :class:`~hydroarm.arms.ArmModel` (its
:class:`~hydroarm.arms.dynamics.ArmDynamics` is linearised), ``q0`` (default its
``home`` keyframe) and ``settings`` of its n gains (required for n ≠ 3:
:meth:`LoopSettings.from_experiment` of its task file); a vector of another length
is refused, naming it. Paper-only, and refusing another arm: the paper's line and
circle through the closed-form inverse kinematics (:func:`trajectory_joints`,
:func:`along_trajectory`, :func:`line_start`), :func:`design_radii` and the report
(:func:`summary`, :func:`report_rows`). :func:`design_gains` designs any arm's gains.

One period, exactly as the code does it: ν = y_k − q̂_b; q̂_b += l_q ν, q̂̇_b += l_v ν,
d̂ += M_c (l_a ∘ ν); predict from the base through the pending commands with the
controller's linear model M_c q̂̈ = τ̂_a + d̂ − K_c q̂ − D_c q̂̇, τ̂̇_a = (k c − τ̂_a)/τ_c
(ZOH-exact over each period) to (q̂, q̂̇, τ̂_a) at t_k; τ = M_c(−K_P q̂ − K_D q̂̇) +
K_c q̂ + D_c q̂̇ − d̂; c_k = (τ − α τ̂_a)/(k(1 − α)) with the lag inversion (α =
exp(−T/τ_c)), else τ/k; the plant advances one period under c_k (ZOH; c_{k−n_d} with a
dead time), the base under c_{k−n}, the lists shift. Torque limits are not modelled
(small deviations), and payload adaptation is frozen (the controller's model keeps its
payload). :meth:`LoopSettings.from_experiment` reads all these parameters from a task
file.

Why the linearisation at the real equilibrium is also that of the code's start:
all configuration-dependent factors (M(q̂) in the law and in d̂'s update, M(q̂)⁻¹ in
the model) multiply quantities that vanish at the equilibrium (q̃, q̈, ν), so only
M_c = M(q0), K_c = ∂g/∂q and D_c = ∂b/∂q̇ survive, whichever way the equilibrium
torque is split between τ̂_a and d̂.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import control
import numpy as np
import scipy.linalg

from hydroarm import kinematics, trajectories
from hydroarm.actuators import ActuatorParams
from hydroarm.arms import ArmModel, with_payload
from hydroarm.arms.dynamics import ArmDynamics
from hydroarm.controllers import (
    ControllerOptions,
    MRCGains,
    PIDGains,
    compensated_delay,
    controller_model,
    predictor_gains,
)
from hydroarm.drive import DriveModel, command_sensitivity, filter_pole
from hydroarm.dynamics import AnalyticModel
from hydroarm.observer import (
    ObserverGains,
    SampledGains,
    bandwidth_gains,
    sampled_transition,
    table2_gains,
)
from hydroarm.params import GRAVITY, ArmParams, ParameterError, Payload, Water
from hydroarm.sensors import SensorParams

if TYPE_CHECKING:  # the settings are read from an experiment; config imports this layer
    from hydroarm.config import Experiment

TrajectoryKind = Literal["line", "circle"]

#: an arm of the closed-loop analysis: the paper's (its :class:`AnalyticModel`) or any
#: MJCF arm (its :class:`~hydroarm.arms.dynamics.ArmDynamics`)
Arm = ArmParams | ArmModel


# --- small linear-algebra helpers ------------------------------------------------------


def spectral_radius(matrix: np.ndarray) -> float:
    """The largest |λ| over the eigenvalues of a square matrix (0 for an empty one)."""
    matrix = np.asarray(matrix, dtype=float)
    if matrix.size == 0:
        return 0.0
    return float(np.max(np.abs(np.linalg.eigvals(matrix))))


def zoh(a: np.ndarray, b: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation (A_d, B_d) of ẋ = A x + B u over ``period`` [s].

    The matrix exponential of the block matrix [[A, B], [0, 0]]·T, as python-control's
    ``c2d(method="zoh")`` computes it (through scipy's ``cont2discrete``; the results
    are bit-identical, a test holds them equal), without building the systems (the
    gain design calls this hundreds of times).
    """
    n, m = b.shape
    block = np.vstack([np.hstack([a, b]), np.zeros((m, n + m))])
    top = scipy.linalg.expm(period * block)[:n]
    return top[:, :n], top[:, n:]


# --- linearisation of a model at rest ----------------------------------------------------


@dataclass(frozen=True)
class Linearisation:
    """A model's joint-space linearisation at a configuration, at rest.

    M δq̈ + K δq + D δq̇ = δτ about (q0, q̇ = 0) with the holding torque g(q0).

    Attributes:
        mass: M(q0) (n, n) [kg·m²], rigid plus added mass.
        stiffness: K = ∂g/∂q at q0 (n, n) [N·m/rad], g the weight and buoyancy.
        damping: D = ∂b/∂q̇ at (q0, 0) (n, n) [N·m·s/rad], b = C q̇ + D q̇ + g
            (the quadratic drag has no slope at rest; the linear skin friction stays).
    """

    mass: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray

    @classmethod
    def of(
        cls, model: AnalyticModel | ArmDynamics, q0: np.ndarray, *, step: float = 1e-6
    ) -> Linearisation:
        """Linearise ``model`` at q0 (n,) [rad] by central differences of step [rad, rad/s]."""
        q0 = np.asarray(q0, dtype=float)
        n = model.n
        eye = np.eye(n)
        stiff = np.column_stack(
            [
                (model.restoring(q0 + step * eye[j]) - model.restoring(q0 - step * eye[j]))
                / (2 * step)
                for j in range(n)
            ]
        )
        damp = np.column_stack(
            [
                (model.bias(q0, step * eye[j]) - model.bias(q0, -step * eye[j])) / (2 * step)
                for j in range(n)
            ]
        )
        return cls(model.mass_matrix(q0), stiff, damp)

    @classmethod
    def diagonal(
        cls, mass: Sequence[float], stiffness: float | Sequence[float] = 0.0
    ) -> Linearisation:
        """Decoupled joints: diagonal M [kg·m²] and K [N·m/rad] (one value or n), no damping."""
        n = len(mass)
        stiffness = np.broadcast_to(np.asarray(stiffness, float), (n,))
        return cls(np.diag(np.asarray(mass, float)), np.diag(stiffness), np.zeros((n, n)))


def lagged_model(
    lin: Linearisation, lag: float, gain: float, period: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One-period map of the state (δq, δq̇, δτ_a) under held command c and torque d.

    Continuous: M δq̈ = δτ_a + d − K δq − D δq̇, δτ̇_a = (k c − δτ_a)/τ; with τ = 0 the
    joint torque is k c at once (and δτ_a at the period's end is k c).

    Returns:
        (A (3n, 3n), B_c (3n, n), B_d (3n, n)), ZOH-exact over ``period``, n joints.
    """
    minv = np.linalg.inv(lin.mass)
    n = lin.mass.shape[0]
    z, eye = np.zeros((n, n)), np.eye(n)
    if lag > 0.0:
        a = np.block(
            [
                [z, eye, z],
                [-minv @ lin.stiffness, -minv @ lin.damping, minv],
                [z, z, -eye / lag],
            ]
        )
        b = np.block([[z, z], [z, minv], [gain / lag * eye, z]])
        ad, bd = zoh(a, b, period)
        return ad, bd[:, :n], bd[:, n:]
    a = np.block([[z, eye], [-minv @ lin.stiffness, -minv @ lin.damping]])
    b = np.vstack([z, minv])
    ad2, bd2 = zoh(a, b, period)
    ad = np.zeros((3 * n, 3 * n))
    ad[: 2 * n, : 2 * n] = ad2
    b_c = np.vstack([gain * bd2, gain * eye])
    b_d = np.vstack([bd2, z])
    return ad, b_c, b_d


def frozen_model(
    lin: Linearisation, lag: float, gain: float, period: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`lagged_model`'s map as the "frozen" prediction computes it.

    :meth:`hydroarm.observer.PredictorObserver.frozen_step` holds M and b at the
    period's start; linearised, b = K δq + D δq̇ is held at its start value, and the
    lag's torque is integrated exactly: with a = M⁻¹(kc + d − K δq − D δq̇) and
    g = M⁻¹(δτ_a − kc),

        δq̇⁺ = δq̇ + T a + (T − s_v) g,  δq⁺ = δq + T δq̇ + T²/2 a + (T²/2 − s_q) g,
        δτ_a⁺ = kc + α(δτ_a − kc),

    s_v = T − τ(1 − α), s_q = T²/2 − τT + τ²(1 − α), α = e^(−T/τ) (the lag's share
    vanishes with τ = 0). It differs from the exact map where the restoring
    stiffness and the damping act within a period (terms in T²M⁻¹K, T M⁻¹D).

    Returns:
        (A (3n, 3n), B_c (3n, n), B_d (3n, n)) of the state (δq, δq̇, δτ_a), n joints.
    """
    minv = np.linalg.inv(lin.mass)
    n = lin.mass.shape[0]
    T = float(period)
    z, eye = np.zeros((n, n)), np.eye(n)
    alpha, s_q, s_v = command_sensitivity(T, lag)
    half = 0.5 * T * T
    # rows of δq⁺ and δq̇⁺ per unit of a (the held acceleration) and of g (the lag's)
    a_of_state = np.hstack([-minv @ lin.stiffness, -minv @ lin.damping, z])
    g_of_state = np.hstack([z, z, minv])
    pos = np.hstack([eye, T * eye, z]) + half * a_of_state + (half - s_q) * g_of_state
    vel = np.hstack([z, eye, z]) + T * a_of_state + (T - s_v) * g_of_state
    tau = np.hstack([z, z, alpha * eye])
    A = np.vstack([pos, vel, tau])
    # the command: a gains M⁻¹k, g loses M⁻¹k; the torque tends to k
    b_pos = gain * (half - (half - s_q)) * minv
    b_vel = gain * (T - (T - s_v)) * minv
    B_c = np.vstack([b_pos, b_vel, gain * (1.0 - alpha) * eye])
    B_d = np.vstack([half * minv, T * minv, z])
    return A, B_c, B_d


# --- the old PD observer -----------------------------------------------------------------


def pd_observer_matrix(
    mass: np.ndarray,
    gains: ObserverGains,
    *,
    period: float = ActuatorParams.control_period,
    measurement_delay: int = SensorParams().delay_samples,
    compensate_delay: bool = True,
) -> np.ndarray:
    """One-period transition of the old PD observer's linearised error dynamics.

    State x_k = (e_k, ė_k, e_{k−1}, …, e_{k−n}, ε_{k−1}), e = q − q̂ [rad, rad/s],
    each block (m,), m the joints of ``mass``. Between samples the correction
    c_k = L ε_k + L_D (ε_k − ε_{k−1})/T [N·m] is held and ë = −M⁻¹ c_k (exact model:
    the torque and the model terms cancel; the first-order differences of restoring
    and damping between q and q̂ are neglected), exactly integrated:
    e⁺ = e + T ė − T²/2 M⁻¹ c, ė⁺ = ė − T M⁻¹ c.

    With ``compensate_delay`` (the observer's ``measurement_delay`` = n) the reading
    q(t_{k−n}) is compared with q̂(t_{k−n}): ε_k = e_{k−n}. Without it the reading is
    compared with q̂(t_k): ε_k = e_k − (q(t_k) − q(t_{k−n})); the plant's own motion
    over the latency is an *exogenous* input to the error system (it biases q̂ by
    about n T q̇ but moves no eigenvalue), so the homogeneous dynamics are those of
    ε_k = e_k, i.e. the radius is that of n = 0 (the system analysed with the plant
    at rest).

    Args:
        mass: M(q) (m, m) [kg·m²] at the configuration analysed.
        gains: Table 2's L [N·m/rad], L_D [N·m·s/rad], m values each.
        period: sample period T [s].
        measurement_delay: sensor latency n [samples], ≥ 0.
        compensate_delay: compare each reading with the estimate n samples back.

    Returns:
        The transition matrix (m(n + 3), m(n + 3)).

    Raises:
        ParameterError: a bad ``measurement_delay``, or gains of another length than
            the joints of ``mass``.
    """
    if int(measurement_delay) != measurement_delay or measurement_delay < 0:
        raise ParameterError(f"measurement_delay must be an integer >= 0, got {measurement_delay}")
    n = int(measurement_delay)
    T = float(period)
    minv = np.linalg.inv(np.asarray(mass, dtype=float))
    m = minv.shape[0]
    _check_joints(m, L=gains.L, L_D=gains.L_D)
    L, LD = np.diag(gains.L), np.diag(gains.L_D)
    size = m * (n + 3)
    eye = np.eye(m)

    def blk(i: int) -> slice:
        return slice(m * i, m * i + m)

    # block indices: 0 e_k, 1 ė_k, 2..n+1 e_{k−1}..e_{k−n}, n+2 ε_{k−1}
    seen = 2 + n - 1 if (compensate_delay and n > 0) else 0  # block of ε_k
    eps_prev = n + 2
    eps = np.zeros((m, size))
    eps[:, blk(seen)] = eye
    prev = np.zeros((m, size))
    prev[:, blk(eps_prev)] = eye
    corr = (L + LD / T) @ eps - (LD / T) @ prev  # c_k as a row block
    A = np.zeros((size, size))
    A[blk(0), blk(0)] = eye
    A[blk(0), blk(1)] = T * eye
    A[blk(0)] -= 0.5 * T * T * minv @ corr
    A[blk(1), blk(1)] = eye
    A[blk(1)] -= T * minv @ corr
    if n > 0:
        A[blk(2), blk(0)] = eye  # e_k becomes e_{(k+1)−1}
        for i in range(3, n + 2):
            A[blk(i), blk(i - 1)] = eye
    A[blk(eps_prev)] = eps
    return A


def pd_observer_radius(
    model: AnalyticModel | ArmDynamics,
    gains: ObserverGains,
    q: np.ndarray,
    *,
    period: float = ActuatorParams.control_period,
    measurement_delay: int = SensorParams().delay_samples,
    compensate_delay: bool = True,
) -> float:
    """Spectral radius of the old PD observer's error dynamics at configuration q.

    See :func:`pd_observer_matrix` (which this evaluates with M = M(q) of ``model``).

    Args:
        model: the observer's (exact) model (the paper's or any arm's).
        gains: L, L_D of the PD observer.
        q: joint configuration (n,) [rad].
        period: sample period T [s].
        measurement_delay: sensor latency n [samples].
        compensate_delay: compare each reading with the estimate n samples back.
    """
    A = pd_observer_matrix(
        model.mass_matrix(q),
        gains,
        period=period,
        measurement_delay=measurement_delay,
        compensate_delay=compensate_delay,
    )
    return spectral_radius(A)


# --- the predictor observer ------------------------------------------------------------


def predictor_radius(
    gains: SampledGains,
    period: float = ActuatorParams.control_period,
    *,
    disturbance: bool = True,
) -> float:
    """The largest over the joints of ρ(Φ (I − l H)), the predictor observer's prior error map.

    The radius does not depend on the configuration, the inertia, the latency (the
    correction acts at the instant the reading refers to) or the drive: the error
    model is the per-joint triple integrator of
    :func:`hydroarm.observer.sampled_transition`.

    Args:
        gains: the sampled correction gains.
        period: sample period T [s].
        disturbance: include the disturbance state (gain l_a).
    """
    phi, H = sampled_transition(period, disturbance=disturbance)
    size = phi.shape[0]
    radius = 0.0
    for j in range(len(gains.l_q)):
        l_vec = np.array([gains.l_q[j], gains.l_v[j], gains.l_a[j]])[:size, None]
        radius = max(radius, spectral_radius(phi @ (np.eye(size) - l_vec @ H)))
    return radius


# --- along a trajectory -------------------------------------------------------------------


def trajectory_joints(
    kind: TrajectoryKind, *, n: int = 50, arm: ArmParams | None = None, elbow: str = "up"
) -> tuple[np.ndarray, np.ndarray]:
    """Joint path (t [s] (n,), q [rad] (n, 3)) of the paper's line or circle at n instants.

    Paper-only: the paper's trajectories by the closed-form inverse kinematics of an
    :class:`~hydroarm.params.ArmParams` (3 joints). Any arm's joint path is its task
    file's reference (:class:`hydroarm.trajectories.ArmReference`).

    Raises:
        ParameterError: an arm that is not an ``ArmParams``, or an unknown ``kind``.
    """
    _paper_only("trajectory_joints", arm)
    arm = ArmParams.paper() if arm is None else arm
    if kind == "line":
        traj: trajectories.Trajectory = trajectories.Line.paper()
    elif kind == "circle":
        traj = trajectories.Circle.paper()
    else:
        raise ParameterError(f"kind must be 'line' or 'circle', got {kind!r}")
    times = np.linspace(0.0, traj.duration, int(n))
    qs = np.array([kinematics.inverse(arm, traj.sample(t)[0], elbow=elbow) for t in times])
    return times, qs


def along_trajectory(
    kind: TrajectoryKind,
    fn: Callable[[np.ndarray], float],
    *,
    n: int = 50,
    arm: ArmParams | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Evaluate fn(q) at n points of the trajectory's joint path.

    Use it with the PD observer's radius (configuration-dependent through M(q)),
    e.g. ``along_trajectory("line", lambda q: pd_observer_radius(model, gains, q))``;
    the predictor's radius is configuration-independent by construction, so
    ``lambda q: predictor_radius(g)`` gives the same value at every point (for a
    table).

    Args:
        kind: "line" or "circle" (the paper's, :meth:`Line.paper`, :meth:`Circle.paper`).
        fn: the quantity at a configuration q (3,) [rad].
        n: number of points, evenly spaced in time over the trajectory.
        arm: the arm for the inverse kinematics (default the paper's).

    Returns:
        (t [s] (n,), q [rad] (n, 3), fn(q) (n,)).

    Raises:
        ParameterError: an arm that is not an ``ArmParams`` (paper-only, as
            :func:`trajectory_joints`).
    """
    times, qs = trajectory_joints(kind, n=n, arm=arm)
    return times, qs, np.array([fn(q) for q in qs])


# --- the closed loop ------------------------------------------------------------------------


def _paper_only(name: str, arm: object) -> None:
    """Refuse an arm other than an :class:`~hydroarm.params.ArmParams` (None: the paper's)."""
    if arm is not None and not isinstance(arm, ArmParams):
        raise ParameterError(
            f"{name}: the paper's arm only (an ArmParams of 3 joints, its line and circle), "
            f"got {type(arm).__name__}; for any arm give q0 (e.g. its joint reference's, "
            "hydroarm.trajectories.ArmReference) to the closed-loop functions"
        )


def _check_joints(n: int, **vectors: Sequence[float]) -> None:
    """Refuse per-joint vectors (gains) whose length is not the arm's n joints, by name."""
    for name, value in vectors.items():
        if len(value) != n:
            raise ParameterError(f"{name} has {len(value)} values, the arm has {n} joints")


def start_joints(arm: Arm | None = None, q0: np.ndarray | None = None) -> np.ndarray:
    """The configuration (n,) [rad] a closed-loop function analyses.

    ``q0`` if given (checked to be n values); else the paper arm's :func:`line_start`,
    or any other arm's ``home`` keyframe.

    Raises:
        ParameterError: q0 of another length than the arm's joints.
    """
    arm = ArmParams.paper() if arm is None else arm
    if q0 is None:
        return arm.home.copy() if isinstance(arm, ArmModel) else line_start(arm)
    q0 = np.asarray(q0, dtype=float)
    n = arm.n if isinstance(arm, ArmModel) else 3
    if q0.shape != (n,):
        raise ParameterError(f"q0 must have {n} values (the arm's joints), got shape {q0.shape}")
    return q0


def _settings(settings: LoopSettings | None, n: int) -> LoopSettings:
    """``settings``, or the default :class:`LoopSettings` (the paper's gains) for n = 3.

    Raises:
        ParameterError: no settings for an arm of n ≠ 3 joints, or settings whose gains
            have another length than n.
    """
    if settings is None:
        if n != 3:
            raise ParameterError(
                f"settings: the default LoopSettings holds the paper arm's 3 gains; an arm "
                f"of {n} joints needs LoopSettings.from_experiment(its task file)"
            )
        return LoopSettings()
    _check_joints(n, **{"mrc.K_P": settings.mrc.K_P, "mrc.K_D": settings.mrc.K_D})
    return settings


def line_start(arm: ArmParams | None = None) -> np.ndarray:
    """Joints (3,) [rad] at the start of the paper's line, elbow up.

    Paper-only (an :class:`~hydroarm.params.ArmParams`'s closed-form inverse
    kinematics); the functions below default to it for the paper's arm and to the
    arm's ``home`` keyframe for any other (:func:`start_joints`).

    Raises:
        ParameterError: an arm that is not an ``ArmParams``.
    """
    _paper_only("line_start", arm)
    arm = ArmParams.paper() if arm is None else arm
    return kinematics.inverse(arm, trajectories.Line.paper().sample(0.0)[0], elbow="up")


@dataclass(frozen=True)
class LoopSettings:
    """The controller's and the plant's parameters of the linear closed loop.

    Built from a task file by :meth:`from_experiment`. The defaults are the task
    file's defaults, read from the dataclasses that hold them
    (:class:`~hydroarm.actuators.ActuatorParams`,
    :class:`~hydroarm.sensors.SensorParams`,
    :class:`~hydroarm.controllers.ControllerOptions`,
    :class:`~hydroarm.controllers.MRCGains`): the working design, so that
    ``LoopSettings()`` is the loop of ``from_experiment`` of a default experiment.

    Attributes:
        mrc: MRC gains K_P [1/s²], K_D [1/s].
        observer: predictor correction gains (None:
            ``bandwidth_gains(period, observer_bandwidth)``).
        period: control and sample period T [s].
        lag: the lag τ_c the controller's drive model carries [s] (0: none).
        drive_gain: the gain k the controller's drive model carries [1].
        measurement_delay: latency n the predictor compensates [samples].
        invert_lag: command through the lag inversion (else c = τ/k).
        plant_lag: the plant's true lag τ_p [s] (None: ``lag``).
        plant_gain: the plant's true gain [1] (None: ``drive_gain``).
        sensor_delay: the sensor's true latency n_s [samples] (None: n).
        predict_law: the law is evaluated on the state predicted one period ahead
            (``ControllerOptions.predict_law``), as the controller does it: a
            prediction under the "now" command c0, then the linear correction
            G(c − c0), G = −M(K_P s_q + K_D s_v)M⁻¹k.
        observer_bandwidth: ω_o [rad/s] of the default observer gains.
        dead_time: the actuators' transport delay [samples], ≥ 0: the plant's input
            is the command of ``dead_time`` periods before (the controller does not
            model it, as the code does not).
        command_filter: cutoff f_c [Hz] of the command filter, ≥ 0 (0: none).
        command_filter_order: its number of first-order stages, ≥ 1.
        prediction: how the controller's model predicts a period
            (``ControllerOptions.prediction``): "rk4" (taken as exact, the ZOH map of
            :func:`lagged_model`) or "frozen" (as run, :func:`frozen_model`).
    """

    mrc: MRCGains = dataclasses.field(default_factory=MRCGains.paper)
    observer: SampledGains | None = None
    period: float = ActuatorParams.control_period
    lag: float = ActuatorParams.time_constant
    drive_gain: float = DriveModel.of(ActuatorParams()).gain
    measurement_delay: int = SensorParams().delay_samples
    invert_lag: bool = ControllerOptions.invert_actuator_lag
    plant_lag: float | None = None
    plant_gain: float | None = None
    sensor_delay: int | None = None
    predict_law: bool = ControllerOptions.predict_law
    observer_bandwidth: float = ControllerOptions.observer_bandwidth
    dead_time: int = ActuatorParams().dead_time_steps
    command_filter: float = ControllerOptions.command_filter
    command_filter_order: int = ControllerOptions.command_filter_order
    prediction: str = ControllerOptions.prediction

    def __post_init__(self) -> None:
        ControllerOptions(
            command_filter=self.command_filter,
            command_filter_order=self.command_filter_order,
            prediction=self.prediction,  # type: ignore[arg-type]
        )
        for name in ("measurement_delay", "sensor_delay", "dead_time"):
            value = getattr(self, name)
            if value is not None and (int(value) != value or value < 0):
                raise ParameterError(f"{name} must be an integer >= 0, got {value!r}")
        for name in ("lag", "plant_lag"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value >= 0.0):
                raise ParameterError(f"{name} must be >= 0 s, got {value!r}")

    @classmethod
    def from_experiment(cls, exp: Experiment, **changes: Any) -> LoopSettings:
        """The linear loop of the experiment's MRC, with its task file's values.

        As :func:`hydroarm.controllers.observer_options` builds the controller: the
        control period (``[actuator] control_period``); the controller's drive model
        (:meth:`~hydroarm.drive.DriveModel.of`: the lag ``time_constant`` if
        ``model_actuator_lag``, else none, and the gain η unless
        ``compensate_efficiency``); the plant's true lag (``time_constant``), gain
        and dead time (``dead_time`` in control periods); the sensor's latency
        (``[sensor]``) and the one the predictor compensates
        (:func:`~hydroarm.controllers.compensated_delay`); the predictor's gains
        (:func:`~hydroarm.controllers.predictor_gains`: ``observer_gains``,
        ``observer_bandwidth``, ``disturbance_estimate``); ``[controller.mrc]``'s
        gains, ``invert_actuator_lag``, ``predict_law``, the command filter and
        ``prediction``.

        Args:
            exp: the experiment (:func:`hydroarm.taskfile.load`).
            **changes: fields to replace afterwards (e.g. ``predict_law=False``).

        Raises:
            ParameterError: the loop is not one this analysis models: an observer
                other than ``"predictor"``, or a sensor ``response_model`` other
                than ``"delay"``.
        """
        env, opt = exp.env, exp.options
        if opt.observer != "predictor":
            raise ParameterError(
                f"[controller] observer = {opt.observer!r}: the closed-loop analysis models "
                'the predictor observer (observer = "predictor"); the PD observer\'s is '
                "pd_observer_radius"
            )
        if env.sensor.response_model != "delay":
            raise ParameterError(
                f"[sensor] response_model = {env.sensor.response_model!r}: the closed-loop "
                'analysis models a latency (response_model = "delay")'
            )
        act = env.actuator
        drive = DriveModel.of(act, model_lag=opt.model_actuator_lag)
        true = DriveModel.of(act)  # the plant's own lag and gain (the efficiency is known)
        delay = compensated_delay(exp)
        settings = cls(
            mrc=exp.mrc,
            observer=predictor_gains(exp),
            period=env.control_period,
            lag=drive.lag,
            drive_gain=drive.gain,
            measurement_delay=delay,
            invert_lag=opt.invert_actuator_lag,
            plant_lag=None if true.lag == drive.lag else true.lag,
            plant_gain=None if true.gain == drive.gain else true.gain,
            sensor_delay=None if delay == env.sensor.delay_samples else env.sensor.delay_samples,
            predict_law=opt.predict_law,
            observer_bandwidth=opt.observer_bandwidth,
            dead_time=act.dead_time_steps,
            command_filter=opt.command_filter,
            command_filter_order=opt.command_filter_order,
            prediction=opt.prediction,
        )
        return dataclasses.replace(settings, **changes) if changes else settings

    @property
    def gains(self) -> SampledGains:
        """The predictor's correction gains the loop uses (``observer`` or the default)."""
        if self.observer is not None:
            return self.observer
        return bandwidth_gains(self.period, self.observer_bandwidth, n=len(self.mrc.K_P))


@dataclass(frozen=True)
class LinearLoop:
    """The linear discrete closed loop (or the loop broken at one plant input).

    Attributes:
        A: one-period transition (N, N) of the closed loop.
        layout: name → slice of the state (plant, sensor, base, disturbance, pending,
            dead, filter).
        eigenvalues: eigenvalues of A (N,).
        radius: max |λ|.
    """

    A: np.ndarray
    layout: dict[str, slice]
    eigenvalues: np.ndarray
    radius: float


class LoopMap:
    """The one-period map of the closed loop, linear in its state (see the module doc)."""

    def __init__(self, plant: Linearisation, model: Linearisation, settings: LoopSettings) -> None:
        s = settings
        self.s = s
        T = float(s.period)
        self.n = int(s.measurement_delay)
        self.ns = self.n if s.sensor_delay is None else int(s.sensor_delay)
        self.nd = int(s.dead_time)
        self.nf = int(s.command_filter_order) if s.command_filter > 0.0 else 0
        self.pole = filter_pole(s.command_filter, T) if self.nf else 0.0
        gains = s.gains
        self.lq, self.lv, self.la = (np.array(g) for g in (gains.l_q, gains.l_v, gains.l_a))
        self.use_d = bool(np.any(self.la))
        plant_lag = s.lag if s.plant_lag is None else float(s.plant_lag)
        plant_gain = s.drive_gain if s.plant_gain is None else float(s.plant_gain)
        self.ap, self.bp, _ = lagged_model(plant, plant_lag, plant_gain, T)
        predict = frozen_model if s.prediction == "frozen" else lagged_model
        self.ac, self.bc, self.bd = predict(model, s.lag, s.drive_gain, T)
        self.mc, self.kc, self.dc = model.mass, model.stiffness, model.damping
        nj = self.nj = model.mass.shape[0]
        _check_joints(
            nj,
            **{"mrc.K_P": s.mrc.K_P, "mrc.K_D": s.mrc.K_D, "observer l_q": gains.l_q},
        )
        self.kp, self.kd = np.array(s.mrc.K_P), np.array(s.mrc.K_D)
        self.alpha, s_q, s_v = command_sensitivity(T, s.lag)
        self.k = float(s.drive_gain)
        self.sensitivity = (s_q, s_v)
        sizes = {
            "plant": 3 * nj,
            "sensor": nj * self.ns,
            "base": 3 * nj,
            "disturbance": nj,
            "pending": nj * self.n,
            "dead": nj * self.nd,
            "filter": nj * self.nf,
        }
        self.layout: dict[str, slice] = {}
        start = 0
        for name, size in sizes.items():
            self.layout[name] = slice(start, start + size)
            start += size
        self.size = start

    def step(
        self, x: np.ndarray, injected: float = 0.0, joint: int | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """(state at t_{k+1}, command c_k (n,)) from the state x at t_k.

        With ``joint`` the plant's input j is ``injected`` instead of c_k[j] (the loop
        broken at that plant input); the controller still records its own c_k.
        """
        lay = self.layout
        nj = self.nj
        xp = x[lay["plant"]]
        line = x[lay["sensor"]].reshape(self.ns, nj)
        base = x[lay["base"]].copy()
        d = x[lay["disturbance"]]
        pending = x[lay["pending"]].reshape(self.n, nj)
        queue = x[lay["dead"]].reshape(self.nd, nj)
        stages = x[lay["filter"]].reshape(self.nf, nj)
        y = line[-1] if self.ns > 0 else xp[:nj]
        nu = y - base[:nj]
        base[:nj] += self.lq * nu
        base[nj : 2 * nj] += self.lv * nu
        d = d + self.mc @ (self.la * nu) if self.use_d else np.zeros(nj)
        state = base
        for command in pending:
            state = self.ac @ state + self.bc @ command + self.bd @ d
        q_hat, qd_hat, tau_hat = state[:nj], state[nj : 2 * nj], state[2 * nj :]
        tau = self.mc @ (-self.kp * q_hat - self.kd * qd_hat) + self.kc @ q_hat
        tau = tau + self.dc @ qd_hat - d
        scale = self.k * (1.0 - self.alpha) if self.s.invert_lag else self.k
        c = (tau - (self.alpha * tau_hat if self.s.invert_lag else 0.0)) / scale
        if self.s.predict_law:
            ahead = self.ac @ state + self.bc @ c + self.bd @ d
            qa, qda = ahead[:nj], ahead[nj : 2 * nj]
            tau_a = self.mc @ (-self.kp * qa - self.kd * qda) + self.kc @ qa + self.dc @ qda - d
            sq, sv = self.sensitivity
            G = -self.mc @ np.diag(self.kp * sq + self.kd * sv) @ np.linalg.inv(self.mc) * self.k
            rhs = tau_a - G @ c - (self.alpha * tau_hat if self.s.invert_lag else 0.0)
            c = np.linalg.solve(scale * np.eye(nj) - G, rhs)
        filtered = []
        for stage in stages:  # the command filter: the last stage's output is sent
            c = self.pole * stage + (1.0 - self.pole) * c
            filtered.append(c)
        u = (queue[0] if self.nd > 0 else c).copy()
        if joint is not None:
            u[joint] = injected
        out = np.zeros(self.size)
        out[lay["plant"]] = self.ap @ xp + self.bp @ u
        if self.ns > 0:
            out[lay["sensor"]] = np.concatenate([xp[:nj], line[:-1].ravel()])
        first = pending[0] if self.n > 0 else c
        out[lay["base"]] = self.ac @ base + self.bc @ first + self.bd @ d
        out[lay["disturbance"]] = d
        if self.n > 0:
            out[lay["pending"]] = np.concatenate([pending[1:].ravel(), c])
        if self.nd > 0:
            out[lay["dead"]] = np.concatenate([queue[1:].ravel(), c])
        if self.nf > 0:
            out[lay["filter"]] = np.concatenate(filtered)
        return out, c

    def matrices(
        self, joint: int | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C, D) of the map; with ``joint``, B, C, D of input/output c_j."""
        eye = np.eye(self.size)
        cols = [self.step(eye[i], 0.0, joint) for i in range(self.size)]
        A = np.column_stack([c[0] for c in cols])
        if joint is None:
            return A, np.zeros((self.size, 0)), np.zeros((0, self.size)), np.zeros((0, 0))
        C = np.array([[c[1][joint] for c in cols]])
        x1, c1 = self.step(np.zeros(self.size), 1.0, joint)
        return A, x1[:, None], C, np.array([[c1[joint]]])


def analysis_model(
    arm: Arm | None = None,
    *,
    payload: float = 0.0,
    water: Water | None = None,
    gravity: float = GRAVITY,
) -> AnalyticModel | ArmDynamics:
    """The arm's model with a payload, as the closed-loop functions linearise it.

    The paper's arm: its :class:`AnalyticModel`; any other (an
    :class:`~hydroarm.arms.ArmModel`): its :class:`~hydroarm.arms.dynamics.ArmDynamics`.

    Args:
        arm: the arm (default the paper's), its own payload replaced by ``payload``.
        payload: payload mass at the tool tip [kg], ≥ 0 (0: none).
        water: the fluid (default still sea water).
        gravity: gravitational acceleration [m/s²].
    """
    arm = ArmParams.paper() if arm is None else arm
    if not payload >= 0.0:
        raise ParameterError(f"payload must be >= 0 kg, got {payload!r}")
    water = Water() if water is None else water
    if isinstance(arm, ArmModel):
        loaded = with_payload(arm, float(payload) if payload > 0.0 else None)
        return ArmDynamics(loaded, water, gravity=gravity)
    if payload > 0.0:
        arm = dataclasses.replace(arm, payload=Payload(float(payload)))
    else:
        arm = dataclasses.replace(arm, payload=None)
    return AnalyticModel(arm, water, gravity=gravity)


def linearise(
    q0: np.ndarray | None = None,
    *,
    arm: Arm | None = None,
    payload: float = 0.0,
    water: Water | None = None,
    gravity: float = GRAVITY,
) -> Linearisation:
    """The arm's :class:`Linearisation` at q0 (default :func:`start_joints`).

    Args:
        q0: configuration (n,) [rad].
        arm: the arm (default the paper's; an :class:`~hydroarm.arms.ArmModel` for any
            other), its own payload replaced by ``payload``.
        payload: payload mass at the tool tip [kg], ≥ 0 (0: none).
        water: the fluid (default still sea water).
        gravity: gravitational acceleration [m/s²].
    """
    model = analysis_model(arm, payload=payload, water=water, gravity=gravity)
    return Linearisation.of(model, start_joints(model.arm, q0))


def loop_matrix(plant: Linearisation, model: Linearisation, settings: LoopSettings) -> LinearLoop:
    """The closed loop's :class:`LinearLoop` for given plant and controller linearisations."""
    loop = LoopMap(plant, model, settings)
    A = loop.matrices()[0]
    eig = np.linalg.eigvals(A)
    return LinearLoop(A, dict(loop.layout), eig, float(np.max(np.abs(eig))))


def closed_loop_matrix(
    q0: np.ndarray | None = None,
    settings: LoopSettings | None = None,
    *,
    payload: float = 0.0,
    arm: ArmParams | None = None,
    gravity: float = GRAVITY,
) -> LinearLoop:
    """The linear discrete closed loop at q0, plant with ``payload``, controller nominal.

    Args:
        q0: configuration (n,) [rad] (default :func:`start_joints`).
        settings: controller and plant parameters (default :class:`LoopSettings`:
            the task file's defaults, the working design; required for an arm of
            n ≠ 3 joints, e.g. :meth:`LoopSettings.from_experiment`).
        payload: the plant's unknown payload mass [kg] (the controller's model has
            none; its adaptation is frozen in this linear analysis).
        arm: the nominal arm (default the paper's; any :class:`~hydroarm.arms.ArmModel`).
        gravity: gravitational acceleration [m/s²] of plant and model.

    Returns:
        The closed loop (matrix, state layout, eigenvalues, spectral radius).

    Raises:
        ParameterError: q0 or the settings' gains of another length than the arm's
            joints, or no settings for an arm of n ≠ 3.
    """
    q0, model, settings = _nominal(arm, q0, settings, gravity=gravity)
    plant = model if payload == 0.0 else linearise(q0, arm=arm, payload=payload, gravity=gravity)
    return loop_matrix(plant, model, settings)


def _nominal(
    arm: Arm | None,
    q0: np.ndarray | None,
    settings: LoopSettings | None,
    *,
    gravity: float = GRAVITY,
) -> tuple[np.ndarray, Linearisation, LoopSettings]:
    """(q0, the nominal linearisation there, the settings) of a closed-loop function."""
    arm = ArmParams.paper() if arm is None else arm
    q0 = start_joints(arm, q0)
    return q0, linearise(q0, arm=arm, gravity=gravity), _settings(settings, len(q0))


def design_radii(exp: Experiment) -> dict[str, float]:
    """The spectral radii of the experiment's observer design and its closed loop.

    For any ``[controller] observer_gains`` ("bandwidth", "table2", "kalman"): the
    predictor's gains as the controller builds them
    (:func:`~hydroarm.controllers.predictor_gains`, in
    :meth:`LoopSettings.from_experiment`), the loop linearised at the start of the
    experiment's path (its first joints on the reference, elbow of the task).

    Any arm: the paper's linearised as :func:`linearise` does it, another (an
    ``[arm] model`` file) through the controller's own model of it
    (:func:`~hydroarm.controllers.controller_model`, as :func:`design_gains` does),
    at the joint reference's start.

    Args:
        exp: an experiment with the predictor observer.

    Returns:
        ``observer``: ρ of the predictor's prior error map (:func:`predictor_radius`);
        ``closed``: ρ of the closed loop with the nominal plant (by the separation
        principle: the larger of the law's and the observer's); ``closed_payload``:
        plant and model carry ``[plant] payload`` (the adaptation converged);
        ``closed_payload_unknown``: the model does not (the adaptation frozen at
        zero). Both payload radii equal ``closed`` without a payload.

    Raises:
        ParameterError: a loop :meth:`LoopSettings.from_experiment` does not model.
    """
    env = exp.env
    settings = LoopSettings.from_experiment(exp)
    arm = env.nominal_arm()
    if env.is_paper_arm:
        q0 = trajectories.initial_joints(arm, env.path(), (0.0, 0.0, 0.0), elbow=env.elbow)
        model = linearise(q0, arm=arm)
    else:
        bare = controller_model(dataclasses.replace(exp, options=ControllerOptions()))
        q0 = trajectories.JointReference(arm, env.path(), elbow=env.elbow).sample(0.0)[0]
        model = Linearisation.of(bare, q0)
    closed = loop_matrix(model, model, settings).radius
    loaded = unknown = closed
    if env.payload > 0.0:
        if env.is_paper_arm:
            plant = linearise(q0, arm=arm, payload=env.payload)
        else:
            plant = Linearisation.of(bare.with_payload(env.payload), q0)
        loaded = loop_matrix(plant, plant, settings).radius
        unknown = loop_matrix(plant, model, settings).radius
    return {
        "observer": predictor_radius(
            settings.gains, settings.period, disturbance=exp.options.disturbance_estimate
        ),
        "closed": closed,
        "closed_payload": loaded,
        "closed_payload_unknown": unknown,
    }


# --- margins ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Margins:
    """Classical margins of the loop broken at one joint's plant input.

    The loop transfer L_j(z) (:func:`open_loop`) is open-loop unstable for joints 2
    and 3 (the restoring stiffness at the line start is destabilising) and has a
    pole at z = 1 for joint 1, so the margins are read from the crossings of
    L_j(e^{jωT}) over 0 < ω ≤ π/T rather than from the usual single crossover:
    the closed loop with L_j scaled by g stays stable for ``gain_margin_low`` < g
    < ``gain_margin`` and with L_j rotated by a phase φ for |φ| < ``phase_margin_deg``
    (each bound is where a closed-loop pole reaches the unit circle; the tests check
    that with the closed-loop matrix).

    Attributes:
        joint: the joint (0, …, n − 1).
        gain_margin: the factor [1] > 1 on the loop gain that reaches instability
            (inf: none).
        gain_margin_low: the factor [1] < 1 that reaches instability (0: none).
        phase_margin_deg: the smallest phase rotation [deg] reaching instability
            (inf: no gain crossover).
        phase_crossover: frequency [rad/s] of ``gain_margin`` (nan: none).
        gain_crossover: frequency [rad/s] of ``phase_margin_deg`` (nan: none).
        delay_margin: the smallest extra pure delay [s] that reaches instability
            (phase lag over ω, minimised over the gain crossovers; inf: none).
    """

    joint: int
    gain_margin: float
    gain_margin_low: float
    phase_margin_deg: float
    phase_crossover: float
    gain_crossover: float
    delay_margin: float


def open_loop(
    joint: int,
    q0: np.ndarray | None = None,
    settings: LoopSettings | None = None,
    *,
    payload: float = 0.0,
    arm: Arm | None = None,
) -> control.StateSpace:
    """The loop transfer L_j(z) broken at joint j's plant input, other joints closed.

    The input is the command δc_j [N·m] injected into the plant, the output the
    controller's command c_j [N·m] (the controller's observer still records its own
    command); the loop closes with u = c, i.e. negative feedback around
    L_j = −(c_j/u_j), the convention of :mod:`control`: the closed loop with L_j
    scaled by g has the matrix A − g B C.

    Args:
        joint: 0, …, n − 1.
        q0: configuration (n,) [rad] (default :func:`start_joints`).
        settings: the loop (default: the working design; required for n ≠ 3).
        payload: the plant's payload [kg].
        arm: the arm (default the paper's; any :class:`~hydroarm.arms.ArmModel`).

    Returns:
        A discrete-time SISO state-space system, sample time T.
    """
    q0, model, settings = _nominal(arm, q0, settings)
    if not 0 <= int(joint) < len(q0) or int(joint) != joint:
        raise ParameterError(f"joint must be 0 … {len(q0) - 1}, got {joint!r}")
    plant = model if payload == 0.0 else linearise(q0, arm=arm, payload=payload)
    A, B, C, D = LoopMap(plant, model, settings).matrices(joint)
    return control.ss(A, B, -C, -D, settings.period)


def _crossings(f: Callable[[float], float], w: np.ndarray, values: np.ndarray) -> list[float]:
    from scipy.optimize import brentq

    out = []
    for i in np.flatnonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0):
        out.append(float(brentq(f, w[i], w[i + 1], xtol=1e-12)))
    return out


def margins_of(sys: control.StateSpace, joint: int = 0, *, points: int = 4000) -> Margins:
    """Gain, phase and delay margins of a discrete SISO loop transfer (see :class:`Margins`).

    Args:
        sys: L(z), discrete, negative-feedback convention.
        joint: label stored in the result.
        points: frequency grid over (0, π/T] before the crossings are refined.
    """
    # Not python-control's ``stability_margins``: it finds the crossings as roots of
    # the transfer function's polynomials, which for the arm's loops (about 30 states)
    # is ill-conditioned and gives spurious crossings (gain margins of 0.98 or 1.01
    # that the closed-loop matrix refutes), and it reports one gain margin, not the
    # lower and upper bounds of an open-loop unstable loop, nor a delay margin. On the
    # vehicle's 4-state dof loops its margins equal these (tests/test_uvms_stability.py).
    # Here the response is evaluated on the state space and the crossings refined.
    T = float(sys.dt)

    def L(w: float) -> complex:
        return complex(np.squeeze(sys(np.exp(1j * w * T))))

    nyquist = math.pi / T
    w = np.geomspace(1e-4, nyquist, points)
    resp = np.asarray(np.squeeze(sys(np.exp(1j * w * T))), dtype=complex)
    gain_x = _crossings(lambda x: abs(L(x)) - 1.0, w, np.abs(resp) - 1.0)
    phase_x = _crossings(lambda x: L(x).imag, w, resp.imag)
    candidates = [(x, L(x).real) for x in phase_x]
    candidates.append((nyquist, L(nyquist).real))
    upper, low, w_pc = math.inf, 0.0, math.nan
    for x, re in candidates:
        if re < 0.0:
            g = -1.0 / re
            if g > 1.0 and g < upper:
                upper, w_pc = g, x
            elif g < 1.0:
                low = max(low, g)
    pm, w_gc, delay = math.inf, math.nan, math.inf
    for x in gain_x:
        theta = float(np.angle(L(x)))
        rot = abs((math.pi - theta + math.pi) % (2 * math.pi) - math.pi)
        if rot < pm:
            pm, w_gc = rot, x
        delay = min(delay, ((theta - math.pi) % (2 * math.pi)) / x)
    return Margins(joint, upper, low, math.degrees(pm), w_pc, w_gc, float(delay))


def loop_margins(
    q0: np.ndarray | None = None,
    settings: LoopSettings | None = None,
    *,
    payload: float = 0.0,
    arm: Arm | None = None,
) -> list[Margins]:
    """Gain and phase margins per joint, the loop broken at each plant input in turn.

    Args:
        q0: configuration (n,) [rad] (default :func:`start_joints`).
        settings: the loop (default: the working design; required for n ≠ 3).
        payload: the plant's payload [kg].
        arm: the arm (default the paper's; any :class:`~hydroarm.arms.ArmModel`).

    Returns:
        One :class:`Margins` per joint.
    """
    n = len(start_joints(arm, q0))
    return [margins_of(open_loop(j, q0, settings, payload=payload, arm=arm), j) for j in range(n)]


# --- robustness bounds ----------------------------------------------------------------------


def _boundary(
    radius: Callable[[float], float],
    stable: float,
    upper: float,
    *,
    grid: int = 41,
    tol: float = 1e-4,
) -> float:
    """The smallest x in (stable, upper] with radius(x) ≥ 1, bisected to ``tol``.

    A grid scan first finds the first unstable grid point (so a non-monotone
    radius does not hide an earlier crossing between grid points coarser than the
    grid); returns ``upper`` if none is unstable.
    """
    if radius(stable) >= 1.0:
        raise ValueError(f"the loop is not stable at the nominal value {stable}")
    xs = np.linspace(stable, upper, grid)
    lo = stable
    for x in xs[1:]:
        if radius(float(x)) >= 1.0:
            hi = float(x)
            break
        lo = float(x)
    else:
        return float(upper)
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if radius(mid) < 1.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def largest_lag(
    q0: np.ndarray | None = None,
    settings: LoopSettings | None = None,
    *,
    upper: float = 2.0,
    arm: Arm | None = None,
) -> float:
    """The largest true plant lag τ_p [s] with ρ < 1, the controller still modelling τ_c.

    Bisection on τ_p in [τ_c, upper] after a grid scan (the first crossing above the
    nominal lag); returns ``upper`` if the loop is stable up to it. ``q0``,
    ``settings`` and ``arm`` as for :func:`closed_loop_matrix` (any arm).
    """
    _, model, settings = _nominal(arm, q0, settings)

    def rho(lag: float) -> float:
        return loop_matrix(model, model, dataclasses.replace(settings, plant_lag=lag)).radius

    return _boundary(rho, settings.lag, upper)


def smallest_lag(
    q0: np.ndarray | None = None,
    settings: LoopSettings | None = None,
    *,
    arm: Arm | None = None,
) -> float:
    """The smallest true plant lag τ_p [s] ≥ 0 down to which ρ < 1 (0 if stable at 0).

    ``q0``, ``settings`` and ``arm`` as for :func:`closed_loop_matrix` (any arm).
    """
    _, model, settings = _nominal(arm, q0, settings)

    def rho(x: float) -> float:
        lag = settings.lag - x
        return loop_matrix(model, model, dataclasses.replace(settings, plant_lag=lag)).radius

    return settings.lag - _boundary(rho, 0.0, settings.lag)


def largest_payload(
    q0: np.ndarray | None = None,
    settings: LoopSettings | None = None,
    *,
    upper: float = 200.0,
    arm: Arm | None = None,
) -> float:
    """The largest unknown payload mass [kg] in the plant with ρ < 1, controller nominal.

    The payload (a sphere at the tool tip, :class:`hydroarm.params.Payload`) adds
    inertia and restoring stiffness to the plant only; the controller's model is the
    nominal arm and its payload adaptation is frozen (the linear analysis has d̂
    absorb the extra holding torque at equilibrium). Bisection in [0, upper]. ``q0``,
    ``settings`` and ``arm`` as for :func:`closed_loop_matrix` (any arm: the payload
    of :func:`hydroarm.arms.with_payload` at its tool site).
    """
    q0, model, settings = _nominal(arm, q0, settings)

    def rho(mass: float) -> float:
        plant = linearise(q0, arm=arm, payload=mass) if mass > 0.0 else model
        return loop_matrix(plant, model, settings).radius

    return _boundary(rho, 0.0, upper, tol=1e-3)


def current_radius(
    speed: float,
    sideslip: float,
    *,
    attack: float = 45.0,
    payload: float = 10.0,
    q0: np.ndarray | None = None,
    settings: LoopSettings | None = None,
    arm: Arm | None = None,
) -> float:
    """ρ with a current in the plant only: its linearised drag and added-mass terms.

    The plant is the analytic model in a current of ``speed`` [m/s] at ``sideslip``
    and ``attack`` [deg] with a ``payload`` [kg] (identified: the controller's model
    carries it too, in still water), linearised at q0 (default :func:`start_joints`:
    the paper's line start). ``settings`` and ``arm`` as for
    :func:`closed_loop_matrix` (any arm).
    """
    arm = ArmParams.paper() if arm is None else arm
    q0 = start_joints(arm, q0)
    settings = _settings(settings, len(q0))
    plant_model = analysis_model(arm, payload=payload, water=_current(speed, sideslip, attack))
    nominal = analysis_model(arm, payload=payload)
    plant = Linearisation.of(plant_model, q0)
    model = Linearisation.of(nominal, q0)
    return loop_matrix(plant, model, settings).radius


def _current(speed: float, sideslip: float, attack: float) -> Water:
    """Still sea water with a current of ``speed`` [m/s] at ``sideslip``, ``attack`` [deg]."""
    return Water().with_current(speed, sideslip=math.radians(sideslip), attack=math.radians(attack))


def stiffness_margin(
    q0: np.ndarray | None = None,
    settings: LoopSettings | None = None,
    *,
    joint: int = 0,
    payload: float = 0.0,
    upper: float = 500.0,
) -> float:
    """The largest negative stiffness on one joint of the plant with ρ < 1 [N·m/rad].

    The plant is the controller's model (the analytic arm in still water with
    ``payload`` [kg], identified) plus a stiffness −k on ``joint``'s diagonal: a torque
    that pushes the joint further the further it is turned, as a current's torque does
    when it depends on the arm's heading (docs/crosscurrent.md). Bisection on k from 0;
    returns ``upper`` if the loop stays stable up to it.

    Raises:
        ParameterError: ``joint`` is not a joint's index or ``upper`` is not > 0.
    """
    settings = LoopSettings() if settings is None else settings
    q0 = line_start() if q0 is None else np.asarray(q0, dtype=float)
    arm = ArmParams.paper()
    n = len(arm.links)
    if isinstance(joint, bool) or not isinstance(joint, int) or not 0 <= joint < n:
        names = ", ".join(str(j) for j in range(n - 1)) + f" or {n - 1}"
        raise ParameterError(f"joint must be {names}, got {joint!r}")
    if not (math.isfinite(upper) and upper > 0.0):
        raise ParameterError(f"upper must be > 0 N·m/rad, got {upper!r}")
    if payload > 0.0:
        arm = dataclasses.replace(arm, payload=Payload(float(payload)))
    model = Linearisation.of(AnalyticModel(arm, Water()), q0)
    push = np.zeros_like(model.stiffness)

    def rho(k: float) -> float:
        push[joint, joint] = -k
        plant = dataclasses.replace(model, stiffness=model.stiffness + push)
        return loop_matrix(plant, model, settings).radius

    return _boundary(rho, 0.0, upper, tol=0.1)


def plant_inertia_ratio(q0: np.ndarray | None = None, *, arm: Arm | None = None) -> np.ndarray:
    """Diagonal of the ``mujoco``-mode plant's joint inertia over the model's (n,).

    MuJoCo's ellipsoid fluid model gives the links another added mass than the
    analytic cylinders of the controller's model (``hydroarm.plant``). ``q0`` and
    ``arm`` as for :func:`closed_loop_matrix` (any arm).
    """
    import mujoco

    from hydroarm import plant

    arm = ArmParams.paper() if arm is None else arm
    q0 = start_joints(arm, q0)
    m = plant.build_model(arm, Water(), mode="mujoco")
    d = mujoco.MjData(m)
    plant.set_state(m, d, q0, np.zeros(len(q0)))
    return np.diag(plant.joint_inertia(m, d)) / np.diag(analysis_model(arm).mass_matrix(q0))


def inertia_range(
    q0: np.ndarray | None = None,
    settings: LoopSettings | None = None,
    *,
    arm: Arm | None = None,
    model: object | None = None,
) -> tuple[float, float]:
    """The plant-to-model inertia ratios (lowest, highest) in [0.1, 10] with ρ < 1.

    The plant's joint-space inertia is the controller's scaled by a factor s (its
    stiffness and damping unchanged): a lighter (s < 1) or heavier (s > 1) arm than
    the model believes, as MuJoCo's ellipsoid added mass or an uncertain link mass
    make it. Bisection on s from the nominal 1 down and up. ``q0``, ``settings`` and
    ``arm`` as for :func:`closed_loop_matrix` (any arm); or ``model``: the
    controller's model of any arm itself (with ``mass_matrix``, ``restoring`` and
    ``bias``, e.g. :class:`hydroarm.arms.dynamics.ArmDynamics`), linearised at q0
    (required with it).
    """
    if model is None:
        _, model, settings = _nominal(arm, q0, settings)
    else:
        if q0 is None:
            raise ValueError("inertia_range: q0 is required with model")
        q = np.asarray(q0, dtype=float)
        model = Linearisation.of(model, q)  # type: ignore[arg-type]
        settings = _settings(settings, len(q))

    def rho(scale: float) -> float:
        plant = dataclasses.replace(model, mass=model.mass * scale)
        return loop_matrix(plant, model, settings).radius

    low = 1.0 - _boundary(lambda x: rho(1.0 - x), 0.0, 0.9, tol=1e-3)
    high = 1.0 + _boundary(lambda x: rho(1.0 + x), 0.0, 9.0, tol=1e-3)
    return low, high


def largest_latency(
    q0: np.ndarray | None = None,
    settings: LoopSettings | None = None,
    *,
    upper: int = 20,
    arm: Arm | None = None,
) -> int:
    """The largest true sensor latency [samples] with ρ < 1, the controller assuming n.

    The controller keeps compensating its nominal ``settings.measurement_delay``;
    only the sensor's latency grows. Returns ``upper`` if all up to it are stable.
    ``q0``, ``settings`` and ``arm`` as for :func:`closed_loop_matrix` (any arm).
    """
    _, model, settings = _nominal(arm, q0, settings)
    best = -1
    for ns in range(0, upper + 1):
        rho = loop_matrix(model, model, dataclasses.replace(settings, sensor_delay=ns)).radius
        if rho < 1.0:
            best = ns
        elif ns >= settings.measurement_delay:
            break
    return best


# --- the report ------------------------------------------------------------------------------


def summary(
    exp: Experiment | None = None, *, literal: Experiment | None = None, n: int = 50
) -> dict[str, Any]:
    """Every number of the stability report, raw (see :func:`report_rows`).

    Args:
        exp: the working design's experiment: the closed loop is
            :meth:`LoopSettings.from_experiment` of it, the predictor's Table 2
            gains its ``[observer]`` (default: :class:`LoopSettings`'s defaults, the
            task file's, and Table 2).
        literal: the experiment whose PD observer (its ``[observer]`` L, L_D,
            control period and sensor latency) the first rows analyse (default
            ``exp``, else the defaults).
        n: points along each trajectory for the PD observer's radius.

    Returns:
        A dict of floats, arrays and :class:`Margins` lists, keys as in the code;
        ``settings`` the working design's :class:`LoopSettings`.

    Raises:
        ParameterError: an experiment on another arm than the paper's (the report is
            the paper arm's: its line, circle and Table 2 observer).
    """
    for given in (exp, literal):
        if given is not None and not given.env.is_paper_arm:
            raise ParameterError(
                f"summary: the stability report is the paper arm's; got the arm "
                f"{given.env.arm!r} (its loop: closed_loop_matrix(arm=..., settings=...))"
            )
    working = LoopSettings() if exp is None else LoopSettings.from_experiment(exp)
    table2 = ObserverGains.paper() if exp is None else exp.observer
    literal = exp if literal is None else literal
    if literal is None:
        old, period = table2, working.period
        latency = (
            working.measurement_delay if working.sensor_delay is None else working.sensor_delay
        )
    else:
        old, period = literal.observer, literal.env.control_period
        latency = literal.env.sensor.delay_samples
    arm = ArmParams.paper()
    model = AnalyticModel(arm, Water())
    out: dict[str, Any] = {"settings": working}
    for kind in ("line", "circle"):
        for comp in (True, False):
            _, _, rho = along_trajectory(
                kind,
                lambda q, c=comp: pd_observer_radius(
                    model, old, q, period=period, measurement_delay=latency, compensate_delay=c
                ),
                n=n,
            )
            out[f"pd_{kind}_{'comp' if comp else 'uncomp'}"] = (float(rho.min()), float(rho.max()))
    q0 = line_start(arm)
    T = working.period
    out["predictor_bandwidth"] = predictor_radius(bandwidth_gains(T, working.observer_bandwidth), T)
    out["predictor_table2"] = predictor_radius(table2_gains(T, table2, model.mass_matrix(q0)), T)
    now = dataclasses.replace(working, invert_lag=True, predict_law=False)
    out["closed_working"] = closed_loop_matrix(q0, working).radius
    out["closed_invert"] = closed_loop_matrix(q0, now).radius
    out["inertia_range_now"] = inertia_range(q0, now)
    out["lag_range_now"] = (smallest_lag(q0, now), largest_lag(q0, now))
    out["closed_no_invert"] = closed_loop_matrix(
        q0, dataclasses.replace(working, invert_lag=False)
    ).radius
    misread = dataclasses.replace(working.mrc, K_D=(1.0, 1.5, 2.0))
    out["closed_misread_invert"] = closed_loop_matrix(
        q0, dataclasses.replace(working, mrc=misread)
    ).radius
    out["closed_misread_no_invert"] = closed_loop_matrix(
        q0, dataclasses.replace(working, mrc=misread, invert_lag=False)
    ).radius
    out["margins_invert"] = loop_margins(q0, working)
    out["margins_no_invert"] = loop_margins(q0, dataclasses.replace(working, invert_lag=False))
    out["largest_lag"] = largest_lag(q0, working)
    out["smallest_lag"] = smallest_lag(q0, working)
    out["largest_lag_no_invert"] = largest_lag(q0, dataclasses.replace(working, invert_lag=False))
    out["largest_payload"] = largest_payload(q0, working)
    loaded = linearise(q0, payload=10.0)
    out["closed_payload_unknown"] = loop_matrix(loaded, linearise(q0), working).radius
    out["closed_payload_identified"] = loop_matrix(loaded, loaded, working).radius
    out["largest_latency"] = largest_latency(q0, working)
    out["inertia_range"] = inertia_range(q0, working)
    ratio = plant_inertia_ratio(q0)
    out["mujoco_inertia_ratio"] = ratio
    return out


def report_rows(data: dict[str, Any] | None = None) -> list[tuple[str, str]]:
    """(quantity, value) rows of the stability report, formatted for a table.

    Args:
        data: the output of :func:`summary` (computed if None).
    """
    d = summary() if data is None else data
    s: LoopSettings = d["settings"]
    rows: list[tuple[str, str]] = []
    for kind in ("line", "circle"):
        for tag, label in (("comp", "latency compensated"), ("uncomp", "latency not compensated")):
            lo, hi = d[f"pd_{kind}_{tag}"]
            rows.append((f"old PD observer ρ along the {kind} ({label})", f"{lo:.3f} … {hi:.3f}"))
    rows.append(
        (
            f"predictor ρ, bandwidth_gains({s.period:g}, {s.observer_bandwidth:g})",
            f"{d['predictor_bandwidth']:.4f}",
        )
    )
    rows.append(("predictor ρ, table2_gains", f"{d['predictor_table2']:.4f}"))
    rows.append(("closed-loop ρ at line start, the working design", f"{d['closed_working']:.4f}"))
    rows.append(("closed-loop ρ, lag inversion, law on the state now", f"{d['closed_invert']:.4f}"))
    rows.append(
        ("closed-loop ρ, working design without the lag inversion", f"{d['closed_no_invert']:.4f}")
    )
    rows.append(
        ("closed-loop ρ, K_D = (1, 1.5, 2), inversion", f"{d['closed_misread_invert']:.4f}")
    )
    rows.append(
        ("closed-loop ρ, K_D = (1, 1.5, 2), no inversion", f"{d['closed_misread_no_invert']:.4f}")
    )
    for key, label in (
        ("margins_invert", "working design"),
        ("margins_no_invert", "without the lag inversion"),
    ):
        for m in d[key]:
            rows.append(
                (
                    f"joint {m.joint + 1} margins ({label})",
                    f"gain {m.gain_margin_low:.2f} … {m.gain_margin:.2f} "
                    f"(upper at {m.phase_crossover:.2f} rad/s), "
                    f"PM {m.phase_margin_deg:.1f}° at {m.gain_crossover:.2f} rad/s, "
                    f"delay margin {m.delay_margin:.3f} s",
                )
            )
    rows.append(
        (
            f"stable plant lag τ_p (controller models {s.lag:g} s), working design",
            f"{d['smallest_lag']:.3f} … {d['largest_lag']:.3f} s",
        )
    )
    rows.append(("largest plant lag, no inversion", f"{d['largest_lag_no_invert']:.3f} s"))
    rows.append(("largest unknown payload (adaptation frozen)", f"{d['largest_payload']:.2f} kg"))
    rows.append(
        ("closed-loop ρ, 10 kg payload unknown to the model", f"{d['closed_payload_unknown']:.4f}")
    )
    rows.append(
        (
            "closed-loop ρ, 10 kg payload identified (model = plant)",
            f"{d['closed_payload_identified']:.4f}",
        )
    )
    rows.append(
        (
            f"largest sensor latency (controller assumes {s.measurement_delay})",
            f"{d['largest_latency']} samples",
        )
    )
    lo, hi = d["inertia_range"]
    rows.append(("plant / model inertia ratio with ρ < 1", f"{lo:.2f} … {hi:.2f}"))
    lo, hi = d["inertia_range_now"]
    rows.append(("the same, law on the state now", f"{lo:.2f} … {hi:.2f}"))
    lo, hi = d["lag_range_now"]
    rows.append(("stable plant lag, law on the state now", f"{lo:.3f} … {hi:.3f} s"))
    rows.append(
        (
            "`mujoco`-mode plant / model inertia (diagonal, line start)",
            ", ".join(f"{x:.2f}" for x in d["mujoco_inertia_ratio"]),
        )
    )
    return rows


# --- gains designed for any arm --------------------------------------------------------------


@dataclass(frozen=True)
class GainDesign:
    """The MRC gains :func:`design_gains` chose for an arm, and the loop they give.

    Attributes:
        mrc: the gains, K_P = ω² and K_D = 2ζω on every joint [1/s², 1/s].
        pid: a PID matched to them at the path's start: K_P = m_jj ω², K_D =
            m_jj 2ζω, K_I = m_jj ω²/10 (m_jj the model's joint inertias) [N·m/rad, …].
        bandwidth: ω [rad/s].
        damping: ζ [1].
        radius: the worst spectral radius of the closed loop over the configurations
            and plant cases checked.
        radius_nominal: the worst over the configurations with the nominal plant.
        margins: the margins per joint at the path's start, nominal plant.
        configurations: the joint configurations checked (k, n) [rad].
    """

    mrc: MRCGains
    pid: PIDGains
    bandwidth: float
    damping: float
    radius: float
    radius_nominal: float
    margins: tuple[Margins, ...]
    configurations: np.ndarray


#: the bandwidths ω [rad/s] :func:`design_gains` tries
DESIGN_BANDWIDTHS = tuple(float(x) for x in np.arange(1.0, 20.5, 1.0))
#: how far above the best nominal spectral radius the chosen bandwidth's may be
DESIGN_RADIUS_TOLERANCE = 0.01


def design_gains(
    exp: Experiment,
    *,
    damping: float = 1.0,
    bandwidths: Sequence[float] = DESIGN_BANDWIDTHS,
    inertia: float = 0.1,
    samples: int = 3,
) -> GainDesign:
    """MRC gains for the experiment's arm by the discrete-time closed-loop analysis.

    The law cancels the model's inertia, so the gains are per-joint accelerations:
    K_P = ω², K_D = 2ζω on every joint. For each ω of ``bandwidths`` (rising) the
    linear closed loop of the task file (:meth:`LoopSettings.from_experiment`:
    period, drive lag and its inversion, sensor latency and its Smith prediction,
    observer gains, the law one period ahead) is built with the arm's controller
    model (:func:`hydroarm.controllers.controller_model`) at ``samples``
    configurations along the joint reference, against the nominal plant and plants
    whose inertia is (1 ± ``inertia``) times the model's. Of the ω stable in every
    case, the design is the lowest whose worst nominal spectral radius is within
    :data:`DESIGN_RADIUS_TOLERANCE` of the best (past it the observer and the delays
    bound the decay: more bandwidth only thins the margins). The margins per joint
    (the loop broken at each plant input, path start) are reported. (An unknown
    payload is the payload estimate's to take over: the linear loop freezes it.)

    Args:
        exp: the experiment (its arm, path, actuator, sensor and options).
        damping: ζ.
        bandwidths: the ω tried [rad/s].
        inertia: the relative inertia error in the robustness check.
        samples: configurations along the path (start, …, end).

    Returns:
        The :class:`GainDesign`.
    """
    from hydroarm.controllers import controller_model

    env = exp.env
    model = controller_model(dataclasses.replace(exp, options=ControllerOptions()))
    reference = trajectories.JointReference(env.nominal_arm(), env.path(), elbow=env.elbow)
    times = np.linspace(0.0, env.duration, max(1, int(samples)))
    configurations = np.array([reference.sample(float(t))[0] for t in times])
    cases = []
    for q in configurations:
        nominal = Linearisation.of(model, q)
        plants = [nominal] + [
            dataclasses.replace(nominal, mass=nominal.mass * (1.0 + s)) for s in (-inertia, inertia)
        ]
        cases.append((nominal, plants))
    n = env.n

    def loop(w: float):
        gains = MRCGains(K_P=(w * w,) * n, K_D=(2.0 * damping * w,) * n)
        settings = LoopSettings.from_experiment(exp.with_gains(mrc=gains))
        radii = [[loop_matrix(p, nom, settings).radius for p in plants] for nom, plants in cases]
        return gains, radii, settings

    results = [(w, *loop(w)) for w in sorted(bandwidths)]
    stable = [r for r in results if max(max(x) for x in r[2]) < 1.0] or results[:1]
    floor = min(max(x[0] for x in r[2]) for r in stable)
    # the lowest bandwidth within DESIGN_RADIUS_TOLERANCE of the best nominal radius
    chosen = next(r for r in stable if max(x[0] for x in r[2]) <= floor + DESIGN_RADIUS_TOLERANCE)
    chosen = (chosen[0], chosen[1], chosen[2], chosen[3])
    w, gains, radii, settings = chosen
    start = cases[0][0]
    margins = []
    for j in range(n):
        A, B, C, D = LoopMap(start, start, settings).matrices(j)
        margins.append(margins_of(control.ss(A, B, -C, -D, settings.period), j))
    m = np.diag(cases[0][0].mass)
    pid = PIDGains(
        K_P=tuple(m * w * w), K_D=tuple(m * 2.0 * damping * w), K_I=tuple(m * w * w / 10.0)
    )
    return GainDesign(
        gains,
        pid,
        w,
        damping,
        max(max(r) for r in radii),
        max(r[0] for r in radii),
        tuple(margins),
        configurations,
    )
