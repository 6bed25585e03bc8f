"""Run one closed-loop episode: a policy on a tracking environment → an :class:`Episode`.

The plant advances between controller updates in one native call; the policy, its
observer and the sensor run once per control period. The record has two rates:
the plant's state every ``EnvConfig.record_every`` steps (10 ms by default), and
the controller's quantities at each control instant.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import Protocol

import numpy as np

from hydroarm import kinematics
from hydroarm.suite.tracking import EnvConfig, build_environment


class Policy(Protocol):
    """A controller: joint torque commands from observations only."""

    def reset(self, obs: Mapping[str, np.ndarray]) -> None:
        """Start an episode at the first observation."""

    def __call__(self, obs: Mapping[str, np.ndarray]) -> np.ndarray:
        """Desired joint torques (3,) [N·m] for this observation."""

    @property
    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """The observer's (q̂ [rad], q̂̇ [rad/s]), each (3,)."""


class DivergedError(RuntimeError):
    """The plant's state became non-finite or MuJoCo reported an instability."""


@dataclasses.dataclass(frozen=True)
class Episode:
    """What one episode recorded. Arrays are float64; N fine samples, K control instants.

    Attributes:
        time: (N,) fine sample times [s].
        q: (N, 3) true joint angles [rad].
        qd: (N, 3) true joint velocities [rad/s].
        q_des: (N, 3) joint reference [rad].
        p: (N, 3) true tool-tip position [m], base frame.
        p_des: (N, 3) desired tool-tip position [m], base frame.
        torque: (N, 3) joint torques the actuators applied [N·m].
        motor: (N, 3) motor torque commands in force [N·m, motor side].
        control_time: (K,) control instants [s].
        q_meas: (K, 3) sensor readings [rad].
        q_hat: (K, 3) observer estimates q̂ [rad].
        qd_hat: (K, 3) observer estimates q̂̇ [rad/s].
        q_true_control: (K, 3) true joint angles at the control instants [rad].
        command: (K, 3) desired joint torques the policy returned [N·m].
        motor_command: (K, 3) motor commands sent [N·m].
        saturated: (K, 3) whether each motor command was clipped.
        reward: (K,) rewards.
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

    def arrays(self) -> dict[str, np.ndarray]:
        """All fields by name (for ``numpy.savez``)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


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
        DivergedError: the plant's state became non-finite.
    """
    env, task = build_environment(config, extra_spec_edits=extra_spec_edits)
    physics = env.physics
    try:
        ts = env.reset()
        physics.start_recording(config.record_every)
        policy.reset(ts.observation)
        ctl: dict[str, list[np.ndarray]] = {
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
            )
        }
        while not ts.last():
            obs = ts.observation
            action = np.asarray(policy(obs), dtype=float)
            q_hat, qd_hat = policy.estimate
            ctl["control_time"].append(float(obs["time"]))
            ctl["q_meas"].append(obs["joint_pos"])
            ctl["q_hat"].append(np.array(q_hat))
            ctl["qd_hat"].append(np.array(qd_hat))
            ctl["q_true_control"].append(physics.joint_angles())
            ctl["command"].append(action)
            ts = env.step(action)
            ctl["motor_command"].append(task.driver.last_command.copy())
            ctl["saturated"].append(task.driver.saturated.copy())
            ctl["reward"].append(np.float64(ts.reward))
            if not np.all(np.isfinite(physics.data.qpos)) or np.any(
                physics.data.warning.number[:] > 0
            ):
                raise DivergedError(f"the plant diverged at t = {physics.data.time:.3f} s")
            if progress is not None:
                progress(1)
        rec = physics.records()
        model = physics.model.ptr
    finally:
        env.close()
    nq, nv = 3, 3
    t = rec[:, 0]
    q = rec[:, 1 : 1 + nq]
    qd = rec[:, 1 + nq : 1 + nq + nv]
    sens = rec[:, 1 + nq + nv :]
    # sensors of arm.xml: jointpos ×3, jointvel ×3, tool framepos, actuatorfrc ×3
    p = sens[:, 6:9]
    torque = sens[:, 9:12]
    ref = task.reference
    q_des = np.array([ref.sample(min(ti, config.duration))[0] for ti in t])
    p_des = np.array([ref.traj.sample(min(ti, config.duration))[0] for ti in t])
    ctl_arr = {k: np.array(v, dtype=float) for k, v in ctl.items()}
    ctl_arr["saturated"] = np.array(ctl["saturated"], dtype=bool)
    # motor command in force at each fine sample: zero-order hold of the commands
    k_of_sample = np.clip(
        np.searchsorted(ctl_arr["control_time"], t + 1e-9, side="right") - 1,
        0,
        len(ctl_arr["control_time"]) - 1,
    )
    motor = ctl_arr["motor_command"][k_of_sample]
    episode = Episode(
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
    return episode, model


def task_error(episode: Episode) -> np.ndarray:
    """(N, 3) desired − actual tool-tip position [m]."""
    return episode.p_des - episode.p


def tool_positions(arm: object, q: np.ndarray) -> np.ndarray:
    """(N, 3) forward kinematics of each row of q (N, 3)."""
    return np.array([kinematics.forward(arm, qi) for qi in q])
