"""The MJCF files: they compile, step cleanly, carry the paper's numbers and names."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
from conftest import PlantFactory

from hydroarm import kinematics, plant
from hydroarm.params import ArmParams, LinkParams, Water

REPO = Path(__file__).resolve().parents[1]
HOME = np.array([0.0, math.pi / 4, -math.pi / 2])
NAMED_TYPES = {
    "body": (mujoco.mjtObj.mjOBJ_BODY, "nbody"),
    "joint": (mujoco.mjtObj.mjOBJ_JOINT, "njnt"),
    "geom": (mujoco.mjtObj.mjOBJ_GEOM, "ngeom"),
    "site": (mujoco.mjtObj.mjOBJ_SITE, "nsite"),
    "actuator": (mujoco.mjtObj.mjOBJ_ACTUATOR, "nu"),
    "sensor": (mujoco.mjtObj.mjOBJ_SENSOR, "nsensor"),
}


def load(filename: str) -> mujoco.MjModel:
    # a Python passive callback makes compiling fail: suspend whatever is installed
    with plant.callback_suspended():
        return mujoco.MjModel.from_xml_path(str(plant.models_dir() / filename))


def run_one_second(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    for k in range(round(1.0 / model.opt.timestep)):
        t = k * model.opt.timestep
        data.ctrl[:] = [2.0 * math.sin(2.0 * t), 3.0 * math.cos(1.5 * t), math.sin(3.0 * t)]
        mujoco.mj_step(model, data)
    warnings = {
        i: data.warning[i].number for i in range(len(data.warning)) if data.warning[i].number
    }
    assert warnings == {}, f"MuJoCo warnings (index: count): {warnings}"
    assert data.time == pytest.approx(1.0)
    for array in (data.qpos, data.qvel, data.qacc, data.qfrc_passive, data.sensordata):
        assert np.all(np.isfinite(array))
    # it moved: the scene is not frozen
    assert np.abs(data.qpos - HOME).max() > 1e-2


@pytest.mark.parametrize("filename", ["scene.xml", "arm.xml"])
def test_xml_files_step_without_warnings(filename: str) -> None:
    model = load(filename)
    run_one_second(model, mujoco.MjData(model))


def test_models_are_package_data() -> None:
    folder = plant.models_dir()
    assert folder == Path(plant.__file__).resolve().parent / "models"
    assert {"scene.xml", "arm.xml"} <= {p.name for p in folder.iterdir()}


@pytest.mark.parametrize("filename", ["scene.xml", "arm.xml"])
def test_top_level_models_include_the_packaged_ones(filename: str) -> None:
    """models/*.xml (what MuJoCo's viewer opens) is the packaged model, by include."""
    wrapper = REPO / "models" / filename
    text = wrapper.read_text()
    assert f'<include file="../src/hydroarm/models/{filename}"/>' in text
    assert "<body" not in text  # no second copy of the numbers
    with plant.callback_suspended():
        specs = [mujoco.MjSpec.from_file(str(p)) for p in (wrapper, plant.models_dir() / filename)]
        for spec in specs:
            spec.compile()
    assert specs[0].to_xml() == specs[1].to_xml()


@pytest.mark.parametrize("payload", [None, 10.0])
@pytest.mark.parametrize("mode", plant.MODES)
def test_built_scenes_step_without_warnings(
    mode: str, payload: float | None, make_plant: PlantFactory, backend: str | None
) -> None:
    water = Water().with_current(0.5, sideslip=math.radians(45), attack=math.radians(45))
    model, data = make_plant(ArmParams.paper(payload=payload), water, mode=mode, backend=backend)
    assert model.nbody == (6 if payload else 5)  # world, base, 3 links (, payload)
    run_one_second(model, data)


def quat_rotate(quat: np.ndarray, vec: np.ndarray) -> np.ndarray:
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.asarray(vec, float), np.asarray(quat, float))
    return out


def test_arm_xml_numbers_equal_paper_params() -> None:
    arm = ArmParams.paper()
    model = load("arm.xml")
    assert model.opt.timestep == 1e-3
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert model.nq == model.nv == model.nu == 3
    L1, L2, L3 = arm.lengths
    # the D-H offsets of Table 1: d₁ up, then a₁ = L₁ with α₁ = 90°, a₂ = L₂, a₃ = L₃
    assert np.allclose(model.body("link1").pos, [0, 0, arm.d1], atol=1e-15)
    assert np.allclose(model.body("link2").pos, [L1, 0, 0], atol=1e-15)
    assert np.allclose(model.body("link3").pos, [L2, 0, 0], atol=1e-15)
    assert np.allclose(model.site("tool").pos, [L3, 0, 0], atol=1e-15)
    assert np.allclose(model.body("link1").quat, [1, 0, 0, 0], atol=1e-15)
    assert np.allclose(model.body("link3").quat, [1, 0, 0, 0], atol=1e-15)
    half = math.sqrt(0.5)
    assert np.allclose(model.body("link2").quat, [half, half, 0, 0], atol=1e-15)
    for name, lk in zip(plant.LINK_NAMES, arm.links, strict=True):
        body = model.body(name)
        assert body.mass[0] == pytest.approx(lk.mass, rel=1e-15)
        assert np.allclose(body.ipos, lk.com, atol=1e-15)
        assert np.allclose(body.iquat, [1, 0, 0, 0], atol=1e-15)
        assert np.allclose(body.inertia, lk.inertia, rtol=1e-14, atol=0)
        geom = model.geom(f"{name}_geom")
        assert geom.type[0] == mujoco.mjtGeom.mjGEOM_CYLINDER
        assert np.allclose(geom.size[:2], [lk.radius, lk.length / 2], atol=1e-15)
        assert np.allclose(geom.pos, [lk.length / 2, 0, 0], atol=1e-15)
        # the cylinder's axis (its local z) runs along the link's x
        assert np.allclose(quat_rotate(geom.quat, [0, 0, 1]), [1, 0, 0], atol=1e-12)
        assert np.allclose(model.site(f"{name}_cob").pos, lk.cob, atol=1e-15)
        assert geom.bodyid[0] == body.id
    for j, name in enumerate(plant.JOINT_NAMES):
        joint = model.joint(name)
        assert joint.type[0] == mujoco.mjtJoint.mjJNT_HINGE
        assert np.array_equal(joint.axis, [0, 0, 1])
        assert joint.bodyid[0] == model.body(plant.LINK_NAMES[j]).id
        assert not model.jnt_limited[joint.id]
        assert model.dof_damping[j] == model.dof_armature[j] == model.dof_frictionloss[j] == 0
        actuator = model.actuator(name)
        assert actuator.trnid[0] == joint.id and actuator.gear[0] == 1.0
        assert not model.actuator_ctrllimited[actuator.id]


def test_plant_edits_reproduce_the_file_for_paper_params(make_plant: PlantFactory) -> None:
    """build_model(ArmParams.paper()) and the file compile to the same rigid model."""
    from_file = load("arm.xml")
    built, _ = make_plant(ArmParams.paper(), Water(), mode="none")
    for name in (*plant.LINK_NAMES, "base"):
        a, b = from_file.body(name), built.body(name)
        for attr in ("pos", "quat", "mass", "ipos", "iquat", "inertia"):
            same = np.allclose(getattr(a, attr), getattr(b, attr), rtol=1e-14, atol=1e-15)
            assert same, (name, attr)
    for name in ("link1_geom", "link2_geom", "link3_geom"):
        assert np.allclose(from_file.geom(name).size, built.geom(name).size, atol=1e-15)
        assert np.allclose(from_file.geom(name).pos, built.geom(name).pos, atol=1e-15)


@pytest.mark.parametrize(
    "arm",
    [
        ArmParams.paper(),
        ArmParams(
            d1=0.15,
            links=(
                LinkParams("link1", 0.12, 0.08, 2.0),
                LinkParams("link2", 0.35, 0.09, 10.0),
                LinkParams("link3", 0.3, 0.07, 6.0),
            ),
            payload=None,
        ),
    ],
    ids=["paper", "other-geometry"],
)
def test_plant_tool_site_follows_kinematics(
    arm: ArmParams, rng: np.random.Generator, make_plant: PlantFactory
) -> None:
    model, data = make_plant(arm, Water(), mode="none")
    for _ in range(50):
        q = rng.uniform(-math.pi, math.pi, 3)
        plant.set_state(model, data, q, np.zeros(3))
        assert np.allclose(plant.tool_position(model, data), kinematics.forward(arm, q), atol=1e-14)
        assert np.allclose(data.sensor("tool_pos").data, kinematics.forward(arm, q), atol=1e-14)
        for k, T in enumerate(kinematics.frames(arm, q)[:3]):
            body = data.body(plant.LINK_NAMES[k])
            assert np.allclose(body.xpos, T[:3, 3], atol=1e-14)
            assert np.allclose(body.xmat.reshape(3, 3), T[:3, :3], atol=1e-14)


def all_models() -> list[tuple[str, mujoco.MjModel]]:
    built = plant.build_model(ArmParams.paper(payload=10.0), Water(), mode="paper")
    return [("arm.xml", load("arm.xml")), ("scene.xml", load("scene.xml")), ("built", built)]


def test_every_element_is_named() -> None:
    for label, model in all_models():
        for kind, (obj, count) in NAMED_TYPES.items():
            first = 1 if kind == "body" else 0  # the world body is MuJoCo's own
            n = getattr(model, count)
            assert n > 0, (label, kind)
            names = [mujoco.mj_id2name(model, obj, i) for i in range(first, n)]
            assert all(names), f"{label}: unnamed {kind} among {names}"


def test_home_keyframe() -> None:
    arm = ArmParams.paper()
    for label, model in all_models():
        key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
        assert key >= 0, label
        home = model.key_qpos[key]
        assert np.allclose(home, HOME, atol=1e-15), label
        assert home[2] <= 0.0  # elbow up
    # inside the workspace, reached by the elbow-up inverse kinematics
    p = kinematics.forward(arm, HOME)
    assert np.allclose(kinematics.inverse(arm, p, elbow="up"), HOME, atol=1e-12)
