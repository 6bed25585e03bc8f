"""The tracking tasks: follow the paper's line or circle with the tool tip.

The dm_control split: :class:`~hydroarm.suite.physics.ArmPhysics` is the plant with
named readouts; :class:`TrackingTask` applies actuator commands and returns the
sensor's observations and the reward; ``control.Environment`` owns timing and the
episode. Controllers sit outside as policies on the observations.

Observations (an ``OrderedDict``, all float64, shape (3,) unless stated):

| key | unit | what |
| --- | --- | --- |
| ``time`` | s | () simulated time at the sample |
| ``joint_pos`` | rad | measured joint angles (sensor: latency or lag, noise) |
| ``q_ref``, ``qd_ref``, ``qdd_ref`` | rad, rad/s, rad/s² | joint reference at ``time`` |
| ``p_ref`` | m | desired tool-tip position, base frame |

Action: the desired joint torques (3,) [N·m], bounded by gear ratio × motor
saturation; the actuator driver turns them into motor commands (see
:mod:`hydroarm.actuators`). Reward: minus the task-space tracking error
−‖p_ref − p‖ [m] of the true tool tip.
"""

from __future__ import annotations

import collections
import dataclasses
import math
from typing import Literal

import mujoco
import numpy as np
from dm_control.mujoco import wrapper
from dm_control.rl import control
from dm_control.suite import base
from dm_env import specs

from hydroarm import plant, trajectories
from hydroarm.actuators import ActuatorDriver, ActuatorParams, configure_spec
from hydroarm.currents import GaussMarkovCurrent, current_rng
from hydroarm.params import ArmParams, ParameterError, Water, current_from_angles, perturb
from hydroarm.sensors import JointSensor, SensorParams
from hydroarm.suite.physics import ArmPhysics

TASKS = ("line", "circle")
CONDITIONS = ("ideal", "disturbed")


@dataclasses.dataclass(frozen=True)
class CurrentConfig:
    """A constant current: speed [m/s], side-slip and attack angles [deg].

    See :func:`hydroarm.params.current_from_angles` for the convention.
    """

    speed: float = 0.0
    sideslip: float = 0.0
    attack: float = 0.0

    def velocity(self) -> tuple[float, float, float]:
        """The current velocity (3,) [m/s] in the base frame."""
        return current_from_angles(
            self.speed, sideslip=math.radians(self.sideslip), attack=math.radians(self.attack)
        )


@dataclasses.dataclass(frozen=True)
class EnvConfig:
    """Everything that defines a tracking environment (not the controller).

    Attributes:
        task: "line" or "circle" (the paper's, see :mod:`hydroarm.trajectories`).
        duration: episode length [s]; also the trajectory's duration.
        elbow: inverse-kinematics branch of the reference.
        initial_error: desired − actual tool-tip position at t = 0 [m].
        seed: seed of the one generator for plant uncertainty and sensor noise.
        mode: plant hydrodynamics mode ("paper", "mujoco", "none").
        timestep: plant timestep [s].
        uncertainty: relative parameter uncertainty of the plant only (0.1 = 10 %).
        payload: payload mass at the tool tip [kg] (0 for none).
        current: the water current (the mean current if ``current_process`` is set).
        current_process: a Gauss–Markov fluctuation of the current around ``current``,
            sampled once per control period (None: the constant current).
        actuator: actuator characteristics; its control_period is the control period.
        sensor: joint sensor characteristics.
        record_every: plant steps between recorded samples (for metrics and plots).
    """

    task: Literal["line", "circle"] = "line"
    duration: float = 10.0
    elbow: Literal["up", "down"] = "up"
    initial_error: tuple[float, float, float] = trajectories.PAPER_INITIAL_ERROR
    seed: int = 0
    mode: plant.Mode = "paper"
    timestep: float = 0.001
    uncertainty: float = 0.0
    payload: float = 0.0
    current: CurrentConfig = CurrentConfig()
    actuator: ActuatorParams = ActuatorParams()
    sensor: SensorParams = SensorParams()
    record_every: int = 10
    current_process: GaussMarkovCurrent | None = None

    def __post_init__(self) -> None:
        if self.task not in TASKS:
            raise ParameterError(f"task must be one of {TASKS}, got {self.task!r}")
        if self.mode not in plant.MODES:
            raise ParameterError(f"mode must be one of {plant.MODES}, got {self.mode!r}")
        if self.elbow not in ("up", "down"):
            raise ParameterError(f"elbow must be 'up' or 'down', got {self.elbow!r}")
        for name in ("duration", "timestep"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ParameterError(f"{name} must be > 0, got {value!r}")
        if self.payload < 0:
            raise ParameterError(f"payload must be >= 0 kg, got {self.payload!r}")
        period = self.actuator.control_period
        if abs(self.sensor.period - period) > 1e-12:
            raise ParameterError(
                f"sensor.period ({self.sensor.period} s) must equal the control period "
                f"actuator.control_period ({period} s)"
            )
        steps = period / self.timestep
        if abs(steps - round(steps)) > 1e-9 or round(steps) < 1:
            raise ParameterError(
                f"the control period {period} s must be a whole number of plant "
                f"timesteps ({self.timestep} s)"
            )
        if self.record_every < 1 or round(steps) % self.record_every:
            raise ParameterError(
                f"record_every ({self.record_every}) must divide the {round(steps)} plant "
                "steps of a control period"
            )

    @classmethod
    def preset(cls, task: str, condition: str) -> EnvConfig:
        """The paper's §4.2 settings for ``task`` in the ``condition``.

        ideal: the controller's model equals the plant (mode ``paper``), no
        uncertainty, no payload, no current, no sensor noise. disturbed: the
        realistic plant (mode ``mujoco``), 10 % parameter uncertainty, a 10 kg
        payload, a 0.5 m/s current with side slip and angle of attack 45°, sensor
        noise N(0.01, 0.01²) rad. Actuator and sensor dynamics are on in both.
        """
        if condition not in CONDITIONS:
            raise ParameterError(f"condition must be one of {CONDITIONS}, got {condition!r}")
        if condition == "ideal":
            return cls(task=task, mode="paper", sensor=SensorParams(noise_mean=0.0, noise_std=0.0))
        return cls(
            task=task,
            mode="mujoco",
            uncertainty=0.1,
            payload=10.0,
            current=CurrentConfig(speed=0.5, sideslip=45.0, attack=45.0),
            sensor=SensorParams(noise_mean=0.01, noise_std=0.01),
        )

    @property
    def control_period(self) -> float:
        """Controller update period [s]."""
        return self.actuator.control_period

    def trajectory(self) -> trajectories.Trajectory:
        """The task-space trajectory, scaled to ``duration``."""
        if self.task == "line":
            return dataclasses.replace(trajectories.Line.paper(), duration=self.duration)
        return dataclasses.replace(trajectories.Circle.paper(), duration=self.duration)

    def nominal_arm(self) -> ArmParams:
        """The arm as the controller knows it: the paper's, no payload."""
        return ArmParams.paper()

    def plant_arm(self, rng: np.random.Generator) -> ArmParams:
        """The plant's arm: payload added, parameters perturbed with ``rng``."""
        arm = ArmParams.paper(payload=self.payload if self.payload > 0 else None)
        if self.uncertainty > 0:
            arm = perturb(arm, rel=self.uncertainty, rng=rng)
        return arm

    def water(self) -> Water:
        """The plant's water, with the current."""
        return Water(current=self.current.velocity())


class TrackingTask(base.Task):
    """Follow a task-space trajectory; see the module docstring for specs and reward.

    Args:
        config: the environment configuration.
        reference: the joint reference (inverse kinematics of the trajectory).
        q0: initial joint angles (3,) [rad].
        rng: the generator for sensor noise.
    """

    def __init__(
        self,
        config: EnvConfig,
        reference: trajectories.JointReference,
        q0: np.ndarray,
        rng: np.random.Generator,
    ) -> None:
        super().__init__(random=np.random.RandomState(config.seed))
        self.config = config
        self.reference = reference
        self.q0 = np.array(q0, dtype=float)
        self.driver = ActuatorDriver(config.actuator)
        self.sensor = JointSensor(config.sensor, rng)
        self._limit = config.actuator.command_limit
        self._current = (
            None
            if config.current_process is None
            else config.current_process.process(
                config.current.velocity(), config.control_period, current_rng(config.seed)
            )
        )

    def initialize_episode(self, physics: ArmPhysics) -> None:
        """Start at q0 at rest, actuators idle, sensor primed with q0."""
        with physics.reset_context():
            physics.data.qpos[:] = self.q0
            physics.data.qvel[:] = 0.0
            physics.data.act[:] = 0.0
            physics.data.ctrl[:] = 0.0
        self.driver.reset()
        self.sensor.reset(self.q0)
        if self._current is not None:
            physics.model.opt.wind[:] = self._current.reset()

    def action_spec(self, physics: ArmPhysics) -> specs.BoundedArray:
        """Desired joint torques (3,) [N·m]."""
        lim = np.full(3, self._limit)
        return specs.BoundedArray((3,), np.float64, -lim, lim, name="joint_torque")

    def observation_spec(self, physics: ArmPhysics) -> collections.OrderedDict:
        """Specs of the observation dict (see the module docstring)."""
        obs = collections.OrderedDict(time=specs.Array((), np.float64, name="time"))
        for key in ("joint_pos", "q_ref", "qd_ref", "qdd_ref", "p_ref"):
            obs[key] = specs.Array((3,), np.float64, name=key)
        return obs

    def before_step(self, action: np.ndarray, physics: ArmPhysics) -> None:
        """Turn the desired joint torques into motor commands (held over the period).

        With a current process, the current u_k of this period goes into
        ``model.opt.wind`` and the process advances to u_{k+1}.
        """
        physics.set_control(self.driver.command(np.asarray(action, dtype=float)))
        if self._current is not None:
            physics.model.opt.wind[:] = self._current.value
            self._current.step()

    def get_observation(self, physics: ArmPhysics) -> collections.OrderedDict:
        """One sensor sample and the reference at the current time."""
        t = float(physics.data.time)
        q_ref, qd_ref, qdd_ref = self.reference.sample(min(t, self.config.duration))
        p_ref, _, _ = self.reference.traj.sample(min(t, self.config.duration))
        obs = collections.OrderedDict()
        obs["time"] = np.array(t)
        obs["joint_pos"] = self.sensor.measure(physics.joint_angles())
        obs["q_ref"], obs["qd_ref"], obs["qdd_ref"] = q_ref, qd_ref, qdd_ref
        obs["p_ref"] = p_ref
        return obs

    def get_reward(self, physics: ArmPhysics) -> float:
        """−‖p_ref − p‖ [m] at the current time."""
        t = min(float(physics.data.time), self.config.duration)
        p_ref, _, _ = self.reference.traj.sample(t)
        return -float(np.linalg.norm(p_ref - physics.tool_position()))


def build_environment(
    config: EnvConfig, *, extra_spec_edits: tuple = ()
) -> tuple[control.Environment, TrackingTask]:
    """Build the dm_control environment for ``config``.

    The one generator, seeded with ``config.seed``, draws the plant's parameter
    uncertainty first and then every sensor noise sample.

    Args:
        config: the environment configuration.
        extra_spec_edits: more ``MjSpec`` edits (e.g. path markers for video).

    Returns:
        The environment and its task.

    Raises:
        WorkspaceError: the trajectory or the initial point is out of reach.
    """
    rng = np.random.default_rng(config.seed)
    traj = config.trajectory()
    nominal = config.nominal_arm()
    trajectories.validate(nominal, traj, elbow=config.elbow)
    reference = trajectories.JointReference(nominal, traj, elbow=config.elbow)
    q0 = trajectories.initial_joints(nominal, traj, config.initial_error, elbow=config.elbow)
    arm = config.plant_arm(rng)
    model = plant.build_model(
        arm,
        config.water(),
        mode=config.mode,
        timestep=config.timestep,
        edit_spec=(lambda spec: configure_spec(spec, config.actuator), *extra_spec_edits),
    )
    physics = ArmPhysics.from_model(wrapper.MjModel(model))
    task = TrackingTask(config, reference, q0, rng)
    env = control.Environment(
        physics,
        task,
        time_limit=config.duration,
        control_timestep=config.control_period,
    )
    return env, task


def check_model_is_hydroarm(model: mujoco.MjModel) -> None:
    """Raise if ``model`` lacks the hydroarm numeric (built elsewhere)."""
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, plant.NUMERIC_NAME) < 0:
        raise ValueError("not a hydroarm plant model")
