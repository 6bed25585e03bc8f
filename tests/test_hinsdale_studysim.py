"""issue 18: the published configuration against the study's own simulation of it.

The study (``hkolano/UVMS-SysID-with-EAs``) simulated thirteen trials with its own
RigidBodyDynamics.jl model; hydroarm replays them with its published configuration.
Two implementations of one model on the same input: the comparison is an independent
check of hydroarm's reading of the configuration, not of hydroarm against itself.
"""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hydroarm import cli
from hydroarm.hinsdale import config, data, model, studysim, urdf
from hydroarm.hinsdale.config import Params
from hydroarm.reports.hinsdale import study_note, studysim_text
from hydroarm.uvms.plant import roll_pitch_yaw

SIMS = studysim.shipped_folder()
#: The study's header, in its order (MainPitchValidation.jl's ``combo_df``).
HEADER = (
    [f"qs{k}" for k in range(1, 11)]
    + [f"vs{k}" for k in range(1, 11)]
    + ["time_secs", "roll", "pitch"]
    + [f"axis_{a}_pos" for a in "abcde"]
    + [f"axis_{a}_vel" for a in "abcde"]
)


def write_study_csv(trial: data.Trial, path: Path) -> None:
    """``trial`` (a study simulation read back) in the study's own file format."""
    rpy = np.array([roll_pitch_yaw(q) for q in trial.imu_quat])
    joints = trial.joints - np.array(config.JOINT_OFFSETS)
    lines = [",".join(HEADER)]
    for i, t in enumerate(trial.joint_time):
        qs = [*rpy[i], *trial.mocap_pos[i], *joints[i]]
        vs = [*trial.imu_rate[i], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        rest = [0.0] * 12  # the study's IMU columns and the record, unused here
        lines.append(",".join(repr(float(v)) for v in [*qs, *vs, t, *rest]))
    path.write_text("\n".join(lines) + "\n")


def test_the_shipped_simulations_are_the_studys_thirteen_and_no_shipped_trial() -> None:
    codes = studysim.available(SIMS)
    assert len(codes) == 13 and all(c.startswith("_alt_") for c in codes)
    assert set(codes).isdisjoint(data.SHIPPED)
    assert sum(p.stat().st_size for p in SIMS.glob("*.npz")) < 1e6
    assert "study_sim" in (data.shipped_folder() / "README.md").read_text()


def test_the_studys_file_format_reads_as_the_shipped_form(tmp_path: Path) -> None:
    shipped = studysim.read(SIMS, "_alt_008-1")
    write_study_csv(shipped, tmp_path / "_alt_008-1.csv")
    original = studysim.read(tmp_path, "_alt_008-1")  # the study's form wins in its folder
    assert original.source == str(tmp_path / "_alt_008-1.csv")
    for name in ("joint_time", "joints", "imu_quat", "imu_rate", "mocap_pos", "mocap_quat"):
        a, b = getattr(original, name), getattr(shipped, name)
        if name.endswith("quat"):  # a quaternion and its negative are one attitude
            b = b * np.sign(np.sum(a * b, axis=1))[:, None]
        np.testing.assert_allclose(a, b, atol=1e-12, err_msg=name)
    # the attitude read back is the study's roll, pitch, yaw (Z-Y-X) of the file
    rpy = np.array([roll_pitch_yaw(q) for q in original.imu_quat])
    table = data.read_csv(tmp_path / "_alt_008-1.csv", ("qs1", "qs2", "qs3"))
    np.testing.assert_allclose(rpy, table[:, 1:], atol=1e-12)


def test_a_garbled_study_file_is_refused_naming_it(tmp_path: Path) -> None:
    path = tmp_path / "_alt_001-0.csv"
    path.write_text("time_secs,qs1,qs2\n0.0,0.1,0.2\n0.04,0.1,0.2\n")
    with pytest.raises(data.DataError, match=r"_alt_001-0\.csv: no column 'qs3'"):
        studysim.read(tmp_path, "_alt_001-0")
    with pytest.raises(data.DataError, match="no simulation _alt_002-0"):
        studysim.read(tmp_path, "_alt_002-0")


def test_the_published_configuration_reproduces_the_studys_own_simulation() -> None:
    # _alt_009-1: the vehicle pitches through 16 degrees as the arm moves
    (c,) = studysim.run(SIMS, ["_alt_009-1"])
    assert c.motion["pitch_rmse_deg"] > 5.0
    assert c.metrics["roll_rmse_deg"] < 0.05 and c.metrics["pitch_rmse_deg"] < 0.1
    assert np.max(np.degrees(c.replay.joint_rmse)) < 0.05  # the joints follow the study's
    # what the check resolves: the damping's other reading (errata H1) is far off, and a
    # tenth more rotational damping or a millimetre on the righting arm are seen
    v = c.variants
    assert v["damping as named (errata H1)"]["pitch_rmse_deg"] > 10 * c.metrics["pitch_rmse_deg"]
    for name in ("rotational damping × 1.1", "centre of buoyancy 1 mm higher"):
        assert v[name]["pitch_rmse_deg"] > 2 * c.metrics["pitch_rmse_deg"], name
    # with the study's own inertias the two agree closer still: the rest is the inertia
    closer = v[model.STUDY_INERTIA]
    assert closer["pitch_rmse_deg"] < 0.3 * c.metrics["pitch_rmse_deg"]
    assert closer["roll_rmse_deg"] < 0.02 and closer["pitch_rmse_deg"] < 0.02
    text = studysim_text([c])
    assert "| _alt_009-1 |" in text and "runs the damping as run" in text
    worst = max(c.metrics["roll_rmse_deg"], c.metrics["pitch_rmse_deg"])
    assert f"within {worst:.2f}° RMS on each of its 1 saved" in study_note([c])


def test_validate_hinsdale_sim_writes_its_outputs(tmp_path: Path, capsys) -> None:
    out = tmp_path / "out"
    rc = cli.main(["validate", "hinsdale-sim", "--trials", "_alt_008-1", "--out", str(out),
                   "--quiet"])  # fmt: skip
    assert rc == 0
    doc = json.loads((out / "crosscheck.json").read_text())
    entry = doc["trials"]["_alt_008-1"]
    assert entry["roll_rmse_deg"] < 0.05 and entry["pitch_rmse_deg"] < 0.05
    assert set(entry["variants"]) == {
        "dry_arm",
        "no_added_mass",
        model.STUDY_INERTIA,
        *studysim.SENSITIVITY,
    }
    assert doc["summary"]["published"]["median_roll_rmse_deg"] == entry["roll_rmse_deg"]
    assert (out / "_alt_008-1.png").stat().st_size > 0
    assert "| _alt_008-1 |" in (out / "table.md").read_text()
    assert "1 simulations of the study" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--published"], "--published is not for hinsdale-sim"),
        (["--data", "{tmp}"], "no simulations there"),
        (["--trials", "12-0"], "12-0"),
    ],
)
def test_validate_hinsdale_sim_refuses_bad_input_in_one_line(
    tmp_path: Path, capsys, argv: list[str], message: str
) -> None:
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    rc = cli.main(["validate", "hinsdale-sim", *argv, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and message in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def _urdf_import(tmp_path: Path, fuse: bool) -> mujoco.MjModel:
    """MuJoCo's own URDF import of the shipped file (fixed links fused or kept)."""
    text = urdf.path().read_text()
    if not fuse:
        text = text.replace(
            '<robot name="bluerov">',
            '<robot name="bluerov"><mujoco><compiler fusestatic="false"/></mujoco>',
        )
    path = tmp_path / "study.urdf"
    path.write_text(text)
    return mujoco.MjModel.from_xml_path(str(path))


def test_the_study_urdf_reads_as_mujocos_own_urdf_import(tmp_path: Path) -> None:
    ours = urdf.inertias()
    fused, apart = _urdf_import(tmp_path, True), _urdf_import(tmp_path, False)
    # the moving links from the fused import (the wrist carries the jaw's three links),
    # the vehicle and the arm's base, welded to the world there, from the other
    for m, links in (
        (fused, ("r5m_shoulder_link", "r5m_upper_arm_link", "r5m_forearm_link", "r5m_wrist_link")),
        (apart, ("vehicle_frame", "r5m_base_link")),
    ):
        for link in links:
            ref = urdf.of_body(m, m.body(link).id)
            got = ours[link]
            assert got.mass == pytest.approx(ref.mass, abs=1e-12), link
            np.testing.assert_allclose(got.com, ref.com, atol=1e-12, err_msg=link)
            np.testing.assert_allclose(got.about_com, ref.about_com, atol=1e-12, err_msg=link)
    assert ours["r5m_wrist_link"].mass == pytest.approx(0.559 + 0.01 + 0.05 + 0.05)
    # a difference of two bodies is not always a body: the check that guards it
    rod = urdf.Inertia.at_com(1.0, np.zeros(3), np.diag([1e-3, 1e-3, 0.0]))
    assert urdf.is_rigid(rod) and not urdf.is_rigid(rod - urdf.Inertia.at_com(
        0.5, np.zeros(3), np.diag([0.0, 0.0, 1e-4])))  # fmt: skip
    assert not urdf.is_rigid(urdf.Inertia.at_com(1.0, np.zeros(3), np.diag([1e-3, 1e-3, 3e-3])))
    assert ours["vehicle_frame"].mass == 25.14


def test_the_arms_frames_are_the_study_urdfs_link_frames(tmp_path: Path) -> None:
    m = _urdf_import(tmp_path, False)
    d = mujoco.MjData(m)
    p = model.build(Params(), "no_added_mass")
    ours = mujoco.MjData(p.model)
    pairs = {"arm/shoulder_link": "r5m_shoulder_link", "arm/upper_arm": "r5m_upper_arm_link",
             "arm/forearm": "r5m_forearm_link", "arm/wrist_link": "r5m_wrist_link"}  # fmt: skip
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform([-3.0, 0.0, 0.0, -2.8], [3.0, 3.4, 3.4, 2.8])
        d.qpos[:] = q
        ours.qpos[p.qpos] = q  # the study's joint angles are hydroarm's (no offsets)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_kinematics(p.model, ours)
        base_ours, base_study = p.model.body("arm/base").id, m.body("r5m_base_link").id
        for mine, theirs in pairs.items():
            a, b = p.model.body(mine).id, m.body(theirs).id
            rel = ours.xmat[base_ours].reshape(3, 3).T
            pos = rel @ (ours.xpos[a] - ours.xpos[base_ours])
            rot = rel @ ours.xmat[a].reshape(3, 3)
            rel_s = d.xmat[base_study].reshape(3, 3).T
            pos_s = rel_s @ (d.xpos[b] - d.xpos[base_study])
            rot_s = rel_s @ d.xmat[b].reshape(3, 3)
            # the URDF rounds its right angles (1.57075, 3.1415): 1e-4 rad at most
            assert np.max(np.abs(pos - pos_s)) < 1e-4, mine
            assert np.max(np.abs(rot - rot_s)) < 5e-4, mine


def test_the_study_inertia_variant_has_the_studys_inertias_and_the_same_weights() -> None:
    p = model.build(Params(), model.STUDY_INERTIA)
    base = model.build(Params(), "no_added_mass")
    study = urdf.inertias()
    for body, link in urdf.BODIES.items():
        got = urdf.own(p.model, body)
        assert got.mass == pytest.approx(study[link].mass, abs=1e-12), body
        np.testing.assert_allclose(got.about_origin, study[link].about_origin, atol=1e-12)
    # the same weights and buoyancy, at the same points: the same static forces at a
    # tilted pose (gravity less the passive forces on every dof, velocities zero)
    forces = []
    for plant_ in (p, base):
        d = mujoco.MjData(plant_.model)
        d.qpos[3:7] = Rotation.from_euler("ZYX", [0.3, 0.2, -0.15]).as_quat(scalar_first=True)
        d.qpos[plant_.qpos] = [0.4, 1.2, 0.9, -0.5]
        mujoco.mj_forward(plant_.model, d)
        forces.append(d.qfrc_bias - d.qfrc_passive)
    np.testing.assert_allclose(forces[0], forces[1], rtol=0.0, atol=1e-10)
    assert p.model.body_subtreemass[1] == pytest.approx(study["vehicle_frame"].mass + sum(
        study[link].mass for link in list(urdf.BODIES.values())[1:]
    ))  # fmt: skip


def test_a_garbled_urdf_is_refused_naming_it(tmp_path: Path) -> None:
    with pytest.raises(data.DataError, match="no such file"):
        urdf.inertias(tmp_path / "missing.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot><link name='a'>")
    with pytest.raises(data.DataError, match=r"bad\.urdf: not readable XML"):
        urdf.inertias(bad)
    bad.write_text(
        "<robot><link name='a'><inertial><mass value='heavy'/>"
        "<inertia ixx='1' iyy='1' izz='1' ixy='0' ixz='0' iyz='0'/></inertial></link></robot>"
    )
    with pytest.raises(data.DataError, match=r"link a mass: expected a finite number, got 'heavy'"):
        urdf.inertias(bad)
