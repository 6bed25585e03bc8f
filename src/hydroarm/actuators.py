"""The joint actuators of the paper's §4.1: response delay, efficiency, saturation.

The paper gives, for three identical actuators, "the response delay time is 200 ms,
efficiency is 95%, and saturation limits of the actuators are ±5 Nm", and a controller
update rate of 100 ms. Our reading:

* **Saturation** ±5 N·m is on the motor side. A motor behind a gear of ratio N and
  efficiency η gives the joint the torque τ_joint = η·N·τ_motor, so the joint-side
  limit is ±η·N·5 N·m.
* **Gear ratio**, which the paper does not give. The static joint torques the arm needs
  under water, g(q) of :meth:`hydroarm.dynamics.AnalyticModel.restoring` with the
  paper's masses and volumes (the links are 2.79 kg heavier than the water they
  displace, the 10 kg payload has no buoyancy), are at most, over the whole joint
  space, 21.9 / 5.5 N·m at joints 2 / 3 without payload and 100.4 / 44.7 N·m with the
  10 kg payload (joint 1, about the vertical, needs none). Along the paper's line
  (elbow up) they are at most 11.5 / 5.5 N·m, and 63.2 / 44.7 N·m with the payload.
  A direct drive (N = 1, 4.75 N·m) could not even hold the unloaded arm; N = 21.1 is
  the least that holds the loaded arm anywhere. The default N = 100 gives 475 N·m,
  4.7 times the worst static load, and puts the motor torques of the loaded arm
  tracking the line below 0.7 N·m, in line with the paper's remark that the actuator
  torques do not exceed ±1 N·m after the initial transient.
* **Response delay**, by default a first-order lag of ``time_constant`` 0.2 s (the
  response reaches 63 % of a step after 200 ms), what an electric motor with its
  current loop and gear behaves like. ``dead_time`` reads it as pure dead time
  instead (with ``time_constant = 0``): the command reaches the joint ``dead_time``
  seconds later, unchanged; it must be a whole number of control periods. Both may
  be set at once (a lagging motor behind a dead time); both 0 is an ideal actuator.

Two pieces carry this out:

* :func:`configure_spec` writes the lag, gain and saturation into the three
  ``<motor>`` actuators of the MuJoCo scene, so MuJoCo integrates the lag with the rest
  of the state: ``data.ctrl`` is the motor torque command [N·m] and
  ``data.actuator_force`` the joint torque [N·m].
* :class:`ActuatorDriver` turns the controller's desired joint torque into that motor
  command: division by the gear ratio, clipping to the saturation and, for the
  transport model, the dead time.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import mujoco
import numpy as np

from hydroarm._checks import clip, vector
from hydroarm.params import ParameterError, finite_field
from hydroarm.plant import JOINT_NAMES

#: Default gear ratio (joint speed : motor speed = 1 : 100); see the module docstring.
DEFAULT_GEAR_RATIO = 100.0


def _steps(name: str, value: float, period: float, period_name: str) -> int:
    """value/period as an integer, or a ParameterError naming both."""
    n = value / period
    k = round(n)
    if abs(n - k) > 1e-9 * max(1.0, n):
        raise ParameterError(
            f"{name} = {value!r} s must be a whole multiple of {period_name} = {period!r} s"
        )
    return int(k)


@dataclass(frozen=True)
class ActuatorParams:
    """Characteristics shared by the three joint actuators (paper §4.1).

    Attributes:
        time_constant: the first-order lag's time constant [s], ≥ 0 (0: no lag);
            the paper's 200 ms response delay by default.
        dead_time: the transport delay [s], ≥ 0, a whole multiple of
            ``control_period`` (0: none).
        efficiency: gear efficiency η, 0 < η ≤ 1.
        saturation: motor torque limit [N·m] (motor side), > 0.
        gear_ratio: gear ratio N, > 0; joint torque = η·N·motor torque.
        control_period: time between two commands [s], > 0.
        compensate_efficiency: if True the driver divides the desired joint torque
            by η·N (a drive calibrated for its known efficiency), else by N (the
            efficiency is a loss the controller does not see).
    """

    time_constant: float = 0.2
    dead_time: float = 0.0
    efficiency: float = 0.95
    saturation: float = 5.0
    gear_ratio: float = DEFAULT_GEAR_RATIO
    control_period: float = 0.1
    compensate_efficiency: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.compensate_efficiency, bool):
            raise ParameterError(
                f"compensate_efficiency must be true or false, got {self.compensate_efficiency!r}"
            )

        for name in ("time_constant", "dead_time"):
            if finite_field(self, name) < 0.0:
                raise ParameterError(f"{name} must be >= 0 s, got {getattr(self, name)!r}")
        eff = finite_field(self, "efficiency")
        if not 0.0 < eff <= 1.0:
            raise ParameterError(f"efficiency must be in (0, 1], got {eff!r}")
        for name in ("saturation", "gear_ratio", "control_period"):
            if finite_field(self, name) <= 0.0:
                raise ParameterError(f"{name} must be > 0, got {getattr(self, name)!r}")
        _steps("dead_time", self.dead_time, self.control_period, "control_period")

    @property
    def gain(self) -> float:
        """Joint torque per motor torque, η·N."""
        return self.efficiency * self.gear_ratio

    @property
    def joint_torque_limit(self) -> np.ndarray:
        """Largest joint torque the actuators can give, η·N·saturation, (3,) [N·m]."""
        return np.full(3, self.gain * self.saturation)

    @property
    def command_limit(self) -> float:
        """Desired joint torque [N·m] at which the driver's motor command saturates."""
        scale = self.gain if self.compensate_efficiency else self.gear_ratio
        return scale * self.saturation

    @property
    def dead_time_steps(self) -> int:
        """The dead time in control periods (0 without one)."""
        return _steps("dead_time", self.dead_time, self.control_period, "control_period")


def motor_range(params: ActuatorParams, torque_limits: np.ndarray | None, n: int) -> np.ndarray:
    """The motors' command range (n, 2) [N·m, motor side]: ``ctrlrange`` of each joint.

    ±``saturation`` on every joint, or, for an arm whose file gives its joints'
    torque limits (:attr:`hydroarm.arms.ArmModel.torque_limits`, joint side), those
    limits over the gain η·N (so the joint torque stays within them).
    """
    if torque_limits is None:
        return np.tile([-params.saturation, params.saturation], (n, 1))
    return np.asarray(torque_limits, dtype=float).reshape(n, 2) / params.gain


def add_motors(spec: mujoco.MjSpec, joints: tuple[str, ...]) -> tuple[str, ...]:
    """Add one ``motor`` per joint (``hydroarm/motor/{joint}``) to ``spec``; their names.

    For an arm file without motors: :func:`configure_spec` then sets them up.
    """
    names = []
    for joint in joints:
        name = f"hydroarm/motor/{joint}"
        spec.add_actuator(name=name, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        names.append(name)
    return tuple(names)


def configure_spec(
    spec: mujoco.MjSpec,
    params: ActuatorParams,
    *,
    prefix: str = "",
    actuators: tuple[str, ...] | None = None,
    ranges: np.ndarray | None = None,
) -> mujoco.MjSpec:
    """Rewrite the motors joint1..joint3 of a :func:`hydroarm.plant.build_spec` spec.

    Each becomes: transmission gear 1 on its joint; gain η·N (so
    ``data.actuator_force`` is the joint torque [N·m]); ``ctrlrange`` ±saturation with
    ``ctrllimited`` on (so ``data.ctrl`` is the motor torque [N·m], clamped by MuJoCo
    too); and with ``time_constant`` τ > 0 one activation with first-order dynamics,
    act' = (ctrl − act)/τ, force = η·N·act.
    The lag uses MuJoCo's ``filter`` dynamics under the RK4 integrator (integrated
    with the rest of the state, 4th order) and ``filterexact`` (exact for a control
    held over the step) under the others. The dead time is not MuJoCo's: it is in
    :class:`ActuatorDriver`.

    Args:
        spec: the spec, edited in place.
        params: actuator characteristics.
        prefix: the arm's name prefix ("arm/" on the vehicle of :mod:`hydroarm.uvms`).
        actuators: the motors' names, one per joint in chain order (default the
            paper arm's joint1..joint3, prefixed).
        ranges: each motor's ``ctrlrange`` (n, 2) [N·m] (:func:`motor_range`;
            default ±saturation).

    Returns:
        The same spec, for chaining.
    """
    lag = params.time_constant > 0.0
    rk4 = spec.option.integrator == mujoco.mjtIntegrator.mjINT_RK4
    names = actuators if actuators is not None else tuple(f"{prefix}{j}" for j in JOINT_NAMES)
    if ranges is None:
        ranges = np.tile([-params.saturation, params.saturation], (len(names), 1))
    for name, (lo, hi) in zip(names, ranges, strict=True):
        act = spec.actuator(name)
        if act is None:
            raise ParameterError(f"spec has no actuator named {name!r}")
        act.gear = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        gain = [0.0] * 10
        gain[0] = params.gain
        act.gainprm = gain
        act.biastype = mujoco.mjtBias.mjBIAS_NONE
        act.biasprm = [0.0] * 10
        dyn = [0.0] * 10
        if lag:
            act.dyntype = mujoco.mjtDyn.mjDYN_FILTER if rk4 else mujoco.mjtDyn.mjDYN_FILTEREXACT
            dyn[0] = params.time_constant
        else:
            act.dyntype = mujoco.mjtDyn.mjDYN_NONE
        act.dynprm = dyn
        act.actlimited = mujoco.mjtLimited.mjLIMITED_FALSE
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = [float(lo), float(hi)]
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE
    return spec


class ActuatorDriver:
    """From desired joint torques to motor torque commands, once per control period.

    ``command`` divides the desired joint torque by the gear ratio N (the controller
    knows the gear but not the efficiency loss, which the plant applies) and clips it
    to ±saturation. With a dead time it returns the command issued ``dead_time``
    seconds (``dead_time_steps`` calls) earlier, zero before that; without one it
    returns the new command at once. MuJoCo applies the lag (:func:`configure_spec`).

    Args:
        params: actuator characteristics.
        compensate_efficiency: divide by η·N instead of N; default
            ``params.compensate_efficiency``.
        ranges: the motors' command ranges (n, 2) [N·m] (:func:`motor_range`);
            default ±saturation on the paper arm's three joints.
    """

    def __init__(
        self,
        params: ActuatorParams,
        *,
        compensate_efficiency: bool | None = None,
        ranges: np.ndarray | None = None,
    ) -> None:
        self.params = params
        if compensate_efficiency is None:
            compensate_efficiency = params.compensate_efficiency
        self._scale = params.gain if compensate_efficiency else params.gear_ratio
        if ranges is None:
            ranges = motor_range(params, None, 3)
        self._lo, self._hi = np.asarray(ranges, dtype=float).T.copy()
        # a command is clipped exactly where its clipped value differs from it when
        # every range is ordered (lo <= hi): one comparison instead of three per period
        self._ordered = bool(np.all(self._lo <= self._hi))
        self.n = len(self._lo)
        self._queue: deque[np.ndarray] = deque()
        self._saturated = np.zeros(self.n, dtype=bool)
        self._last = np.zeros(self.n)
        self.reset()

    def reset(self) -> None:
        """Forget past commands: the dead-time line is filled with zeros."""
        self._queue = deque(np.zeros(self.n) for _ in range(self.params.dead_time_steps))
        self._saturated = np.zeros(self.n, dtype=bool)
        self._last = np.zeros(self.n)

    def command(self, joint_torque_desired: np.ndarray) -> np.ndarray:
        """The motor command (n,) [N·m] for ``data.ctrl``.

        Args:
            joint_torque_desired: desired joint torques (n,) [N·m].

        Returns:
            Motor torques (n,) [N·m], within the motors' ranges (±saturation).
        """
        tau = vector("joint_torque_desired", joint_torque_desired, self.n)
        motor = tau / self._scale
        lo, hi = self._lo, self._hi
        last = clip(motor, lo, hi)
        # (motor is not NaN: tau is finite, the scale positive)
        self._saturated = last != motor if self._ordered else (motor < lo) | (motor > hi)
        self._last = last
        if not self._queue:
            return self._last.copy()
        self._queue.append(self._last.copy())
        return self._queue.popleft()

    @property
    def saturated(self) -> np.ndarray:
        """Which joints' last new command (n,) bool was clipped to the saturation."""
        return self._saturated.copy()

    @property
    def last_command(self) -> np.ndarray:
        """The last new (clipped, not yet delayed) motor command (n,) [N·m]."""
        return self._last.copy()
