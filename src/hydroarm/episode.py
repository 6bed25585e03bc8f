"""Run one closed-loop episode: a policy on a tracking environment → an :class:`Episode`.

:func:`run_periods` is the episode loop of any base, the arm's fixed one and a
vehicle (:mod:`hydroarm.uvms.episode`): reset, then per control period observe, act,
step and record, with the divergence checks below and the finite part of the record
kept. What each base's policy is and what it records per period is its
:class:`Recorder`; :func:`run_episode` is the fixed base's.

The plant advances between controller updates in one native call; the policy, its
observer and the sensor run once per control period. The record has two rates:
the plant's state every ``EnvConfig.record_every`` steps (10 ms by default), and
the controller's quantities at each control instant.

An episode diverges when the plant's state becomes non-finite, MuJoCo reports an
instability or a warning (dm_control's ``PhysicsError``), or the controller's state
becomes non-finite (a :class:`hydroarm._checks.NonFiniteError` from its observer, or
non-finite torques). :func:`run_episode` then raises :class:`DivergedError` with the
time, the cause and the record of the finite part (the plant's rows up to the
start of the period that failed, so at least the initial state). A torque or estimate of the wrong
kind (None, a string, a wrong shape: a plugin's bug) is a
:class:`hydroarm.controllers.ControllerOutputError` naming the controller and its
plugin; any other exception is a bug and propagates as it is.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Protocol

import mujoco
import numpy as np
from dm_control.rl.control import PhysicsError

from hydroarm import kinematics, plant, trajectories
from hydroarm._checks import NonFiniteError, all_finite
from hydroarm.config import EnvConfig
from hydroarm.controllers import Policy, checked_estimate, checked_torque
from hydroarm.suite.tracking import TOOL_SENSOR, build_environment, motor_names, torque_sensor


class DivergedError(RuntimeError):
    """The episode diverged: a non-finite plant or controller state, a MuJoCo instability.

    Args:
        message: what happened, with the time.
        time: simulated time of the divergence [s] (NaN if unknown).
        cause: the cause in words.
        episode: the record of the finite part (None if not available).
        model: the compiled plant model (for rendering the finite part).

    Attributes:
        time, cause, episode, model: as given.
    """

    def __init__(
        self,
        message: str,
        *,
        time: float = float("nan"),
        cause: str = "",
        episode: Episode | None = None,
        model: object = None,
    ) -> None:
        super().__init__(message)
        self.time = time
        self.cause = cause or message
        self.episode = episode
        self.model = model


class Divergence(Exception):
    """Ends the episode loop (:func:`run_periods`); becomes a :class:`DivergedError`.

    Args:
        time: simulated time of the divergence [s].
        cause: the cause in words.
    """

    def __init__(self, time: float, cause: str) -> None:
        super().__init__(cause)
        self.time = time
        self.cause = cause


@dataclasses.dataclass(frozen=True)
class Episode:
    """What one episode recorded: float64 arrays of N samples, K instants, n joints.

    N fine samples, K control instants, n the arm's joints (3 for the paper's).

    Attributes:
        time: (N,) fine sample times [s].
        q: (N, n) true joint angles [rad].
        qd: (N, n) true joint velocities [rad/s].
        q_des: (N, n) joint reference [rad].
        p: (N, 3) true tool-tip position [m], base frame.
        p_des: (N, 3) desired tool-tip position [m], base frame.
        torque: (N, n) joint torques the actuators applied [N·m].
        motor: (N, n) motor torque commands in force [N·m, motor side].
        control_time: (K,) control instants [s].
        q_meas: (K, n) sensor readings [rad].
        q_hat: (K, n) observer estimates q̂ [rad].
        qd_hat: (K, n) observer estimates q̂̇ [rad/s].
        q_true_control: (K, n) true joint angles at the control instants [rad].
        command: (K, n) desired joint torques the policy returned [N·m].
        motor_command: (K, n) motor commands sent [N·m].
        saturated: (K, n) whether each motor command was clipped.
        reward: (K,) rewards.
        current: (K, 3) the water current over each control period [m/s, world frame]
            (``model.opt.wind`` while the plant ran it: constant, or the fluctuating
            current's value of that period). Empty in records made without it.
    """

    time: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_des: np.ndarray
    p: np.ndarray
    p_des: np.ndarray
    torque: np.ndarray
    motor: np.ndarray
    control_time: np.ndarray
    q_meas: np.ndarray
    q_hat: np.ndarray
    qd_hat: np.ndarray
    q_true_control: np.ndarray
    command: np.ndarray
    motor_command: np.ndarray
    saturated: np.ndarray
    reward: np.ndarray
    current: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 3)))

    def arrays(self) -> dict[str, np.ndarray]:
        """All fields by name (for ``numpy.savez``)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


class Recorder(Protocol):
    """What one base (an arm on a fixed base, on a vehicle) does and records per period.

    :func:`run_periods` runs the loop; a recorder calls the policy, says what of its
    output is non-finite, and keeps its base's quantities in :attr:`ctl` (one list per
    key, one entry per control period).

    Attributes:
        ctl: key → the per-period values recorded so far.
    """

    ctl: dict[str, list]

    def reset(self, observation: dict) -> None:
        """Reset the policy on the episode's first observation."""

    def act(self, observation: dict) -> np.ndarray:
        """The policy's action; may raise :class:`hydroarm._checks.NonFiniteError`."""

    def nonfinite(self, action: np.ndarray) -> str | None:
        """A description of the non-finite output of this period's policy, or None."""

    def before_step(self, observation: dict, action: np.ndarray) -> None:
        """Record what is known before the plant runs the action."""

    def after_step(self, ts: object) -> None:
        """Record what the plant's period ended with (its time step ``ts``)."""


@dataclasses.dataclass(frozen=True)
class Periods:
    """What :func:`run_periods` leaves: the plant's record, the recorder's, the failure.

    Attributes:
        rec: the plant's rows (time, qpos, qvel, sensordata); of a diverged episode the
            finite part, ending at the start of the period that failed.
        ctl: the recorder's lists, cut to the periods every key has.
        model: the compiled plant model.
        failure: the divergence that ended the episode (None: it ran to its end).
    """

    rec: np.ndarray
    ctl: dict[str, list]
    model: mujoco.MjModel
    failure: Divergence | None

    def diverged(self, episode: object, prefix: str = "") -> DivergedError:
        """The :class:`DivergedError` of :attr:`failure` carrying ``episode``, its record."""
        failure = self.failure
        assert failure is not None
        return DivergedError(
            f"{prefix}diverged at t = {failure.time:.3f} s: {failure.cause}",
            time=failure.time,
            cause=failure.cause,
            episode=episode,
            model=self.model,
        )


def run_periods(
    env: object,
    recorder: Recorder,
    record_every: int,
    *,
    progress: Callable[[int], None] | None = None,
) -> Periods:
    """The episode loop of any base: reset, then per control period observe, act, step, record.

    The plant records every ``record_every`` steps. The episode ends at the
    environment's last step, or where it diverges (see the module docstring): the
    controller's state or output becomes non-finite, MuJoCo reports an unstable plant,
    the plant's state becomes non-finite or MuJoCo warns. The environment is closed.

    Args:
        env: the dm_control environment (its physics an ``ArmPhysics`` or a UVMS one).
        recorder: the base's policy and record.
        record_every: plant steps between recorded rows.
        progress: called with 1 after each control period.

    Returns:
        The records and the divergence if any (:class:`Periods`).
    """
    physics = env.physics  # type: ignore[attr-defined]
    failure: Divergence | None = None
    last_row = None
    try:
        ts = env.reset()  # type: ignore[attr-defined]
        physics.start_recording(record_every)
        recorder.reset(ts.observation)
        watch = _PlantWatch(physics)
        try:
            while not ts.last():
                obs = ts.observation
                t_obs = float(obs["time"])
                last_row = watch.keep_row()
                try:
                    action = recorder.act(obs)
                except NonFiniteError as exc:
                    raise Divergence(
                        t_obs, f"the controller's state became non-finite: {exc}"
                    ) from exc
                bad = recorder.nonfinite(action)
                if bad is not None:
                    raise Divergence(t_obs, f"the controller returned non-finite values: {bad}")
                recorder.before_step(obs, action)
                try:
                    ts = env.step(action)  # type: ignore[attr-defined]
                except PhysicsError as exc:
                    raise Divergence(t_obs, f"MuJoCo reported an unstable plant: {exc}") from exc
                recorder.after_step(ts)
                watch.check()
                if progress is not None:
                    progress(1)
        except Divergence as exc:
            failure = exc
        rec = physics.records()
        model = physics.model.ptr
    finally:
        env.close()  # type: ignore[attr-defined]
    if failure is not None:
        last_row = None if last_row is None else last_row.copy()
        rec = rec[: finite_rows(rec)]
        # the records of the period that failed are lost: end on its (finite) start, so
        # that an episode failing in its first period still has its initial state
        if last_row is not None and (len(rec) == 0 or rec[-1, 0] < last_row[0] - 1e-12):
            rec = np.vstack([rec, last_row[None]])
    k = min(len(v) for v in recorder.ctl.values())
    ctl = {key: v[:k] for key, v in recorder.ctl.items()}
    return Periods(rec=rec, ctl=ctl, model=model, failure=failure)


class _ArmRecorder:
    """The arm on a fixed base: torques and the observer's estimate each period."""

    def __init__(self, config: EnvConfig, policy: Policy, physics: object, task: object):
        self.n = config.n
        self.policy = policy
        self.physics = physics
        self.task = task
        self.q_hat: np.ndarray = np.zeros(0)
        self.ctl: dict[str, list] = {
            k: []
            for k in (
                "control_time",
                "q_meas",
                "q_hat",
                "qd_hat",
                "q_true_control",
                "command",
                "motor_command",
                "saturated",
                "reward",
                "current",
            )
        }

    def reset(self, observation: dict) -> None:
        self.policy.reset(observation)
        # the current's array itself (the period's current is written into it in place):
        # dm_control's wrapper makes a new view at each read
        self.wind = self.physics.model.ptr.opt.wind  # type: ignore[attr-defined]
        self.driver = self.task.driver  # type: ignore[attr-defined]

    def act(self, observation: dict) -> np.ndarray:
        action = checked_torque(self.policy, self.policy(observation), self.n)
        self.q_hat, self.qd_hat = checked_estimate(self.policy, self.n)
        return action

    def nonfinite(self, action: np.ndarray) -> str | None:
        if all_finite(action, self.q_hat):  # both float arrays (checked_torque, _estimate)
            return None
        return f"torque {action.tolist()}, estimate {np.asarray(self.q_hat).tolist()}"

    def before_step(self, observation: dict, action: np.ndarray) -> None:
        ctl = self.ctl
        ctl["control_time"].append(float(observation["time"]))
        ctl["q_meas"].append(observation["joint_pos"])
        ctl["q_hat"].append(np.array(self.q_hat))
        ctl["qd_hat"].append(np.array(self.qd_hat))
        ctl["q_true_control"].append(self.physics.joint_angles())  # type: ignore[attr-defined]
        ctl["command"].append(action)

    def after_step(self, ts: object) -> None:
        driver = self.driver
        ctl = self.ctl
        ctl["motor_command"].append(driver.last_command)  # copies already
        ctl["saturated"].append(driver.saturated)
        ctl["reward"].append(np.float64(ts.reward))  # type: ignore[attr-defined]
        ctl["current"].append(self.wind.copy())  # float64 already


def run_episode(
    config: EnvConfig,
    policy: Policy,
    *,
    progress: Callable[[int], None] | None = None,
    extra_spec_edits: tuple = (),
) -> tuple[Episode, object]:
    """Run ``policy`` on the environment of ``config`` for one episode.

    Args:
        config: the environment configuration.
        policy: the controller.
        progress: called with 1 after each control period.
        extra_spec_edits: more ``MjSpec`` edits for the plant (path markers).

    Returns:
        The episode record and the compiled plant model (for rendering).

    Raises:
        DivergedError: the plant or the controller diverged (see the module
            docstring); it carries the time, the cause and the finite part's record.
    """
    env, task = build_environment(config, extra_spec_edits=extra_spec_edits)
    recorder = _ArmRecorder(config, policy, env.physics, task)
    periods = run_periods(env, recorder, config.record_every, progress=progress)
    episode = _assemble(config, task, periods.model, periods.rec, periods.ctl)
    if periods.failure is not None:
        raise periods.diverged(episode) from periods.failure.__cause__
    return episode, periods.model


def check_plant(physics: object) -> None:
    """Raise :class:`Divergence` if the plant's state is non-finite or MuJoCo warned."""
    # MuJoCo's own data (cheaper reads than dm_control's wrapper; this runs every period)
    data = physics.data.ptr  # type: ignore[attr-defined]
    if not all_finite(data.qpos, data.qvel):
        raise Divergence(float(data.time), "the plant's state became non-finite")
    counts = data.warning.number.tolist()
    if any(counts):
        names = ", ".join(mujoco.mjtWarning(i).name for i, c in enumerate(counts) if c > 0)
        raise Divergence(float(data.time), f"MuJoCo warned: {names}")


def state_row(physics: object) -> np.ndarray:
    """The plant now, as a row of ``ArmPhysics.records()``: time, qpos, qvel, sensordata."""
    data = physics.data.ptr  # type: ignore[attr-defined]
    return np.concatenate([[data.time], data.qpos, data.qvel, data.sensordata])


class _PlantWatch:
    """:func:`state_row` and :func:`check_plant` of one episode's plant, every period.

    The same rows and checks on views of MuJoCo's data made once, after the reset
    (the bindings make a new array at each attribute read, and the data's arrays stay
    where they are through an episode): :func:`run_periods` runs both every control
    period. The row is one buffer, refilled each period.

    Args:
        physics: the episode's physics, reset.
    """

    def __init__(self, physics: object) -> None:
        self.physics = physics
        data = physics.data.ptr  # type: ignore[attr-defined]
        self.data = data
        self.qpos, self.qvel, self.sensordata = data.qpos, data.qvel, data.sensordata
        self.warnings = data.warning.number
        nq, nv = len(self.qpos), len(self.qvel)
        self.row = np.empty(1 + nq + nv + len(self.sensordata))
        self.parts = slice(1, 1 + nq), slice(1 + nq, 1 + nq + nv), slice(1 + nq + nv, None)

    def keep_row(self) -> np.ndarray:
        """:func:`state_row` now, into :attr:`row` (which it returns; the next call reuses it)."""
        row, (qpos, qvel, sensors) = self.row, self.parts
        row[0] = self.data.time
        row[qpos] = self.qpos
        row[qvel] = self.qvel
        row[sensors] = self.sensordata
        return row

    def check(self) -> None:
        """:func:`check_plant`: raise :class:`Divergence` for a non-finite state or a warning."""
        isfinite = math.isfinite
        if (
            all(map(isfinite, self.qpos.tolist()))
            and all(map(isfinite, self.qvel.tolist()))
            and not any(self.warnings.tolist())
        ):
            return
        check_plant(self.physics)  # its message (it raises on the same conditions)


@dataclasses.dataclass(frozen=True)
class PlantRecord:
    """The plant's rows (:func:`state_row`, ``ArmPhysics.records()``) split into columns.

    Args:
        rec: (N, 1 + nq + nv + nsensordata) rows.
        model: the compiled model that recorded them.

    Attributes:
        time: (N,) [s]. qpos: (N, nq). qvel: (N, nv). sensordata: (N, nsensordata).
        model: as given.
    """

    time: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    sensordata: np.ndarray
    model: mujoco.MjModel

    @classmethod
    def of(cls, rec: np.ndarray, model: mujoco.MjModel) -> PlantRecord:
        """Split ``rec`` by ``model``'s sizes."""
        nq, nv = model.nq, model.nv
        return cls(
            time=rec[:, 0],
            qpos=rec[:, 1 : 1 + nq],
            qvel=rec[:, 1 + nq : 1 + nq + nv],
            sensordata=rec[:, 1 + nq + nv :],
            model=model,
        )

    def sensors(self, *names: str) -> np.ndarray:
        """(N, m) the readings of the sensors ``names``, concatenated in order."""
        return self.sensordata[:, plant.sensor_columns(self.model, *names)]


def finite_rows(rec: np.ndarray) -> int:
    """How many leading rows of the record are finite."""
    bad = np.flatnonzero(~np.all(np.isfinite(rec), axis=1))
    return int(bad[0]) if bad.size else len(rec)


def _assemble(
    config: EnvConfig,
    task: object,
    model: mujoco.MjModel,
    rec: np.ndarray,
    ctl: dict[str, list[np.ndarray]],
) -> Episode:
    """The :class:`Episode` of the plant's records and the controller's lists."""
    plant_rec = PlantRecord.of(rec, model)
    t, q, qd = plant_rec.time, plant_rec.qpos, plant_rec.qvel
    ref = task.reference  # type: ignore[attr-defined]
    p_des = trajectories.positions(ref.traj, np.minimum(t, config.duration))
    if config.is_paper_arm:
        p = plant_rec.sensors(plant.TOOL_SENSOR)
        torque = plant_rec.sensors(*plant.TORQUE_SENSORS)
        # the joint reference's positions: the same inverse kinematics, all samples at once
        q_des = kinematics.inverse_batch(ref.arm, p_des, elbow=ref.elbow)
    else:
        p = plant_rec.sensors(TOOL_SENSOR)
        torque = plant_rec.sensors(*map(torque_sensor, motor_names(config)))
        q_des = ref.positions(np.minimum(t, config.duration))
    n = config.n
    q, qd = q[:, :n], qd[:, :n]
    # (K,) or (K, n) even when K = 0 (an episode that diverged at once)
    shape = {"current": (-1, 3)}
    ctl_arr = {
        k: np.array(v, dtype=float).reshape(
            (-1,) if k in ("control_time", "reward") else shape.get(k, (-1, n))
        )
        for k, v in ctl.items()
    }
    ctl_arr["saturated"] = np.array(ctl["saturated"], dtype=bool).reshape(-1, n)
    # motor command in force at each fine sample: zero-order hold of the commands
    k_of_sample = np.clip(
        np.searchsorted(ctl_arr["control_time"], t + 1e-9, side="right") - 1,
        0,
        max(0, len(ctl_arr["control_time"]) - 1),
    )
    motor = (
        ctl_arr["motor_command"][k_of_sample]
        if len(ctl_arr["motor_command"])
        else np.zeros((len(t), n))
    )
    return Episode(
        time=t,
        q=q,
        qd=qd,
        q_des=q_des,
        p=p,
        p_des=p_des,
        torque=torque,
        motor=motor,
        **ctl_arr,
    )
