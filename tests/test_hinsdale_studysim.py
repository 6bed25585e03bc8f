"""issue 18: the published configuration against the study's own simulation of it.

The study (``hkolano/UVMS-SysID-with-EAs``) simulated thirteen trials with its own
RigidBodyDynamics.jl model; hydroarm replays them with its published configuration.
Two implementations of one model on the same input: the comparison is an independent
check of hydroarm's reading of the configuration, not of hydroarm against itself.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hydroarm import cli
from hydroarm.hinsdale import config, data, studysim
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
    assert set(entry["variants"]) == {"dry_arm", "no_added_mass", *studysim.SENSITIVITY}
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
