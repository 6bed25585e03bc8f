"""Any arm on the vehicle (issue 17 item 4, issue 18 item 6): the Alpha-class arm.

References independent of the code under test: MuJoCo's joint-space inertia
(``mj_fullM``, the callback's added mass in it), inverse and forward dynamics of the
UVMS plant with the ``alpha5`` arm attached (the generic floating-base recursion,
:func:`hydroarm.arms.dynamics.rnea_on_base`, has none of MuJoCo's dynamics); and, on
a welded vehicle, the fixed-base arm's own recursion (:func:`hydroarm.arms.dynamics.rnea`)
for the attached arm's joints.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from pathlib import Path

import mujoco
import numpy as np
import pytest
from conftest import BACKENDS, rel_err

from hydroarm import arms
from hydroarm.arms import dynamics as arm_dynamics
from hydroarm.config import TaskFileError
from hydroarm.params import Water
from hydroarm.uvms import config, episode, vehicles
from hydroarm.uvms import plant as uplant
from hydroarm.uvms.dynamics import UVMSModel
from hydroarm.uvms.params import Mount, UVMSParams
from hydroarm.uvms.task import nominal_system

ROOT = Path(__file__).resolve().parents[1]
TASK = ROOT / "tasks" / "uvms_alpha5_station_line.toml"
CURRENT = (0.4, -0.25, 0.1)


@pytest.fixture(autouse=True)
def _restore_callback() -> Iterator[None]:
    previous = mujoco.get_mjcb_passive()
    yield
    mujoco.set_mjcb_passive(previous)


def system(payload: float | None, *, tilted: bool) -> UVMSParams:
    arm = arms.load("alpha5")
    if payload:
        arm = arms.with_payload(arm, payload)
    v = vehicles.get("bluerov2_heavy_hinsdale")
    mount = vehicles.arm_mount(v.mounts["alpha5"], arm)
    if tilted:  # neither level nor centred: every term of the mount shows
        mount = Mount(position=(0.2, -0.1, -0.4), quat=(0.95, 0.1, -0.2, 0.15))
    return UVMSParams(arm=arm, vehicle=v.params, thrusters=v.thrusters, mount=mount)


@pytest.mark.parametrize("backend", BACKENDS, ids=lambda b: b or "default")
@pytest.mark.parametrize(
    ("payload", "current", "tilted"),
    [(None, (0.0, 0.0, 0.0), False), (0.5, CURRENT, True)],
    ids=["still", "payload+current+tilted"],
)
def test_alpha5_uvms_model_equals_mujoco(
    payload: float | None, current: tuple, tilted: bool, backend: str | None
) -> None:
    """M = mj_fullM, τ = qfrc_inverse, q̈ = qacc under qfrc_applied, with 4 joints."""
    params, water = system(payload, tilted=tilted), Water(current=current)
    model = uplant.build_model(params, water, **({} if backend is None else {"backend": backend}))
    data = mujoco.MjData(model)
    analytic = UVMSModel(params, water)
    assert (analytic.nq, analytic.nv) == (model.nq, model.nv) == (11, 10)
    rng = np.random.default_rng(7)
    lo, hi = params.arm.joint_range.T  # inside the limits (MuJoCo's limit forces aside)
    for _ in range(3):
        quat = rng.normal(size=4)
        q = lo + (hi - lo) * rng.uniform(0.05, 0.95, 4)
        qpos = np.concatenate((rng.uniform(-1, 1, 3), quat / np.linalg.norm(quat), q))
        qvel, qacc = rng.uniform(-1, 1, 10), rng.uniform(-3, 3, 10)
        data.qpos[:], data.qvel[:] = qpos, qvel
        mujoco.mj_forward(model, data)
        M = np.zeros((10, 10))
        mujoco.mj_fullM(model, data, M)
        assert rel_err(analytic.mass_matrix(qpos), M) < 1e-12
        data.qacc[:] = qacc
        mujoco.mj_inverse(model, data)
        assert rel_err(analytic.inverse_dynamics(qpos, qvel, qacc), data.qfrc_inverse) < 1e-12
        tau = rng.uniform(-5, 5, 10)
        data.qfrc_applied[:] = tau
        mujoco.mj_forward(model, data)
        data.qfrc_applied[:] = 0.0
        assert rel_err(analytic.forward_dynamics(qpos, qvel, tau), data.qacc) < 1e-12


def test_the_dry_rigid_alpha5_system_agrees_with_mode_none() -> None:
    """Mode ``none``: no hydrodynamic term on the vehicle or the links, weight kept."""
    params, water = system(None, tilted=False), Water(current=CURRENT)
    model = uplant.build_model(params, water, mode="none")
    data = mujoco.MjData(model)
    analytic = UVMSModel(params, water, mode="none")
    rng = np.random.default_rng(0)
    lo, hi = params.arm.joint_range.T
    quat = np.array([0.9, 0.1, 0.2, 0.3]) / np.linalg.norm([0.9, 0.1, 0.2, 0.3])
    qpos = np.concatenate(([0.0, 0.0, 1.0], quat, lo + (hi - lo) * rng.uniform(0.1, 0.9, 4)))
    qvel, qacc = rng.uniform(-1, 1, 10), rng.uniform(-1, 1, 10)
    data.qpos[:], data.qvel[:], data.qacc[:] = qpos, qvel, qacc
    mujoco.mj_inverse(model, data)
    assert rel_err(analytic.inverse_dynamics(qpos, qvel, qacc), data.qfrc_inverse) < 1e-12


def test_the_attached_arm_on_a_welded_vehicle_is_the_fixed_base_arm() -> None:
    """plant.attach_arm: the arm's joints feel exactly what its own fixed-base rnea says."""
    params = system(0.5, tilted=False)
    water = Water(current=CURRENT)
    model = uplant.build_model(params, water, fixed_vehicle=True, backend="python")
    data = mujoco.MjData(model)
    assert np.allclose(model.body_quat[model.body("vehicle").id], [1, 0, 0, 0])  # level
    rng = np.random.default_rng(3)
    lo, hi = params.arm.joint_range.T
    q = lo + (hi - lo) * rng.uniform(0.05, 0.95, 4)
    qd, qdd = rng.uniform(-1, 1, 4), rng.uniform(-2, 2, 4)
    data.qpos[:], data.qvel[:], data.qacc[:] = q, qd, qdd
    mujoco.mj_inverse(model, data)
    expected = arm_dynamics.rnea(params.arm, q, qd, qdd, water)
    assert rel_err(data.qfrc_inverse, expected) < 1e-10


def test_the_hinsdale_vehicle_is_the_hinsdale_plant_s_configuration() -> None:
    """The registered vehicle's buoyancy and mass are hinsdale.config's (read, not copied)."""
    from hydroarm.hinsdale import config as hc

    v = vehicles.get("bluerov2_heavy_hinsdale").params
    force, cob = hc.buoyancy(hc.Params())
    assert v.mass == hc.RIGID_MASS and v.cog == hc.RIGID_COM
    assert np.isclose(v.volume * hc.DENSITY * hc.GRAVITY, force, rtol=1e-14)
    assert np.allclose(v.cob, cob, rtol=0, atol=1e-15)
    # the arm's base link sits at the study's mount
    exp = config.load(TASK)
    params = nominal_system(exp)
    model = uplant.build_model(params, Water())
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_kinematics(model, data)
    base = data.xpos[model.body("arm/base").id] - data.xpos[model.body("vehicle").id]
    assert np.allclose(base, hc.MOUNT, atol=1e-12)


def test_the_alpha5_task_file_parses() -> None:
    exp = config.load(TASK)
    assert exp.arm.env.arm == "alpha5" and exp.arm.env.n == 4
    assert exp.vehicle.name == "bluerov2_heavy_hinsdale"
    assert exp.vehicle.schemes == ("uncoordinated", "coordinated")
    assert 0.25 <= exp.arm.env.current.speed <= 0.5
    assert not exp.vehicle.trim


def test_an_arm_without_a_mount_on_the_vehicle_is_refused() -> None:
    doc = {"arm": {"model": "generic6"}, "vehicle": {}}
    with pytest.raises(TaskFileError, match=r"\[arm\] model = 'generic6'.*no mount.*'alpha5'"):
        config.parse(doc, source="t.toml")
    doc = {"vehicle": {"name": "bluerov2_heavy_hinsdale"}}  # the paper arm on it
    with pytest.raises(TaskFileError, match=r"no mount for the arm 'paper'"):
        config.parse(doc, source="t.toml")


@pytest.mark.parametrize("scheme", ["uncoordinated", "coordinated"])
def test_a_short_alpha5_episode_runs_and_stays_finite(scheme: str) -> None:
    exp = config.load(TASK)
    env = dataclasses.replace(exp.arm.env, duration=0.3)
    exp = dataclasses.replace(exp, arm=dataclasses.replace(exp.arm, env=env))
    ep, _ = episode.run_episode(exp, scheme)
    assert ep.qpos.shape[1] == 11 and ep.qvel.shape[1] == 10
    assert ep.torque.shape[1] == 4 and ep.arm_command.shape[1] == 4
    assert len(ep.control_time) == 30
    for name, arr in ep.arrays().items():
        assert np.all(np.isfinite(arr)), name
    tool = np.linalg.norm(ep.p - ep.p_des, axis=1)
    # starts on the path and stays near it over 0.3 s (the uncoordinated vehicle tilts
    # under the arm's and the payload's moment at once: about 8 cm; coordinated 2 cm)
    assert tool.max() < (0.15 if scheme == "uncoordinated" else 0.05)


def _short(doc: dict, source: Path = TASK) -> config.UVMSExperiment:
    exp = config.parse(doc, source=str(source))
    env = dataclasses.replace(exp.arm.env, duration=0.2)
    return dataclasses.replace(exp, arm=dataclasses.replace(exp.arm, env=env))


def test_an_arm_file_rides_where_vehicle_mount_places_it(tmp_path: Path) -> None:
    # [vehicle.mount] places any arm, an arm file too: the Alpha's own file at the
    # Hinsdale vehicle's mount for it runs the registered arm's episode bit for bit
    import tomllib

    doc = tomllib.loads(TASK.read_text())
    registered = episode.run_episode(_short(doc), "coordinated")[0]
    mount = vehicles.mount_for("bluerov2_heavy_hinsdale", "alpha5")
    _, robot, _ = arms.model.resolve("alpha5")
    as_file = dict(doc, arm=dict(doc["arm"], model=str(robot)))
    as_file["vehicle"] = dict(doc["vehicle"], mount={"position": list(mount.position)})
    ran = episode.run_episode(_short(as_file), "coordinated")[0]
    for name, arr in registered.arrays().items():
        np.testing.assert_array_equal(ran.arrays()[name], arr, err_msg=name)
    # without the table the file is refused by name; with another mount the arm moves
    with pytest.raises(TaskFileError, match=r"\[arm\] model = .*no mount"):
        config.parse(dict(as_file, vehicle=doc["vehicle"]), source="t.toml")
    lower = np.array(mount.position) + (0.0, 0.0, -0.05)
    moved = dict(as_file, vehicle=dict(doc["vehicle"], mount={"position": list(lower)}))
    exp = _short(moved)
    # the run's settings (metrics.json) write the mount as its table, and read it back
    from hydroarm.uvms.experiment import vehicle_toml

    written = tomllib.loads(vehicle_toml(exp.vehicle))["vehicle"]
    assert written["mount"] == {"position": list(lower), "quat": [1.0, 0.0, 0.0, 0.0]}
    assert config.parse(dict(moved, vehicle=written), source=str(TASK)).vehicle == exp.vehicle
    assert "mount" not in tomllib.loads(vehicle_toml(_short(doc).vehicle))["vehicle"]
    model = uplant.build_model(nominal_system(exp), exp.arm.env.water())
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    base = exp.arm.env.arm_model().model
    root = next(b for b in range(1, base.nbody) if base.body_parentid[b] == 0)
    name = f"{uplant.ARM_PREFIX}{base.body(root).name}"
    vehicle = data.body(uplant.VEHICLE)
    offset = vehicle.xmat.reshape(3, 3).T @ (data.body(name).xpos - vehicle.xpos)
    np.testing.assert_allclose(offset, lower, atol=1e-12)


# issue 17 (strut): the strut under the vehicle is the paper arm's mount, not the vehicle's


def _vehicle_geoms(model: mujoco.MjModel) -> dict[str, int]:
    body = model.body(uplant.VEHICLE).id
    return {model.geom(g).name: g for g in range(model.ngeom) if model.geom_bodyid[g] == body}


def test_the_strut_is_visual_so_removing_it_changes_no_physics() -> None:
    """The paper arm's model without its strut: the same masses, inertias and motion."""
    model = uplant.build_model(UVMSParams.default())
    strut = model.geom(uplant.STRUT)
    assert strut.contype[0] == strut.conaffinity[0] == 0  # no contact
    bare = uplant.build_model(
        UVMSParams.default(), edit_spec=(lambda spec: spec.delete(spec.geom(uplant.STRUT)),)
    )
    assert uplant.STRUT not in _vehicle_geoms(bare) and bare.ngeom == model.ngeom - 1
    for name in ("body_mass", "body_inertia", "body_ipos", "body_iquat"):
        np.testing.assert_array_equal(getattr(bare, name), getattr(model, name), err_msg=name)
    qpos = []
    for m in (model, bare):
        data = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, data, m.key("home").id)
        data.ctrl[:8] = np.linspace(-20.0, 30.0, 8)  # thrusters: the vehicle moves
        data.qvel[6:] = (0.5, -0.3, 0.2)
        for _ in range(300):
            mujoco.mj_step(m, data)
        qpos.append(data.qpos.copy())
    np.testing.assert_array_equal(qpos[1], qpos[0])
    assert np.linalg.norm(qpos[0][:3] - model.key("home").qpos[:3]) > 1e-3  # it did move


def _strut_in_base(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """The strut's position and axes in the arm's base frame at the home pose."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_kinematics(model, data)
    base = data.body(f"{uplant.ARM_PREFIX}base")
    R = base.xmat.reshape(3, 3)
    strut = data.geom(uplant.STRUT)
    return R.T @ (strut.xpos - base.xpos), R.T @ strut.xmat.reshape(3, 3)


def test_the_strut_rides_with_the_paper_arm_only() -> None:
    """Paper arm: the file's strut to the bit, moved with its mount; no other arm has it."""
    paper = uplant.build_model(UVMSParams.default())
    # the file's strut (the default mount is the file's), between the frame and the pedestal
    np.testing.assert_array_equal(paper.geom(uplant.STRUT).pos, [-0.25, 0.0, -0.2])
    at_home = _strut_in_base(paper)
    np.testing.assert_allclose(at_home[0], [0.0, 0.0, 0.15], rtol=0, atol=1e-15)
    # the paper arm elsewhere (turned and moved): its strut stays on it
    mount = Mount(position=(0.2, -0.1, -0.4), quat=(0.95, 0.1, -0.2, 0.15))
    moved = uplant.build_model(dataclasses.replace(UVMSParams.default(), mount=mount))
    for got, want in zip(_strut_in_base(moved), at_home, strict=True):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    # the Alpha on the Hinsdale vehicle, the vehicle alone: no strut, nothing at its place
    for params in (nominal_system(config.load(TASK)), UVMSParams(arm=None)):
        model = uplant.build_model(params)
        geoms = _vehicle_geoms(model)
        assert uplant.STRUT not in geoms
        assert not any(np.allclose(model.geom_pos[g], [-0.25, 0.0, -0.2]) for g in geoms.values())


@pytest.mark.parametrize("path", sorted((ROOT / "tasks").glob("uvms_*.toml")), ids=lambda p: p.name)
def test_each_uvms_task_shows_the_strut_only_with_the_paper_arm(path: Path) -> None:
    exp = config.load(path)
    model = uplant.build_model(nominal_system(exp), exp.arm.env.water())
    assert (uplant.STRUT in _vehicle_geoms(model)) == exp.arm.env.is_paper_arm
