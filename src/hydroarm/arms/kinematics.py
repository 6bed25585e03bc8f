"""Kinematics of any arm from MuJoCo: the tool's position, its Jacobian, inverse kinematics.

Forward kinematics is ``mj_kinematics`` and the Jacobian ``mj_jacSite`` on the arm's own
compiled model (:attr:`hydroarm.arms.ArmModel.model`), so they hold for every file;
for the paper's arm they equal :mod:`hydroarm.kinematics`' closed-form D-H (a test
holds them equal). Inverse kinematics is differential, with ``mink``: a position task
on the tool site, for arms of more than three joints a posture task towards the
``home`` keyframe (weighted far below the position, so it acts in the position task's
null space), and the joint limits as constraints; a last phase without the posture
task converges the position to the tolerance. A point out of reach raises
:class:`hydroarm.kinematics.WorkspaceError` naming it.
"""

from __future__ import annotations

import threading

import mink
import mujoco
import numpy as np

from hydroarm._checks import vector
from hydroarm.arms.model import ArmModel
from hydroarm.kinematics import WorkspaceError

#: one MjData per model and thread, reused (kinematics run every control period, e.g. by
#: the payload estimate; a new MjData costs more than the kinematics): model id →
#: (model, data), the model kept so that its id stays its own
_LOCAL = threading.local()


def _data(arm: ArmModel, q: np.ndarray) -> mujoco.MjData:
    model = arm.model
    cache: dict[int, tuple[mujoco.MjModel, mujoco.MjData]] = _LOCAL.__dict__.setdefault("data", {})
    hit = cache.get(id(model))
    if hit is None or hit[0] is not model:
        if len(cache) >= 16:
            cache.pop(next(iter(cache)))
        hit = cache[id(model)] = (model, mujoco.MjData(model))
    data = hit[1]
    data.qpos[:] = vector("q", q, arm.n)
    data.qvel[:] = 0.0
    mujoco.mj_kinematics(model, data)
    return data


def forward(arm: ArmModel, q: np.ndarray) -> np.ndarray:
    """Tool-site position (3,) [m] in the base (world) frame at joint angles q (n,)."""
    return _data(arm, q).site_xpos[arm.tool_site_id].copy()


def jacobian(arm: ArmModel, q: np.ndarray, *, rotation: bool = False) -> np.ndarray:
    """The tool site's Jacobian at q (n,): (3, n) translational, or (6, n) with rotation.

    World-frame components; rows 3:6 (with ``rotation``) map q̇ to the angular velocity.
    """
    model = arm.model
    data = _data(arm, q)
    mujoco.mj_comPos(model, data)
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jacp, jacr, arm.tool_site_id)
    return np.vstack([jacp, jacr]) if rotation else jacp


def jacobian_dot(arm: ArmModel, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """J̇ (3, n) of the tool site's translational Jacobian at (q, q̇) (``mj_jacDot``)."""
    model = arm.model
    data = _data(arm, q)
    data.qvel[:] = vector("qd", qd, arm.n)
    mujoco.mj_comPos(model, data)
    mujoco.mj_comVel(model, data)
    jdp = np.zeros((3, model.nv))
    site = data.site_xpos[arm.tool_site_id]
    mujoco.mj_jacDot(model, data, jdp, None, site, int(model.site_bodyid[arm.tool_site_id]))
    return jdp


def jacobian_and_dot(arm: ArmModel, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(:func:`jacobian`, :func:`jacobian_dot`) at (q, q̇), from one kinematics pass.

    The same numbers as the two calls (a test holds them equal), for the payload
    estimate's regressor, which needs both every control period.
    """
    model = arm.model
    data = _data(arm, q)
    mujoco.mj_comPos(model, data)
    jacp = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jacp, None, arm.tool_site_id)
    data.qvel[:] = vector("qd", qd, arm.n)
    mujoco.mj_comVel(model, data)
    jdp = np.zeros((3, model.nv))
    site = data.site_xpos[arm.tool_site_id]
    mujoco.mj_jacDot(model, data, jdp, None, site, int(model.site_bodyid[arm.tool_site_id]))
    return jacp, jdp


def inverse(
    arm: ArmModel,
    target: np.ndarray,
    *,
    q0: np.ndarray | None = None,
    tolerance: float = 1e-6,
    max_iterations: int = 400,
    posture_cost: float = 1e-2,
    restarts: int = 8,
) -> np.ndarray:
    """Joint angles that put the tool site at ``target``, within the joint limits.

    Args:
        arm: the arm.
        target: tool position (3,) [m], base frame.
        q0: where to start; default the ``home`` keyframe (clipped into the limits).
        tolerance: position error at which to stop [m].
        max_iterations: differential-IK steps before giving up.
        posture_cost: weight of the posture task (towards ``home``) against the
            position task's 1, for arms of more than three joints.
        restarts: the number of further starts (drawn in the joint limits with a
            fixed seed) tried when the first ends in a local minimum.

    Returns:
        q (n,) [rad].

    Raises:
        WorkspaceError: ``target`` cannot be reached (within the limits), naming the
            point and how close the arm came.
    """
    target = vector("target", target, 3)
    lo, hi = arm.joint_range[:, 0], arm.joint_range[:, 1]
    starts = [arm.home if q0 is None else vector("q0", q0, arm.n)]
    rng = np.random.default_rng(0)  # fixed: the same answer every call
    box_lo, box_hi = np.maximum(lo, -np.pi), np.minimum(hi, np.pi)
    starts += [rng.uniform(box_lo, box_hi) for _ in range(restarts)]
    best_err = np.inf
    for start in starts:
        start = np.clip(start, lo, hi)
        err, q = _solve(arm, target, start, tolerance, max_iterations, posture_cost)
        best_err = min(best_err, err)
        if err <= tolerance:
            return np.clip(q, lo, hi)
    raise WorkspaceError(
        f"point {np.round(target, 6).tolist()} m is out of reach of arm {arm.name!r} "
        f"(within its joint limits): the tool comes no closer than {best_err:.3g} m"
    )


def _solve(
    arm: ArmModel,
    target: np.ndarray,
    start: np.ndarray,
    tolerance: float,
    max_iterations: int,
    posture_cost: float,
) -> tuple[float, np.ndarray]:
    """One differential-IK run from ``start``: (closest distance [m], its q)."""
    model = arm.model
    lo, hi = arm.joint_range[:, 0], arm.joint_range[:, 1]
    configuration = mink.Configuration(model, start.copy())
    position = mink.FrameTask(
        arm.tool_site, "site", position_cost=1.0, orientation_cost=0.0, lm_damping=1e-3
    )
    position.set_target(mink.SE3.from_translation(target))
    limits = [mink.ConfigurationLimit(model, gain=0.95)]
    tasks: list = [position]
    if arm.n > 3 and posture_cost > 0.0:
        posture = mink.PostureTask(model, cost=posture_cost)
        posture.set_target(np.clip(arm.home, lo, hi))
        tasks.append(posture)

    def error() -> float:
        return float(np.linalg.norm(configuration.data.site_xpos[arm.tool_site_id] - target))

    best = (error(), configuration.q.copy())
    previous = best[0]
    for i in range(max_iterations):
        velocity = mink.solve_ik(configuration, tasks, 1.0, "daqp", damping=1e-9, limits=limits)
        configuration.integrate_inplace(velocity, 1.0)
        err = error()
        if err < best[0]:
            best = (err, configuration.q.copy())
        if err <= tolerance:
            break
        if len(tasks) > 1 and (previous - err < 1e-3 * tolerance or i >= max_iterations // 2):
            tasks = [position]  # stalled on the posture's pull: converge the position alone
        previous = err
    return best[0], np.clip(best[1], lo, hi)
