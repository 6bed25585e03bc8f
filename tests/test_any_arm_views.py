"""Any arm beyond the episode: the video, the viewer, Gymnasium, sweeps and tuning (issue 17).

The Alpha-class arm (4 joints) through each, and the README's "Bring your own arm"
worked example end to end: a 5-joint MJCF file written here, ``hydroarm run --video``
and a sweep of two episodes with its report.
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import tomllib
from pathlib import Path

import mujoco
import numpy as np
import pytest
from _mjcf import README_RECIPE, five_joint_arm
from rendering import gl_unavailable
from test_any_arm import FIVE_JOINTS, _env
from test_viewer import FakeClock, FakeHandle

from hydroarm import arms, experiment, plant, taskfile, tuning, video, viewer
from hydroarm.arms import kinematics as arm_kinematics

ROOT = Path(__file__).resolve().parent.parent
ALPHA = ROOT / "tasks" / "alpha5"

needs_gl = pytest.mark.skipif(gl_unavailable() is not None, reason=str(gl_unavailable()))


def short_task(tmp_path: Path, name: str, duration: float) -> Path:
    """A copy of ``tasks/alpha5/<name>.toml`` of ``duration`` seconds, in ``tmp_path``."""
    text = (ALPHA / f"{name}.toml").read_text()
    lines = [
        f"duration = {duration}" if ln.startswith("duration") else ln for ln in text.split("\n")
    ]
    path = tmp_path / f"{name}.toml"
    path.write_text("\n".join(lines))
    return path


def cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "hydroarm.cli", *args],
        env=_env(),
        capture_output=True,
        text=True,
        timeout=900,
    )


def read_video(path: Path) -> np.ndarray:
    import mediapy

    return mediapy.read_video(str(path))


# --- the video ------------------------------------------------------------------------


def test_every_registered_arm_scene_has_a_front_camera_on_its_arm() -> None:
    """Each ARMS scene's front camera sees its arm's tool at home, near the image centre."""
    for name in arms.ARMS:
        arm = arms.load(name)
        model = plant.build_model(None if name == "paper" else arm, mode="none")
        data = mujoco.MjData(model)
        data.qpos[: arm.n] = arm.home
        mujoco.mj_kinematics(model, data)
        mujoco.mj_camlight(model, data)
        cam = model.camera("front").id
        rot = data.cam_xmat[cam].reshape(3, 3)
        tool = data.site_xpos[model.site(arm.tool_site).id]
        local = rot.T @ (tool - data.cam_xpos[cam])  # camera looks along -z
        assert local[2] < 0, name
        half = np.tan(np.radians(model.cam_fovy[cam] / 2))
        assert abs(local[1] / -local[2]) < 0.8 * half, name  # inside the frame, vertically
        assert abs(local[0] / -local[2]) < 0.8 * half * 4 / 3, name


@needs_gl
def test_hydroarm_run_renders_the_alpha_scene(tmp_path: Path) -> None:
    task = short_task(tmp_path, "line_disturbed", 0.3)
    done = cli("run", str(task), "--controller", "mrc", "--out", str(tmp_path / "out"),
               "--video", str(tmp_path / "v.mp4"))  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    frames = read_video(tmp_path / "v.mp4")
    assert frames.shape[1:] == (360, 480, 3) and len(frames) == 6
    # the alpha scene's camera is close: the arm covers much of the frame (from the
    # paper scene's camera, 2 m away, it was a speck of 0.7 % of the pixels; 4 % now)
    arm = arms.load("alpha5")
    model = plant.build_model(arm, mode="none")
    home = model.key("home").qpos[None]
    shown = video.render_frames(model, np.array([0.0]), home)[0]
    for g in range(model.ngeom):
        if model.geom_bodyid[g] != 0:  # the arm's geoms, not the seabed's
            model.geom_rgba[g, 3] = 0.0
    hidden = video.render_frames(model, np.array([0.0]), home)[0]
    covered = np.mean(np.abs(shown.astype(int) - hidden.astype(int)).max(axis=2) > 20)
    assert covered > 0.025
    # the arrow sits where the scene's numerics put it, scaled for this small arm
    anchor, scale = video.arrow_placement(model)
    assert scale == pytest.approx(0.3) and anchor[2] == pytest.approx(0.52)


@needs_gl
def test_a_model_without_a_front_camera_renders_from_a_free_camera(tmp_path: Path) -> None:
    (tmp_path / "five.xml").write_text(FIVE_JOINTS)
    arm = arms.load(tmp_path / "five.xml")
    model = plant.build_model(arm, mode="none")
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "front") < 0
    frames = video.render_frames(
        model, np.array([0.0, 0.05]), np.tile(arm.home, (2, 1)), width=64, height=48
    )
    assert frames.shape == (2, 48, 64, 3) and frames.std() > 1  # not a blank image
    # the trail of a tool site of another name
    tool = video._tool_positions(model, arm.home[None], "tool")  # noqa: SLF001
    assert np.allclose(tool[0], arm_kinematics.forward(arm, arm.home))


# --- the viewer -----------------------------------------------------------------------


def test_the_viewer_plays_the_alpha_arm_in_its_scene() -> None:
    exp = taskfile.load(ALPHA / "line_disturbed.toml")
    exp = dataclasses.replace(exp, env=dataclasses.replace(exp.env, duration=0.2))
    handles: list[FakeHandle] = []

    class Cam:
        distance = azimuth = elevation = 0.0
        lookat = np.zeros(3)

    def launcher(model: mujoco.MjModel, data: mujoco.MjData) -> FakeHandle:
        assert model.geom("path_0").rgba[1] > 0.9
        assert model.camera("front").pos[0] < 1.0  # the alpha scene's camera
        handle = FakeHandle(model)
        handle.cam = Cam()  # type: ignore[attr-defined]
        handle.data = data
        handles.append(handle)
        return handle

    result = viewer.view(exp, "mrc", speed=50.0, hold=False, launcher=launcher)
    assert result.finished and result.periods == 20 and result.diverged is None
    assert 0 < result.max_error < 0.1 and result.trail_segments > 0
    handle = handles[0]
    assert 0.3 < handle.cam.distance < 1.0  # from the front camera to the path's depth
    scene = handle.user_scn
    arrow = scene.geoms[scene.ngeom - 2]
    assert arrow.type == mujoco.mjtGeom.mjGEOM_ARROW
    assert np.allclose(arrow.pos, [-0.074, 0.197, 0.52])  # the scene's anchor
    assert handle.texts[-1][3].startswith("MRC")
    assert FakeClock  # the stand-ins of tests/test_viewer.py


# --- Gymnasium ------------------------------------------------------------------------


def test_gym_spaces_are_sized_by_the_arm_and_pass_the_checker() -> None:
    pytest.importorskip("gymnasium")
    import warnings

    from gymnasium.utils.env_checker import check_env

    import hydroarm.gym as hgym

    env = hgym.make_env(ALPHA / "line_ideal.toml", duration=0.3)
    assert env.n == 4
    assert env.observation_space.shape == (19,)
    assert env.action_space.shape == (4,)
    assert np.allclose(env.action_space.high, [10.0, 10.0, 10.0, 0.6])
    obs, info = env.reset(seed=1)
    for key, (where, _) in env.observation_layout.items():
        assert np.array_equal(obs[where], info["observation"][key])
    assert env.observation_layout["p_ref"][0] == slice(16, 19)
    assert hgym.OBSERVATION_LAYOUT == hgym.observation_layout(3)
    with pytest.raises(ValueError, match="4 finite joint torques"):
        env.step(np.zeros(3))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env.unwrapped, skip_render_check=True)
    policy = experiment.make_policy(env.experiment, "mrc")
    obs, info = env.reset()
    policy.reset(info["observation"])
    truncated = False
    while not truncated:
        obs, reward, terminated, truncated, info = env.step(policy(info["observation"]))
        assert not terminated
    assert -reward < 0.05
    env.close()
    if gl_unavailable() is None:  # one frame of its scene, as hydroarm run's video
        env = hgym.make_env(ALPHA / "line_ideal.toml", render_mode="rgb_array", duration=0.1)
        env.reset()
        assert env.render().shape == (360, 480, 3)
        env.close()


# --- sweeps and tuning ----------------------------------------------------------------


def test_a_sweep_of_the_alpha_arm_and_its_report(tmp_path: Path) -> None:
    spec = tmp_path / "sweep.toml"
    spec.write_text(
        f'[sweep]\nbase = "{ALPHA / "line_disturbed.toml"}"\ncontrollers = ["mrc"]\n'
        '[set]\n"task.duration" = 0.3\n[axes]\ncurrent_speed = [0.0, 0.5]\n'
    )
    done = cli("sweep", str(spec), "--out", str(tmp_path / "s"), "--workers", "1", "--quiet")
    assert done.returncode == 0, done.stderr[-2000:]
    done = cli("sweep-report", str(tmp_path / "s"))
    assert done.returncode == 0, done.stderr[-2000:]
    rows = (tmp_path / "s" / "episodes.csv").read_text().strip().split("\n")
    assert len(rows) == 3 and all(",ok," in r or "ok" in r for r in rows[1:])
    assert (tmp_path / "s" / "report.txt").exists()


def test_a_tuning_run_of_the_alpha_arm_tunes_its_four_joints(tmp_path: Path) -> None:
    spec = tmp_path / "tune.toml"
    spec.write_text(
        '[tune]\ncontrollers = ["mrc"]\nseed = 1\npopsize = 1\nmaxiter = 1\n'
        f'[[scenario]]\ntask = "{ALPHA / "line_ideal.toml"}"\n'
        'set = { "task.duration" = 0.2 }\n'
        "[gains.mrc]\nK_P = [100.0, 600.0]\nK_D = [10.0, 60.0]\n"
    )
    loaded = tuning.load_spec(spec)
    assert [f[0] for f in loaded.ranges["mrc"]][:4] == ["K_P[0]", "K_P[1]", "K_P[2]", "K_P[3]"]
    done = cli("tune", str(spec), "--out", str(tmp_path / "t"), "--workers", "1")
    assert done.returncode == 0, done.stderr[-2000:]
    best = tomllib.loads((tmp_path / "t" / "best_gains.toml").read_text())["controller"]["mrc"]
    assert len(best["K_P"]) == len(best["K_D"]) == 4
    # inside the brackets: half the default bracket (0.5) of the log range about a level,
    # so up to a factor (600/100)^0.25 past an end of the range (hydroarm.tuning)
    reach = (600.0 / 100.0) ** 0.25
    assert all(100.0 / reach - 1e-9 <= k <= 600.0 * reach + 1e-9 for k in best["K_P"])
    # and the tuned gains are a task file's
    exp = taskfile.load(ALPHA / "line_ideal.toml")
    doc = tomllib.loads((ALPHA / "line_ideal.toml").read_text())
    doc["controller"]["mrc"] = best
    assert taskfile.parse(doc, source=exp.source).env.n == 4


def test_a_tuning_spec_of_the_wrong_number_of_ranges_is_refused(tmp_path: Path) -> None:
    spec = tmp_path / "tune.toml"
    spec.write_text(
        f'[tune]\ncontrollers = ["mrc"]\n[[scenario]]\ntask = "{ALPHA / "line_ideal.toml"}"\n'
        "[gains.mrc]\nK_P = [100.0, 600.0]\nK_D = [[1.0, 2.0]]\n"
    )
    with pytest.raises(tuning.TuningError, match=r"K_D: one \[low, high\] or 4 of them"):
        tuning.load_spec(spec)


# --- the README's worked example ------------------------------------------------------


@needs_gl
def test_the_readme_worked_example_runs_with_a_video_and_a_sweep(tmp_path: Path) -> None:
    """Bring your own arm, end to end: a 5-joint file written as the README says (motors
    with ctrlrange, speed limits, a measured volume), ``hydroarm check --arm``,
    ``hydroarm run --video``, a 2-episode sweep and its report.
    """
    (tmp_path / "five.xml").write_text(five_joint_arm(elements=README_RECIPE))
    done = cli("check", "--arm", str(tmp_path / "five.xml"), "--samples", "3")
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    assert done.stdout.strip().splitlines()[-1].endswith(" passed, 0 failed")
    arm = arms.load(tmp_path / "five.xml")
    assert np.array_equal(arm.torque_limits[:, 1], [30, 30, 20, 5, 5])  # the motors' ranges
    assert np.array_equal(arm.velocity_limits, [1, 1, 1, 1.5, 1.5])
    start = arm_kinematics.forward(arm, arm.home)
    end = start + np.array([0.0, 0.05, -0.03])
    task = tmp_path / "task.toml"
    task.write_text(
        '[arm]\nmodel = "five.xml"\n'
        "[task]\nduration = 0.3\ninitial_error = [0.01, 0.0, 0.01]\n"
        f"[task.line]\nstart = {start.tolist()}\nend = {end.tolist()}\n"
        '[plant]\nmode = "mujoco"\n[plant.current]\nspeed = 0.2\n'
    )
    done = cli("run", str(task), "--controller", "mrc", "--out", str(tmp_path / "out"),
               "--video", str(tmp_path / "v.mp4"))  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    frames = read_video(tmp_path / "v.mp4")
    assert len(frames) == 6 and frames.std() > 1
    spec = tmp_path / "sweep.toml"
    spec.write_text('[sweep]\nbase = "task.toml"\ncontrollers = ["mrc", "pid"]\n')
    done = cli("sweep", str(spec), "--out", str(tmp_path / "s"), "--workers", "1", "--quiet")
    assert done.returncode == 0, done.stderr[-2000:]
    done = cli("sweep-report", str(tmp_path / "s"))
    assert done.returncode == 0, done.stderr[-2000:]
    rows = (tmp_path / "s" / "episodes.csv").read_text().strip().split("\n")
    assert len(rows) == 3
