"""dm_control tasks of hydroarm: ``load(task, condition, **overrides)``.

Tasks: the registered trajectories (:data:`hydroarm.trajectories.TRAJECTORIES`:
``line`` and ``circle``, the paper's); conditions: ``ideal``
and ``disturbed`` (§4.2). See :mod:`hydroarm.suite.tracking` for the observation
and action specs, units and reward.

Headless use needs ``MUJOCO_GL=osmesa`` (or ``egl``) set before dm_control is
imported; the ``hydroarm`` command and the Makefile set it.
"""

from __future__ import annotations

import dataclasses

from dm_control.rl import control

from hydroarm import trajectories
from hydroarm.config import CONDITIONS, CurrentConfig, EnvConfig
from hydroarm.params import ParameterError
from hydroarm.suite.physics import ArmPhysics
from hydroarm.suite.tracking import TrackingTask, build_environment

__all__ = [
    "CONDITIONS",
    "ArmPhysics",
    "CurrentConfig",
    "EnvConfig",
    "TrackingTask",
    "build_environment",
    "load",
]


def load(task: str, condition: str = "ideal", **overrides: object) -> control.Environment:
    """A tracking environment, the dm_control way.

    Args:
        task: a registered trajectory, "line" or "circle".
        condition: "ideal" or "disturbed".
        **overrides: fields of :class:`EnvConfig` to change, e.g. ``seed=3``,
            ``duration=2.0``, ``mode="mujoco"``.

    Returns:
        A ``dm_control.rl.control.Environment``.
    """
    if task not in trajectories.TRAJECTORIES:
        raise ParameterError(f"unknown task {task!r}; choose one of {trajectories.names()}")
    config = EnvConfig.preset(task, condition)
    fields = {f.name for f in dataclasses.fields(EnvConfig)}
    unknown = sorted(set(overrides) - fields)
    if unknown:
        raise ParameterError(f"unknown override(s) {unknown}; known: {sorted(fields)}")
    config = dataclasses.replace(config, **overrides)
    env, _ = build_environment(config)
    return env
