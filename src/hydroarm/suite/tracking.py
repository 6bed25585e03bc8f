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
import math

import mujoco
import numpy as np
from dm_control.mujoco import wrapper
from dm_control.rl import control
from dm_control.suite import base
from dm_env import specs

from hydroarm import plant, trajectories
from hydroarm.actuators import ActuatorDriver, add_motors, configure_spec
from hydroarm.config import EnvConfig
from hydroarm.currents import OrnsteinUhlenbeck, current_rng
from hydroarm.sensors import JointSensor
from hydroarm.suite.physics import ArmPhysics


class PeriodCurrent:
    """The water current of each control period: the constant one, or a Gauss–Markov one.

    With ``config.current_process`` set, the process (its own generator from the
    episode's seed, :func:`hydroarm.currents.current_rng`) around the constant current
    is sampled once per control period into ``model.opt.wind``, which the passive
    callback reads for every hydrodynamic record (the arm's links, and on a vehicle
    the vehicle's hull too); without it ``opt.wind`` keeps the constant current the
    model was built with.

    Args:
        config: the environment configuration (its current, process and period).
    """

    def __init__(self, config: EnvConfig) -> None:
        self.process: OrnsteinUhlenbeck | None = (
            None
            if config.current_process is None
            else config.current_process.process(
                config.current.velocity(), config.control_period, current_rng(config.seed)
            )
        )

    def reset(self, physics: ArmPhysics) -> None:
        """Start an episode: u_0 into ``model.opt.wind`` (stationary draw or the mean)."""
        if self.process is not None:
            physics.model.opt.wind[:] = self.process.reset()

    def before_step(self, physics: ArmPhysics) -> None:
        """This period's u_k into ``model.opt.wind``; the process advances to u_{k+1}."""
        if self.process is not None:
            physics.model.opt.wind[:] = self.process.value
            self.process.step()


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
        self.n = config.n
        if config.is_paper_arm:
            self.driver = ActuatorDriver(config.actuator)
        else:
            self.driver = ActuatorDriver(config.actuator, ranges=config.motor_ranges())
        self.sensor = JointSensor(config.sensor, rng, n=self.n)
        self._limit = config.command_limit()
        self.current = PeriodCurrent(config)

    def initialize_episode(self, physics: ArmPhysics) -> None:
        """Start at q0 at rest, actuators idle, sensor primed with q0."""
        with physics.reset_context():
            physics.data.qpos[:] = self.q0
            physics.data.qvel[:] = 0.0
            physics.data.act[:] = 0.0
            physics.data.ctrl[:] = 0.0
        self.driver.reset()
        self.sensor.reset(self.q0)
        self.current.reset(physics)

    def action_spec(self, physics: ArmPhysics) -> specs.BoundedArray:
        """Desired joint torques (n,) [N·m]."""
        lim = np.broadcast_to(np.asarray(self._limit, dtype=float), (self.n,)).copy()
        return specs.BoundedArray((self.n,), np.float64, -lim, lim, name="joint_torque")

    def observation_spec(self, physics: ArmPhysics) -> collections.OrderedDict:
        """Specs of the observation dict (see the module docstring)."""
        obs = collections.OrderedDict(time=specs.Array((), np.float64, name="time"))
        for key in ("joint_pos", "q_ref", "qd_ref", "qdd_ref"):
            obs[key] = specs.Array((self.n,), np.float64, name=key)
        obs["p_ref"] = specs.Array((3,), np.float64, name="p_ref")
        return obs

    def before_step(self, action: np.ndarray, physics: ArmPhysics) -> None:
        """Turn the desired joint torques into motor commands (held over the period).

        With a current process, the current u_k of this period goes into
        ``model.opt.wind`` and the process advances to u_{k+1}.
        """
        physics.set_control(self.driver.command(np.asarray(action, dtype=float)))
        self.current.before_step(physics)

    def get_observation(self, physics: ArmPhysics) -> collections.OrderedDict:
        """One sensor sample and the reference at the current time."""
        return arm_observation(self, physics)

    def get_reward(self, physics: ArmPhysics) -> float:
        """−‖p_ref − p‖ [m] at the current time."""
        t = min(float(physics.data.time), self.config.duration)
        gap = desired_point(self, t) - physics.tool_position()
        return -math.sqrt(gap.dot(gap))  # np.linalg.norm's own sum and root, unwrapped


def desired_point(task: base.Task, t: float) -> np.ndarray:
    """The desired tool position p_ref (3,) [m] at time t [s] (already clamped to the end).

    The task's trajectory sampled once per time: a step's reward and its observation
    both need it at the same instant. The caller must not change the array.
    """
    traj = task.reference.traj  # type: ignore[attr-defined]
    memo = task.__dict__.get("_desired_point")
    if memo is not None and memo[0] == t and memo[1] is traj:
        return memo[2]
    # a trajectory's point alone where it has one (the line's, the circle's): sample's
    # derivatives are not needed here
    point = getattr(traj, "point", None)
    p_ref = traj.sample(t)[0] if point is None else point(t)
    task._desired_point = (t, traj, p_ref)  # type: ignore[attr-defined]
    return p_ref


def arm_observation(task: base.Task, physics: ArmPhysics) -> collections.OrderedDict:
    """The arm's observations now: one joint-sensor sample and the reference.

    For a task with ``reference``, ``sensor`` and ``config`` (:class:`TrackingTask`,
    and the vehicle's task of :mod:`hydroarm.uvms.task`); keys in the module docstring.
    """
    t = float(physics.data.time)
    t_ref = min(t, task.config.duration)  # type: ignore[attr-defined]
    q_ref, qd_ref, qdd_ref = task.reference.sample(t_ref)  # type: ignore[attr-defined]
    p_ref = desired_point(task, t_ref).copy()
    obs = collections.OrderedDict()
    obs["time"] = np.array(t)
    obs["joint_pos"] = task.sensor.measure(physics.joint_angles())  # type: ignore[attr-defined]
    obs["q_ref"], obs["qd_ref"], obs["qdd_ref"] = q_ref, qd_ref, qdd_ref
    obs["p_ref"] = p_ref
    return obs


def episode_start(
    config: EnvConfig,
) -> tuple[np.random.Generator, trajectories.JointReference, np.ndarray]:
    """The episode's generator (seeded), joint reference and initial joint angles (n,).

    Raises:
        WorkspaceError: the trajectory or the initial point is out of reach.
    """
    rng = np.random.default_rng(config.seed)
    traj = config.path()
    nominal = config.nominal_arm()
    trajectories.validate(nominal, traj, elbow=config.elbow)
    reference = trajectories.JointReference(nominal, traj, elbow=config.elbow)
    q0 = trajectories.initial_joints(nominal, traj, config.initial_error, elbow=config.elbow)
    return rng, reference, q0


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
    rng, reference, q0 = episode_start(config)
    arm = config.plant_arm(rng)
    if config.is_paper_arm:
        edits: tuple = (lambda spec: configure_spec(spec, config.actuator), *extra_spec_edits)
    else:
        edits = (lambda spec: arm_readouts(spec, config), *extra_spec_edits)
    water = config.water()

    def build() -> mujoco.MjModel:
        return plant.build_model(
            arm, water, mode=config.mode, timestep=config.timestep, edit_spec=edits
        )

    # the model is these inputs' (any arm's: its file's, unchanged, an object per file
    # and process, whose readouts depend on it and the actuator alone)
    if not extra_spec_edits and (config.is_paper_arm or arm is config.arm_model()):
        model = plant.compiled(
            ("plant", arm, water, config.mode, config.timestep, config.actuator), build
        )
    else:
        model = build()
    physics = ArmPhysics.from_model(wrapper.MjModel(model))
    if not config.is_paper_arm:
        physics.for_arm(arm.joint_names, arm.tool_site, motor_names(config))
    task = TrackingTask(config, reference, q0, rng)
    env = control.Environment(
        physics,
        task,
        time_limit=config.duration,
        control_timestep=config.control_period,
    )
    return env, task


#: the sensors :func:`arm_readouts` adds to any arm's plant (what the record reads)
TOOL_SENSOR = "hydroarm/tool_pos"


def torque_sensor(motor: str) -> str:
    """The name of the joint-torque sensor :func:`arm_readouts` adds for ``motor``."""
    return f"hydroarm/torque/{motor}"


def motor_names(config: EnvConfig) -> tuple[str, ...]:
    """Each joint's motor in the plant of ``config``'s arm (the file's, or added ones)."""
    arm = config.arm_model()
    if arm.motors is not None:
        return arm.motors
    return tuple(f"hydroarm/motor/{j}" for j in arm.joint_names)


def arm_readouts(spec: object, config: EnvConfig) -> None:
    """Any arm's plant edits: its motors set up, the record's sensors added.

    The file's motors (or one per joint, :func:`hydroarm.actuators.add_motors`) get
    the actuator model (:func:`hydroarm.actuators.configure_spec`, each motor's range
    :meth:`~hydroarm.config.EnvConfig.motor_ranges`); a ``framepos`` sensor of the
    tool site (:data:`TOOL_SENSOR`) and one ``actuatorfrc`` per motor
    (:func:`torque_sensor`) are added for the episode's record.
    """
    import mujoco

    arm = config.arm_model()
    names = arm.motors if arm.motors is not None else add_motors(spec, arm.joint_names)
    configure_spec(spec, config.actuator, actuators=names, ranges=config.motor_ranges())
    spec.add_sensor(  # type: ignore[attr-defined]
        name=TOOL_SENSOR,
        type=mujoco.mjtSensor.mjSENS_FRAMEPOS,
        objtype=mujoco.mjtObj.mjOBJ_SITE,
        objname=arm.tool_site,
    )
    for motor in names:
        spec.add_sensor(  # type: ignore[attr-defined]
            name=torque_sensor(motor),
            type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
            objtype=mujoco.mjtObj.mjOBJ_ACTUATOR,
            objname=motor,
        )
