"""Episodes of any arm (issue 17): the Alpha-class arm's line, a 5-joint file written here.

The paper arm keeps its analytic path (tests/test_working_design.py and
tests/test_reproduction.py hold its numbers); these tests run the layers of any arm:
the plant of an :class:`~hydroarm.arms.ArmModel` with a payload and perturbed
parameters, its controller model (:class:`~hydroarm.arms.dynamics.ArmDynamics`), its
joint reference (:class:`~hydroarm.trajectories.ArmReference`), the gains designed by
the stability analysis and ``hydroarm run`` end to end.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
from _mjcf import five_joint_arm

from hydroarm import arms, episode, experiment, plant, taskfile, trajectories
from hydroarm.arms import kinematics as arm_kinematics
from hydroarm.arms.dynamics import ArmDynamics
from hydroarm.config import read_toml
from hydroarm.params import Water

ROOT = Path(__file__).resolve().parent.parent
ALPHA_LINE = ROOT / "tasks" / "alpha5" / "line_ideal.toml"
GENERIC6 = ROOT / "tasks" / "generic6"

#: the tests' 5-joint arm with mixed geoms (tests/_mjcf.py), no motors: the task
#: file's [actuator] limits apply
FIVE_JOINTS = five_joint_arm()


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT / "src") + os.pathsep + env.get("PYTHONPATH", "")
    env.setdefault("MUJOCO_GL", "osmesa")
    env.setdefault("PYOPENGL_PLATFORM", "osmesa")
    return env


@pytest.mark.parametrize(("arm", "n"), [("alpha5", 4), ("generic6", 6)])
def test_the_ideal_line_of_each_arm_is_within_the_targets(arm: str, n: int) -> None:
    """Issue 17's done-when: final error ≤ 1 mm, RMS after 2 s ≤ 3 mm, torques in limits.

    tasks/alpha5/line_ideal.toml and tasks/generic6/line_ideal.toml, the full episodes.
    """
    exp = taskfile.load(ROOT / "tasks" / arm / "line_ideal.toml")
    assert exp.env.n == n
    ep, _ = episode.run_episode(exp.env, experiment.make_policy(exp, "mrc"))
    err = np.linalg.norm(ep.p - ep.p_des, axis=1)
    after = ep.time >= 2.0
    assert err[-1] <= 1e-3
    assert np.sqrt(np.mean(err[after] ** 2)) <= 3e-3
    limits = exp.env.arm_model().torque_limits
    assert np.all(np.abs(ep.torque[after]) <= limits[:, 1] + 1e-9)
    assert ep.q.shape[1] == ep.q_hat.shape[1] == ep.torque.shape[1] == n


def test_the_six_joint_tasks_carry_the_designed_gains() -> None:
    """Their [controller.mrc] is what gains = "design" gives, their PID its rounding."""
    ideal, disturbed = (
        taskfile.load(GENERIC6 / f"{n}.toml") for n in ("line_ideal", "line_disturbed")
    )
    assert ideal.gains == disturbed.gains  # one design: same arm, path, drive and sensor rate
    for exp in (ideal, disturbed):  # paths inside the workspace, within the joint limits
        trajectories.validate(exp.env.arm_model(), exp.env.path())
    _, doc = read_toml(GENERIC6 / "line_ideal.toml")
    # the file's controller settings (its prediction included), its gains designed
    doc["controller"] = {k: v for k, v in doc["controller"].items() if k not in ("mrc", "pid")} | {
        "gains": "design"
    }
    designed = taskfile.parse(doc)
    assert designed.mrc == ideal.mrc
    for key in ("K_P", "K_D", "K_I"):
        assert np.allclose(getattr(ideal.pid, key), getattr(designed.pid, key), rtol=5e-3)


def test_a_five_joint_file_written_here_runs_through_hydroarm_run(tmp_path: Path) -> None:
    (tmp_path / "five.xml").write_text(FIVE_JOINTS)
    arm = arms.load(tmp_path / "five.xml")
    start = arm_kinematics.forward(arm, arm.home)
    end = start + np.array([0.0, 0.05, -0.03])
    task = tmp_path / "task.toml"
    task.write_text(
        '[arm]\nmodel = "five.xml"\n'  # relative to the task file
        "[task]\nduration = 1.0\ninitial_error = [0.01, 0.0, 0.01]\n"
        f"[task.line]\nstart = {start.tolist()}\nend = {end.tolist()}\n"
        '[plant]\nmode = "mujoco"\npayload = 0.2\nuncertainty = 0.05\n'
        "[plant.current]\nspeed = 0.2\n"
    )
    out = tmp_path / "out"
    done = subprocess.run(
        [sys.executable, "-m", "hydroarm.cli", "run", str(task), "--controller", "mrc"]
        + ["--out", str(out)],
        env=_env(),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    metrics = json.loads((out / "metrics.json").read_text())
    text = json.dumps(metrics)
    assert "saturated_fraction_5" in text and "saturated_fraction_6" not in text
    data = np.load(out / "trajectory.npz")
    q = next(v for k, v in data.items() if k.endswith("_q"))
    assert q.shape[1] == 5 and np.all(np.isfinite(q))


def test_gains_of_the_wrong_length_are_refused_naming_the_key() -> None:
    doc = {"arm": {"model": "alpha5"}, "controller": {"mrc": {"K_P": [1.0, 2.0, 3.0]}}}
    with pytest.raises(taskfile.TaskFileError, match=r"\[controller.mrc\] K_P.*list of 4"):
        taskfile.parse(doc)


def test_the_joint_reference_of_any_arm_is_consistent() -> None:
    """q_d on the path, q̇_d = the spline's derivative with J q̇_d = ṗ, within the limits."""
    exp = taskfile.load(ALPHA_LINE)
    arm, path = exp.env.arm_model(), exp.env.path()
    ref = trajectories.JointReference(arm, path)
    assert isinstance(ref, trajectories.ArmReference)
    assert trajectories.JointReference(arm, path) is ref  # built once
    h = 1e-5
    for t in (0.7, 3.1, 5.0, 8.9):
        q, qd, qdd = ref.sample(t)
        p, pd, _ = path.sample(t)
        assert np.allclose(arm_kinematics.forward(arm, q), p, atol=1e-7)
        assert np.allclose(arm_kinematics.jacobian(arm, q) @ qd, pd, atol=1e-6)
        assert np.allclose((ref.sample(t + h)[0] - ref.sample(t - h)[0]) / (2 * h), qd, atol=1e-6)
        assert np.allclose((ref.sample(t + h)[1] - ref.sample(t - h)[1]) / (2 * h), qdd, atol=1e-5)
    assert np.all(ref.knots >= arm.joint_range[:, 0]) and np.all(ref.knots <= arm.joint_range[:, 1])
    far = trajectories.Line((1.0, 0.0, 0.6), (1.1, 0.0, 0.6), 5.0)
    with pytest.raises(trajectories.WorkspaceError, match="alpha5"):
        trajectories.validate(arm, far)


def test_the_plant_arm_carries_the_payload_and_seeded_perturbation() -> None:
    arm = arms.load("alpha5")
    rng = np.random.default_rng(3)
    a = arms.with_payload(arms.perturb(arm, rel=0.1, rng=rng), 0.5)
    b = arms.with_payload(arms.perturb(arm, rel=0.1, rng=np.random.default_rng(3)), 0.5)
    assert np.array_equal(a.model.body_mass, b.model.body_mass)  # seeded the same way
    assert a.model.body("payload").mass[0] == 0.5
    water = Water(current=(0.3, 0.0, 0.1))
    model = plant.build_model(a, water, mode="paper")  # plant.build_model takes an ArmModel
    data = mujoco.MjData(model)
    q, qd = arm.home + 0.1, np.full(arm.n, 0.2)
    data.qpos[:], data.qvel[:] = q, qd
    mujoco.mj_forward(model, data)
    dyn = ArmDynamics(a, water)
    assert np.allclose(plant.joint_inertia(model, data), dyn.mass_matrix(q), atol=1e-10)
    assert np.allclose(data.qfrc_bias - data.qfrc_passive, dyn.bias(q, qd), atol=1e-10)
    # the controller's payload estimate: one compiled model, masses set on copies
    assert np.allclose(
        ArmDynamics(arm).with_payload(0.5).bias(q, qd),
        ArmDynamics(arms.with_payload(arm, 0.5)).bias(q, qd),
        atol=1e-12,
    )


def test_zoh_is_python_controls_c2d_bit_for_bit() -> None:
    import control

    from hydroarm import stability

    rng = np.random.default_rng(0)
    a, b = rng.standard_normal((9, 9)), rng.standard_normal((9, 6))
    sysd = control.c2d(control.ss(a, b, np.zeros((1, 9)), np.zeros((1, 6))), 0.1, method="zoh")
    ad, bd = stability.zoh(a, b, 0.1)
    assert np.array_equal(ad, sysd.A) and np.array_equal(bd, sysd.B)
