"""Task-space reference trajectories of the paper's §4 and their joint-space references.

Positions are tool-tip positions in the base frame of :mod:`hydroarm.params` (origin
at the foot of joint 1, z up) [m]; velocities [m/s], accelerations [m/s²]; time [s]
from the start of the trajectory.

Two paths, each run once with the same smooth time scaling (:func:`quintic`, zero
velocity and acceleration at both ends):

* :class:`Line` — the paper's straight line of 0.52 m from (0.2, 0.6, 0.5) m to
  (0.5, 0.3, 0.2) m in 10 s (§4.2), :meth:`Line.paper`.
* :class:`Circle` — the paper's circle of diameter 0.4 m "in 3D space" (§4.1), whose
  centre and plane the paper does not give; :meth:`Circle.paper` documents the choice.

:class:`JointReference` turns a task-space trajectory into (q_d, q̇_d, q̈_d). For the
paper's arm by the closed-form inverse kinematics: q̇_d = J⁻¹ṗ and q̈_d =
J⁻¹(p̈ − J̇q̇_d), so that the three are consistent derivatives of one another. For any
other arm (an :class:`~hydroarm.arms.ArmModel`, n joints, position-only) by
:class:`ArmReference`: the posture-optimal inverse kinematics q*(p) — the solution
nearest the ``home`` keyframe along the arm's self-motion (Newton steps
Δq = J⁺e + (I − J⁺J)(q_home − q) from the previous sample) — taken every
:data:`REFERENCE_STEP` seconds and interpolated by a quintic spline whose end
velocities and accelerations are J⁺ṗ and J⁺(p̈ − J̇q̇) (zero for the quintic time
scaling); q̇_d and q̈_d are the spline's derivatives, so the three are exact
derivatives of one another, and J q̇_d = ṗ to the interpolation error (a test holds
it below 1e-6 m/s on the shipped paths). :func:`validate` checks a whole trajectory
against the workspace, the joint limits and the singularities before a run.

Before and after the trajectory (t < 0, t > duration) the reference holds its end
point at rest.

The registry :data:`TRAJECTORIES` (name → :class:`TrajectoryEntry`: the class, its
paper geometry and the units of its geometry fields) is what task files
(``[task] trajectory`` and the ``[task.<name>]`` geometry table), the environment
(:meth:`hydroarm.config.EnvConfig.path`) and sweeps know of trajectories. A new one
is a frozen dataclass with a ``duration`` field and ``sample(t)``, decorated with
:func:`register`.
"""

from __future__ import annotations

import bisect
import dataclasses
import functools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Literal, Protocol

import numpy as np

from hydroarm import kinematics
from hydroarm._checks import StateError, number, vector
from hydroarm.arms import kinematics as arm_kinematics
from hydroarm.arms.model import ArmModel
from hydroarm.kinematics import WorkspaceError
from hydroarm.params import ArmParams, ParameterError
from hydroarm.registry import Registry

Elbow = Literal["up", "down"]

#: The paper's initial task-space position error (x, y, z) [m], §4.2, read as
#: desired − actual; see :func:`initial_joints`.
PAPER_INITIAL_ERROR: tuple[float, float, float] = (0.1, 0.3, 0.25)

#: Default smallest |sin θ₃| accepted by :func:`validate` and :class:`JointReference`
#: (θ₃ = 0 or π, the arm stretched or folded, is singular).
MIN_SIN_ELBOW = 0.05
#: Default smallest distance [m] of the tool tip from the z axis (a singularity of
#: joint 1).
MIN_AXIS_DISTANCE = 0.02
#: A vector this close to unit length (or a dot product this close to 0) is kept as is.
_UNIT_TOLERANCE = 4e-15


class SingularityError(WorkspaceError):
    """A reference point lies at or too near a kinematic singularity."""


def quintic_positions(times: np.ndarray, duration: float) -> np.ndarray:
    """s(t) of :func:`quintic` at many times (N,) [s], bit for bit its values (N,)."""
    t = np.asarray(times, dtype=float)
    if not np.isfinite(t).all():
        raise StateError("time must be finite")
    tau = t / duration
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
    return np.where(t <= 0.0, 0.0, np.where(t >= duration, 1.0, s))


def positions(traj: Trajectory, times: np.ndarray) -> np.ndarray:
    """The points p(t) (N, 3) [m] of ``traj`` at the times (N,) [s], base frame.

    The same values as ``traj.sample(t)[0]`` one time after another; trajectories with
    a ``positions`` method (the line, the circle) compute them at once.
    """
    times = np.asarray(times, dtype=float).reshape(-1)
    many = getattr(traj, "positions", None)
    if many is not None:
        return many(times)
    return np.array([traj.sample(float(t))[0] for t in times], dtype=float).reshape(-1, 3)


def quintic(t: float, duration: float) -> tuple[float, float, float]:
    """The quintic time scaling s(t) = 10τ³ − 15τ⁴ + 6τ⁵, τ = t/duration.

    s goes from 0 to 1 with zero first and second derivatives at both ends; outside
    [0, duration] it is held at 0 or 1.

    Args:
        t: time [s].
        duration: length of the motion [s], > 0.

    Returns:
        (s, ṡ [1/s], s̈ [1/s²]).
    """
    t = number("time", t)
    if t <= 0.0:
        return 0.0, 0.0, 0.0
    if t >= duration:
        return 1.0, 0.0, 0.0
    tau = t / duration
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
    sd = 30.0 * tau**2 * (1.0 - tau) ** 2 / duration
    sdd = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / duration**2
    return float(s), float(sd), float(sdd)


class Trajectory(Protocol):
    """A task-space reference: what :func:`task_reference` and the rest accept."""

    @property
    def duration(self) -> float:
        """Length of the motion [s]."""
        ...

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p, ṗ, p̈) at time t, each (3,) [m, m/s, m/s²]."""
        ...


@dataclass(frozen=True)
class TrajectoryEntry:
    """A registered trajectory.

    Attributes:
        name: its name in task files (``[task] trajectory``, ``[task.<name>]``).
        cls: a frozen dataclass with a ``duration`` field [s] and ``sample(t)``.
        paper: the default geometry (the paper's, or ours where it gives none).
        units: geometry field → unit: the keys of the task file's ``[task.<name>]``
            table (``duration`` is ``[task] duration``).
    """

    name: str
    cls: type
    paper: Callable[[], Any]
    units: Mapping[str, str]

    def default(self, duration: float) -> Any:
        """The default geometry run in ``duration`` [s]."""
        return dataclasses.replace(self.paper(), duration=duration)


#: name → entry, in registration order.
TRAJECTORIES: Registry[TrajectoryEntry] = Registry("trajectory")


def register(name: str, *, units: Mapping[str, str]) -> Callable[[type], type]:
    """A class decorator registering a trajectory class under ``name``.

    The class's ``paper()`` classmethod gives the default geometry.

    Args:
        name: the trajectory's name (a TOML key).
        units: geometry field → unit, the keys settable from a task file.

    Raises:
        ParameterError: the name is taken, or a unit names no field of the class.
    """

    def decorator(cls: type) -> type:
        fields = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(units) - fields)
        if unknown or "duration" in units or "duration" not in fields:
            raise ParameterError(
                f"trajectory {name!r}: geometry fields {sorted(units)} must be fields of "
                f"{cls.__name__} other than its duration"
            )
        TRAJECTORIES.add(name, TrajectoryEntry(name, cls, cls.paper, dict(units)))
        return cls

    return decorator


def get(name: str) -> TrajectoryEntry:
    """The entry of trajectory ``name`` (a ParameterError listing the others if none)."""
    return TRAJECTORIES.get_entry(name)


def names() -> tuple[str, ...]:
    """The registered trajectories' names."""
    return TRAJECTORIES.names()


@register("line", units={"start": "m", "end": "m"})
@dataclass(frozen=True)
class Line:
    """A straight line from ``start`` to ``end`` with the quintic time scaling.

    Attributes:
        start: first point (3,) [m], base frame.
        end: last point (3,) [m], base frame.
        duration: time to go from start to end [s], > 0.
    """

    start: tuple[float, float, float]
    end: tuple[float, float, float]
    duration: float = 10.0

    def __post_init__(self) -> None:
        start, end = (
            vector("start", self.start, 3, ParameterError),
            vector("end", self.end, 3, ParameterError),
        )
        if np.linalg.norm(end - start) == 0.0:
            raise ParameterError("end must differ from start")
        object.__setattr__(self, "start", tuple(float(x) for x in start))
        object.__setattr__(self, "end", tuple(float(x) for x in end))
        object.__setattr__(
            self, "duration", number("duration", self.duration, above=0.0, error=ParameterError)
        )

    @classmethod
    def paper(cls) -> Line:
        """The paper's line (§4.2): (0.2, 0.6, 0.5) → (0.5, 0.3, 0.2) m in 10 s, 0.52 m."""
        return cls((0.2, 0.6, 0.5), (0.5, 0.3, 0.2), 10.0)

    @property
    def length(self) -> float:
        """Length of the line [m]."""
        return float(np.linalg.norm(np.subtract(self.end, self.start)))

    @functools.cached_property
    def _points(self) -> tuple[np.ndarray, np.ndarray]:
        # (start, end − start), made once: sample runs every control period and sample
        return np.array(self.start), np.subtract(self.end, self.start)

    def positions(self, times: np.ndarray) -> np.ndarray:
        """The points p (N, 3) [m] at the times (N,) [s]: :meth:`sample`'s, at once."""
        s = quintic_positions(times, self.duration)[:, None]
        a, d = self._points
        return np.where(s == 1.0, np.array(self.end), a + s * d)

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p, ṗ, p̈) at time t [s], each (3,) [m, m/s, m/s²], base frame."""
        s, sd, sdd = quintic(t, self.duration)
        a, d = self._points
        if s == 1.0:
            return np.array(self.end), np.zeros(3), np.zeros(3)
        return a + s * d, sd * d, sdd * d

    def point(self, t: float) -> np.ndarray:
        """The point p (3,) [m] at time t [s]: :meth:`sample`'s first, no derivatives."""
        s = quintic(t, self.duration)[0]
        if s == 1.0:
            return np.array(self.end)
        a, d = self._points
        return a + s * d


@register(
    "circle",
    units={"centre": "m", "radius": "m", "normal": "-", "revolutions": "-", "start_direction": "-"},
)
@dataclass(frozen=True)
class Circle:
    """A circle in a plane of any orientation, run with the quintic time scaling.

    The point at angle φ is c + r(cos φ·u + sin φ·v), with u the unit vector of the
    plane along ``start_direction`` (its component in the plane), v = n × u, and
    φ = 2π·revolutions·s(t). The motion is counter-clockwise seen from the tip of n.

    Attributes:
        centre: centre c (3,) [m], base frame.
        radius: radius r [m], > 0.
        normal: normal n of the plane (3,), any non-zero length.
        duration: time of the whole motion [s], > 0.
        revolutions: number of turns, > 0.
        start_direction: direction (3,) from the centre towards the first point; its
            component normal to the plane is dropped. Default: +z (the highest point
            of the circle), or +x when the plane is horizontal.
    """

    centre: tuple[float, float, float]
    radius: float
    normal: tuple[float, float, float]
    duration: float = 20.0
    revolutions: float = 1.0
    start_direction: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(
            self,
            "centre",
            tuple(float(x) for x in vector("centre", self.centre, 3, ParameterError)),
        )
        set_(self, "radius", number("radius", self.radius, above=0.0, error=ParameterError))
        # already unit (or orthogonal) vectors are kept bit for bit, so that a circle
        # written out (hydroarm.taskfile.dumps) reads back equal
        n = vector("normal", self.normal, 3, ParameterError)
        if np.linalg.norm(n) == 0.0:
            raise ParameterError("normal must be non-zero")
        if abs(np.linalg.norm(n) - 1.0) > _UNIT_TOLERANCE:
            n = n / np.linalg.norm(n)
        set_(self, "normal", tuple(float(x) for x in n))
        set_(self, "duration", number("duration", self.duration, above=0.0, error=ParameterError))
        set_(
            self,
            "revolutions",
            number("revolutions", self.revolutions, above=0.0, error=ParameterError),
        )
        if self.start_direction is None:
            ref = np.array([0.0, 0.0, 1.0]) if abs(n[2]) < 0.99 else np.array([1.0, 0.0, 0.0])
        else:
            ref = vector("start_direction", self.start_direction, 3, ParameterError)
        u = ref if abs(ref @ n) <= _UNIT_TOLERANCE else ref - (ref @ n) * n
        if np.linalg.norm(u) < 1e-9 * max(1.0, float(np.linalg.norm(ref))):
            raise ParameterError("start_direction must not be parallel to normal")
        if abs(np.linalg.norm(u) - 1.0) > _UNIT_TOLERANCE:
            u = u / np.linalg.norm(u)
        set_(self, "start_direction", tuple(float(x) for x in u))

    @classmethod
    def paper(cls) -> Circle:
        """A circle of diameter 0.4 m in 3-D space (§4.1); centre and plane are ours.

        The paper gives only the diameter. The choice here: centred on the midpoint
        (0.35, 0.45, 0.35) m of the paper's line, in the plane perpendicular to that
        line (normal (1, −1, −1)/√3, a plane tilted against every base axis), starting
        at its highest point c + 0.2·(1, −1, 2)/√6 ≈ (0.432, 0.368, 0.513) m and
        running once round in 20 s (peak speed 0.118 m/s, close to the line's
        0.098 m/s). Every point lies 0.35 to 0.72 m from joint 2, inside the reach
        0.8 m with ≥ 0.078 m to spare, at least 0.37 m from the z axis, with
        |sin θ₃| ≥ 0.77 on the elbow-up branch (far from the stretched and folded
        singularities); the tests check these margins.
        """
        return cls(
            centre=(0.35, 0.45, 0.35),
            radius=0.2,
            normal=(1.0, -1.0, -1.0),
            duration=20.0,
        )

    @property
    def diameter(self) -> float:
        """Diameter 2r [m]."""
        return 2.0 * self.radius

    @property
    def axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The plane's orthonormal frame (u, v, n), each (3,), base frame."""
        u, v, n, _ = self._frame
        return u.copy(), v.copy(), n.copy()

    @functools.cached_property
    def _frame(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        # (u, v, n, c), made once: sample runs every control period and sample
        u, n = np.array(self.start_direction), np.array(self.normal)
        return u, np.cross(n, u), n, np.array(self.centre)

    @property
    def start(self) -> tuple[float, float, float]:
        """First point c + r·u (3,) [m]."""
        p = np.array(self.centre) + self.radius * np.array(self.start_direction)
        return tuple(float(x) for x in p)  # type: ignore[return-value]

    def positions(self, times: np.ndarray) -> np.ndarray:
        """The points p (N, 3) [m] at the times (N,) [s]: :meth:`sample`'s, at once."""
        phi = (2.0 * math.pi * self.revolutions) * quintic_positions(times, self.duration)
        u, v, _, centre = self._frame
        radial = np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * v
        return centre + self.radius * radial

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p, ṗ, p̈) at time t [s], each (3,) [m, m/s, m/s²], base frame."""
        s, sd, sdd = quintic(t, self.duration)
        turn = 2.0 * math.pi * self.revolutions
        phi, phid, phidd = turn * s, turn * sd, turn * sdd
        u, v, _, centre = self._frame
        radial = math.cos(phi) * u + math.sin(phi) * v
        tangent = -math.sin(phi) * u + math.cos(phi) * v
        r = self.radius
        p = centre + r * radial
        return p, r * phid * tangent, r * phidd * tangent - r * phid * phid * radial

    def point(self, t: float) -> np.ndarray:
        """The point p (3,) [m] at time t [s]: :meth:`sample`'s first, no derivatives."""
        phi = (2.0 * math.pi * self.revolutions) * quintic(t, self.duration)[0]
        u, v, _, centre = self._frame
        return centre + self.radius * (math.cos(phi) * u + math.sin(phi) * v)


def task_reference(traj: Trajectory, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Task-space reference of ``traj`` at time t [s].

    Returns:
        (p [m], ṗ [m/s], p̈ [m/s²]), each (3,), base frame.
    """
    return traj.sample(number("time", t))


def _point(p: np.ndarray) -> str:
    return "(" + ", ".join(f"{x:.4g}" for x in p) + ") m"


def _check_singular(
    arm: ArmParams,
    p: np.ndarray,
    q: np.ndarray,
    t: float,
    *,
    min_sin_elbow: float,
    min_axis_distance: float,
) -> None:
    axis = float(np.hypot(p[0], p[1]))
    if axis < min_axis_distance:
        raise SingularityError(
            f"point {_point(p)} at t = {t:.4g} s is {axis:.3g} m from the z axis "
            f"(joint-1 singularity; at least {min_axis_distance:.3g} m required)"
        )
    s3 = abs(math.sin(float(q[2])))
    if s3 < min_sin_elbow:
        raise SingularityError(
            f"point {_point(p)} at t = {t:.4g} s is near the elbow singularity: "
            f"|sin θ₃| = {s3:.3g} < {min_sin_elbow:.3g} (arm stretched or folded)"
        )


class JointReference:
    """Joint-space reference (q_d, q̇_d, q̈_d) of a task-space trajectory.

    Args:
        arm: arm parameters (kinematics only).
        traj: the task-space trajectory.
        elbow: inverse-kinematics branch, "up" (θ₃ ≤ 0) or "down"; see
            :func:`hydroarm.kinematics.inverse`.
        min_sin_elbow: smallest |sin θ₃| accepted.
        min_axis_distance: smallest distance of the tip from the z axis [m].

    :meth:`sample` raises :class:`~hydroarm.kinematics.WorkspaceError` (or its
    subclass :class:`SingularityError`) naming the point and the time when the
    reference leaves the workspace or comes near a singularity.

    Given an :class:`~hydroarm.arms.ArmModel` (any arm) it is an :class:`ArmReference`.
    """

    def __new__(cls, arm: Any, *args: Any, **kwargs: Any) -> JointReference:
        """An :class:`ArmReference` (built once per arm and path) for an ArmModel."""
        if cls is JointReference and isinstance(arm, ArmModel):
            return arm_reference(arm, args[0] if args else kwargs["traj"])
        return super().__new__(cls)

    def positions(self, times: np.ndarray) -> np.ndarray:
        """q_d (N, 3) [rad] at the times (N,) [s] (the episode's record)."""
        points = positions(self.traj, times)
        return kinematics.inverse_batch(self.arm, points, elbow=self.elbow)

    def __init__(
        self,
        arm: ArmParams,
        traj: Trajectory,
        *,
        elbow: Elbow = "up",
        min_sin_elbow: float = MIN_SIN_ELBOW,
        min_axis_distance: float = MIN_AXIS_DISTANCE,
    ) -> None:
        if elbow not in ("up", "down"):
            raise ParameterError(f"elbow must be 'up' or 'down', got {elbow!r}")
        self.arm = arm
        self.traj = traj
        self.elbow: Elbow = elbow
        self.min_sin_elbow = float(min_sin_elbow)
        self.min_axis_distance = float(min_axis_distance)

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d [rad], q̇_d [rad/s], q̈_d [rad/s²]) at time t [s], each (3,)."""
        t = number("time", t)
        p, pd, pdd = self.traj.sample(t)
        try:
            q = kinematics.inverse(self.arm, p, elbow=self.elbow)
        except WorkspaceError as exc:
            raise WorkspaceError(f"at t = {t:.4g} s: {exc}") from exc
        _check_singular(
            self.arm,
            p,
            q,
            t,
            min_sin_elbow=self.min_sin_elbow,
            min_axis_distance=self.min_axis_distance,
        )
        J = kinematics.jacobian(self.arm, q)
        qd = np.linalg.solve(J, pd)
        Jd = kinematics.jacobian_dot(self.arm, q, qd)
        qdd = np.linalg.solve(J, pdd - Jd @ qd)
        return q, qd, qdd


def validate(
    arm: ArmParams | ArmModel,
    traj: Trajectory,
    *,
    samples: int = 401,
    elbow: Elbow = "up",
    margin: float = 0.0,
    min_sin_elbow: float = MIN_SIN_ELBOW,
    min_axis_distance: float = MIN_AXIS_DISTANCE,
) -> None:
    """Check that every point of ``traj`` is reachable and away from singularities.

    ``samples`` evenly spaced times over [0, duration] are checked, in order.

    Args:
        arm: arm parameters.
        traj: the trajectory.
        samples: number of times checked, ≥ 2.
        elbow: inverse-kinematics branch.
        margin: distance [m] every point must keep inside the reachable shell
            |L₂ − L₃| + margin ≤ ρ ≤ L₂ + L₃ − margin, ρ the distance from joint 2.
        min_sin_elbow: smallest |sin θ₃| accepted.
        min_axis_distance: smallest distance from the z axis [m].

    Raises:
        WorkspaceError: naming the first point out of reach (margin included) and
            its time.
        SingularityError: naming the first point too near a singularity.
    """
    if isinstance(arm, ArmModel):  # any arm: its reference's inverse kinematics, checked
        arm_reference(arm, traj)
        return
    if int(samples) < 2:
        raise ParameterError(f"samples must be >= 2, got {samples!r}")
    margin = float(margin)
    if not (math.isfinite(margin) and margin >= 0.0):
        raise ParameterError(f"margin must be >= 0, got {margin!r}")
    L1, L2, L3 = arm.lengths
    lo, hi = abs(L2 - L3) + margin, L2 + L3 - margin
    times = np.linspace(0.0, traj.duration, int(samples))
    try:
        points = positions(traj, times)
    except Exception:  # noqa: BLE001 - the loop below raises it again, in time order
        points = np.zeros((0, 0))
    if _clear_of_limits(arm, points, lo, hi, elbow, min_sin_elbow, min_axis_distance):
        return
    # a point at or near a limit: the checks one point at a time, which name the first
    for t in times:
        p, _, _ = traj.sample(float(t))
        rho = float(np.hypot(np.hypot(p[0], p[1]) - L1, p[2] - arm.d1))
        if not lo <= rho <= hi:
            raise WorkspaceError(
                f"point {_point(p)} at t = {t:.4g} s is out of reach: it is {rho:.4g} m "
                f"from joint 2, the arm reaches from {lo:.4g} to {hi:.4g} m"
                + (f" with a margin of {margin:.3g} m" if margin else "")
            )
        q = kinematics.inverse(arm, p, elbow=elbow)
        _check_singular(
            arm,
            p,
            q,
            float(t),
            min_sin_elbow=min_sin_elbow,
            min_axis_distance=min_axis_distance,
        )


def _clear_of_limits(
    arm: ArmParams,
    points: np.ndarray,
    lo: float,
    hi: float,
    elbow: Elbow,
    min_sin_elbow: float,
    min_axis_distance: float,
) -> bool:
    """Whether every point (N, 3) passes :func:`validate`'s checks with room to spare.

    All points at once (one batched inverse kinematics, not one call per point): the
    episode builds run this on every start. A point within round-off of a limit is
    not clear, so that the point-by-point checks decide it and name it.
    """
    if points.ndim != 2 or points.shape[1] != 3 or not np.isfinite(points).all():
        return False
    room = 1e-9
    L1 = arm.lengths[0]
    axis = np.hypot(points[:, 0], points[:, 1])
    rho = np.hypot(axis - L1, points[:, 2] - arm.d1)
    if not ((rho >= lo + room).all() and (rho <= hi - room).all()):
        return False
    if not (axis >= min_axis_distance + room).all():
        return False
    q = kinematics.inverse_batch(arm, points, elbow=elbow)
    return bool((np.abs(np.sin(q[:, 2])) >= min_sin_elbow + room).all())


def initial_joints(
    arm: ArmParams | ArmModel,
    traj: Trajectory,
    error: tuple[float, float, float] | np.ndarray = PAPER_INITIAL_ERROR,
    *,
    elbow: Elbow = "up",
) -> np.ndarray:
    """Initial joint angles (3,) [rad] with a given initial task-space error.

    The paper (§4.2) gives the initial position errors in x, y, z as 0.1, 0.3 and
    0.25 m without saying which way round. Read as actual − desired, the arm would
    start at (0.2, 0.6, 0.5) + (0.1, 0.3, 0.25) = (0.3, 0.9, 0.75) m, 0.99 m from
    joint 2 and out of its 0.8 m reach. So the error is read as desired − actual: the
    arm starts at p_d(0) − error, (0.1, 0.3, 0.25) m for the paper's line.

    Args:
        arm: arm parameters.
        traj: the trajectory; its point at t = 0 is the desired start.
        error: desired − actual tool-tip position (3,) [m] at t = 0.
        elbow: inverse-kinematics branch.

    Returns:
        Joint angles q(0) (3,) [rad] that put the tool tip at p_d(0) − error.

    Raises:
        WorkspaceError: that point is out of reach.
    """
    err = vector("error", error, 3)
    p0, _, _ = traj.sample(0.0)
    actual = p0 - err
    if isinstance(arm, ArmModel):
        start = arm_reference(arm, traj).sample(0.0)[0]
        try:
            return arm_ik(arm, actual, start, where="initial point p_d(0) − error")
        except WorkspaceError as exc:
            raise WorkspaceError(f"initial point p_d(0) − error: {exc}") from exc
    try:
        return kinematics.inverse(arm, actual, elbow=elbow)
    except WorkspaceError as exc:
        raise WorkspaceError(f"initial point p_d(0) − error: {exc}") from exc


# --- any arm: the posture-optimal inverse kinematics, splined ------------------------

#: time between two inverse-kinematics samples of an :class:`ArmReference` [s]
REFERENCE_STEP = 0.01
#: smallest singular value [m/rad] of the tool Jacobian (3, n) an arm's reference accepts
MIN_SINGULAR_VALUE = 0.01


def arm_ik(
    arm: ArmModel,
    target: np.ndarray,
    start: np.ndarray,
    *,
    where: str = "point",
    tolerance: float = 1e-10,
    iterations: int = 60,
    data: Any = None,
) -> np.ndarray:
    """The posture-optimal joint angles (n,) [rad] putting the tool site at ``target``.

    Newton steps Δq = J⁺e + (I − J⁺J)(q_home − q) from ``start`` (e the position error,
    J⁺ the pseudo-inverse of the tool Jacobian (3, n)): the position converges
    quadratically and, for n > 3, the self-motion to the point nearest ``home``. If
    they do not converge (a far start), ``mink``'s inverse kinematics
    (:func:`hydroarm.arms.kinematics.inverse`, joint limits respected) gives a start
    near ``start`` and Newton runs again.

    Raises:
        WorkspaceError: the point is out of reach, outside the joint limits or at a
            singularity, naming it (``where``).
    """
    import mujoco

    target = vector("target", target, 3)
    home = np.clip(arm.home, arm.joint_range[:, 0], arm.joint_range[:, 1])
    data = mujoco.MjData(arm.model) if data is None else data
    q, J = _newton(arm, data, target, np.asarray(start, dtype=float), home, tolerance, iterations)
    if q is None:
        q0 = arm_kinematics.inverse(arm, target, q0=start, tolerance=1e-6)
        q, J = _newton(arm, data, target, q0, home, tolerance, iterations)
        if q is None:
            raise WorkspaceError(
                f"{where} {_point(target)}: inverse kinematics of arm {arm.name!r} does not "
                "converge (out of reach or at a singularity)"
            )
    lo, hi = arm.joint_range[:, 0], arm.joint_range[:, 1]
    out = np.flatnonzero((q < lo - 1e-9) | (q > hi + 1e-9))
    if out.size:
        k = int(out[0])
        raise WorkspaceError(
            f"{where} {_point(target)} needs joint {arm.joint_names[k]!r} at {q[k]:.4g} rad, "
            f"outside its range [{lo[k]:.4g}, {hi[k]:.4g}] rad"
        )
    sigma = float(np.linalg.svd(J, compute_uv=False)[-1])
    if sigma < MIN_SINGULAR_VALUE:
        raise SingularityError(
            f"{where} {_point(target)} is near a singularity of arm {arm.name!r}: the tool "
            f"Jacobian's smallest singular value is {sigma:.3g} m/rad "
            f"(at least {MIN_SINGULAR_VALUE:g} required)"
        )
    return q


def _newton(
    arm: ArmModel,
    data: Any,
    target: np.ndarray,
    q: np.ndarray,
    home: np.ndarray,
    tolerance: float,
    iterations: int,
) -> tuple[np.ndarray | None, np.ndarray]:
    """Newton's iteration of :func:`arm_ik`: (q or None if not converged, its Jacobian)."""
    import mujoco

    eye = np.eye(arm.n)
    model = arm.model
    J = np.zeros((3, model.nv))
    for _ in range(iterations):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        e = target - data.site_xpos[arm.tool_site_id]
        mujoco.mj_jacSite(model, data, J, None, arm.tool_site_id)
        Jp = np.linalg.pinv(J, rcond=1e-8)
        null = (eye - Jp @ J) @ (home - q)
        if np.linalg.norm(e) < tolerance and np.linalg.norm(null) < 1e3 * tolerance:
            return q, J
        step = Jp @ e + null
        limit = 0.5  # rad: a Newton step no longer than this (far starts)
        size = float(np.max(np.abs(step)))
        q = q + (step if size <= limit else step * (limit / size))
    return None, J


class ArmReference(JointReference):
    """The joint reference of any arm: :class:`JointReference`'s for an ArmModel.

    See the module docstring for the method. Built once per arm and path
    (:func:`arm_reference`); :meth:`sample` evaluates the spline.

    Args:
        arm: the arm.
        traj: the task-space trajectory.
        elbow: unused (the branch is the one nearest the arm's ``home`` keyframe).

    Raises:
        WorkspaceError: a point of the path is out of reach, outside the joint
            limits or near a singularity, naming it and its time.
    """

    def __init__(self, arm: ArmModel, traj: Trajectory, *, elbow: Elbow = "up", **_: Any) -> None:
        import mujoco
        from scipy.interpolate import make_interp_spline

        if getattr(self, "arm", None) is arm and getattr(self, "traj", None) == traj:
            return  # built already (arm_reference)
        self.arm = arm
        self.traj = traj
        self.elbow = elbow
        steps = max(10, math.ceil(traj.duration / REFERENCE_STEP))
        times = np.linspace(0.0, traj.duration, steps + 1)
        q = np.clip(arm.home, arm.joint_range[:, 0], arm.joint_range[:, 1])
        rows = []
        data = mujoco.MjData(arm.model)
        for t in times:
            p = traj.sample(float(t))[0]
            try:
                q = arm_ik(arm, p, q, where=f"at t = {t:.4g} s: point", data=data)
            except WorkspaceError as exc:
                raise type(exc)(f"path of arm {arm.name!r}: {exc}") from exc
            rows.append(q)
        Q = np.array(rows)
        ends = []
        for t, qk in ((0.0, Q[0]), (traj.duration, Q[-1])):
            _, pd, pdd = traj.sample(t)
            J = arm_kinematics.jacobian(arm, qk)
            Jp = np.linalg.pinv(J)
            qd = Jp @ pd
            qdd = Jp @ (pdd - arm_kinematics.jacobian_dot(arm, qk, qd) @ qd)
            ends.append([(1, qd), (2, qdd)])
        self.times = times
        self.knots = Q
        self._spline = make_interp_spline(times, Q, k=5, bc_type=(ends[0], ends[1]))
        # the same spline as one quintic per knot interval (highest power first),
        # evaluated with its two derivatives in one product per sample: scipy's three
        # BSpline calls cost more than the task's whole reference otherwise
        # (the Taylor coefficients of each piece at its left knot, from the spline's
        # own derivatives there)
        self._breaks = times[:-1]
        self._coefficients = np.stack(
            [
                self._spline.derivative(d)(self._breaks) / math.factorial(d)
                if d
                else self._spline(self._breaks)
                for d in range(5, -1, -1)
            ],
            axis=1,
        )  # (m, 6, n)
        # the breaks as floats for the per-sample search (bisect on a numpy array reads
        # each element it compares as a numpy scalar: costlier than the rest)
        self._break_list = self._breaks.tolist()

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d [rad], q̇_d [rad/s], q̈_d [rad/s²]) at time t [s], each (n,).

        Before the start and after the end the reference holds its end point at rest.
        """
        t = number("time", t)
        if t <= 0.0 or t >= self.traj.duration:
            q = self.knots[0] if t <= 0.0 else self.knots[-1]
            return q.copy(), np.zeros(self.arm.n), np.zeros(self.arm.n)
        breaks = self._break_list
        i = min(max(bisect.bisect_right(breaks, t) - 1, 0), len(breaks) - 1)
        h = t - breaks[i]
        h2 = h * h
        # one flat list reshaped, and the product's rows by index: numpy's nested-list
        # parsing and array iteration cost more than the product itself
        powers = np.array([
            h2 * h2 * h, h2 * h2, h2 * h, h2, h, 1.0,
            5.0 * h2 * h2, 4.0 * h2 * h, 3.0 * h2, 2.0 * h, 1.0, 0.0,
            20.0 * h2 * h, 12.0 * h2, 6.0 * h, 2.0, 0.0, 0.0,
        ]).reshape(3, 6)  # fmt: skip
        rows = powers @ self._coefficients[i]
        return rows[0], rows[1], rows[2]

    def positions(self, times: np.ndarray) -> np.ndarray:
        """q_d (N, n) [rad] at the times (N,) [s]."""
        t = np.clip(np.asarray(times, dtype=float), 0.0, self.traj.duration)
        return np.asarray(self._spline(t)).reshape(len(t), self.arm.n)


_REFERENCES: dict[tuple[int, Any], tuple[ArmModel, ArmReference]] = {}


def arm_reference(arm: ArmModel, traj: Trajectory) -> ArmReference:
    """The :class:`ArmReference` of ``arm`` and ``traj``, built once (both frozen)."""
    key = (id(arm), traj)
    hit = _REFERENCES.get(key)
    if hit is not None and hit[0] is arm:
        return hit[1]
    ref = object.__new__(ArmReference)
    ref.__init__(arm, traj)
    _REFERENCES[key] = (arm, ref)
    if len(_REFERENCES) > 32:
        _REFERENCES.pop(next(iter(_REFERENCES)))
    return ref
