"""issue 18: the Hinsdale 2023 trials — reader, configuration, replay, validate, identify."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from hydroarm import cli
from hydroarm.hinsdale import config, data, identify, model, replay

SHIPPED = data.shipped_folder()


def _shipped(code: str = "012-1") -> data.Trial:
    return data.read_shipped(data.shipped_path(SHIPPED, code))


def _num(x: float) -> str:
    return repr(float(x))


def write_original(trial: data.Trial, folder: Path, every: int = 1) -> None:
    """``trial`` in the data set's own file format (its columns, order and header)."""
    folder.mkdir(parents=True, exist_ok=True)
    code = trial.code
    js = ["time_secs," + ",".join(f"axis_{a}_pos" for a in "abcde")
          + "," + ",".join(f"axis_{a}_vel" for a in "abcde")]  # fmt: skip
    for t, (e, d, c, b) in zip(trial.joint_time[::every], trial.joints[::every], strict=True):
        js.append(",".join(map(_num, [t, 0.0, b, c, d, e, 0.0, 0.0, 0.0, 0.0, 0.0])))
    imu = ["time_secs,x_ori,y_ori,z_ori,w_ori,x_angvel,y_angvel,z_angvel,x_linacc,y_linacc,"
           "z_linacc"]  # fmt: skip
    for t, (w, x, y, z), r in zip(trial.imu_time, trial.imu_quat, trial.imu_rate, strict=True):
        imu.append(",".join(map(_num, [t, x, y, z, w, *r, 0.0, 0.0, 9.81])))
    mocap = ["time_secs,x_pose,y_pose,z_pose,x_ori,y_ori,z_ori,w_ori,roll,pitch,yaw"]
    for t, p, (w, x, y, z) in zip(trial.mocap_time, trial.mocap_pos, trial.mocap_quat, strict=True):
        mocap.append(",".join(map(_num, [t, *p, x, y, z, w, 0.0, 0.0, 0.0])))
    for name, lines in (("joint_states", js), ("imu", imu), ("mocap", mocap)):
        (folder / f"traj{code}_{name}.csv").write_text("\n".join(lines) + "\n")
    (folder / f"metadata_{code}.yml").write_text(f"start_time: {trial.start_time}\n")


def test_shipped_data_are_the_26_trials_with_licence_and_are_small() -> None:
    assert data.available(SHIPPED) == sorted(data.SHIPPED) and len(data.SHIPPED) == 26
    assert set(data.TRAINING).isdisjoint(data.TEST)
    assert "MIT License" in (SHIPPED / "LICENSE").read_text()
    assert "Hannah Kolano" in (SHIPPED / "README.md").read_text()
    assert sum(p.stat().st_size for p in SHIPPED.glob("*.npz")) < 2.5e6


def test_reader_of_the_original_format_equals_the_shipped_form(tmp_path: Path) -> None:
    shipped = _shipped("012-1")
    write_original(shipped, tmp_path)
    original = data.read_trial(tmp_path, "012-1")  # the original form wins in its folder
    assert original.source == str(tmp_path)
    for name in ("joint_time", "joints", "imu_time", "imu_quat", "imu_rate", "mocap_pos"):
        np.testing.assert_allclose(getattr(original, name), getattr(shipped, name), atol=1e-12)
    assert original.start_time == shipped.start_time
    # and the shipped form written from it reads back within float32 rounding
    again = data.read_shipped(data.write_shipped(original, tmp_path / "npz"))
    np.testing.assert_allclose(again.joints, original.joints, atol=1e-6)


@pytest.mark.parametrize(
    ("damage", "words"),
    [
        (lambda f: (f / "traj012-1_imu.csv").unlink(), ("traj012-1_imu.csv", "no such file")),
        (
            lambda f: (f / "metadata_012-1.yml").write_text("start_time: [1, 2]\n"),
            ("metadata_012-1.yml", "line 1"),
        ),
        (
            lambda f: (f / "metadata_012-1.yml").write_text("other: 1\n"),
            ("metadata_012-1.yml", "no start_time"),
        ),
        (
            lambda f: _edit(f / "traj012-1_mocap.csv", 5, lambda r: r.replace(",", ",x", 1)),
            ("traj012-1_mocap.csv", "line 5", "not a number"),
        ),
        (
            lambda f: _edit(f / "traj012-1_joint_states.csv", 7, lambda r: r + ",1"),
            ("traj012-1_joint_states.csv", "line 7", "fields"),
        ),
        (
            lambda f: _edit(f / "traj012-1_imu.csv", 1, lambda r: r.replace("w_ori", "w")),
            ("traj012-1_imu.csv", "no column 'w_ori'"),
        ),
        (
            lambda f: _edit(f / "traj012-1_imu.csv", 9, lambda r: "0.0" + r[r.index(",") :]),
            ("traj012-1_imu.csv", "does not increase"),
        ),
        (
            lambda f: _edit(f / "traj012-1_imu.csv", 9, lambda r: _field(r, 2, "nan")),
            ("traj012-1_imu.csv", "not finite"),
        ),
    ],  # fmt: skip
)
def test_garbled_original_files_are_refused_in_one_line_naming_the_file(
    tmp_path: Path, damage, words, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "data"
    write_original(_shipped("012-1"), folder, every=3)
    damage(folder)
    with pytest.raises(data.DataError) as err:
        data.read_trial(folder, "012-1")
    for w in words:
        assert w in str(err.value)
    assert "\n" not in str(err.value)
    out = tmp_path / "out"
    argv = ["validate", "hinsdale", "--data", str(folder), "--out", str(out), "--quiet"]
    assert cli.main([*argv, "--published"]) == 2
    assert "Traceback" not in capsys.readouterr().err
    assert not out.exists()


def _field(row: str, index: int, value: str) -> str:
    fields = row.split(",")
    fields[index] = value
    return ",".join(fields)


def _edit(path: Path, line: int, change) -> None:
    lines = path.read_text().splitlines()
    lines[line - 1] = change(lines[line - 1])
    path.write_text("\n".join(lines) + "\n")


def test_garbled_shipped_files_are_refused(tmp_path: Path) -> None:
    bad = tmp_path / "012-1.npz"
    bad.write_bytes(b"PK\x03\x04 not a zip" * 50)
    with pytest.raises(data.DataError, match="012-1.npz: not a readable .npz"):
        data.read_shipped(bad)
    arrays = dict(np.load(data.shipped_path(SHIPPED, "012-1")))
    arrays["joints"] = arrays["joints"][:, :3]
    np.savez(bad, **arrays)
    with pytest.raises(data.DataError, match="joints has shape"):
        data.read_shipped(bad)
    arrays = dict(np.load(data.shipped_path(SHIPPED, "012-1")))
    arrays["imu_quat"] = np.array(["a"] * len(arrays["imu_time"]))
    np.savez(bad, **arrays)
    with pytest.raises(data.DataError, match="imu_quat has type"):
        data.read_shipped(bad)


def test_one_buoyancy_carries_the_sum_and_moment_of_every_fixed_force() -> None:
    params = config.Params(cob_dx=0.003)
    force, centre = model.buoyancy(params)
    w = config.RIGID_MASS * config.GRAVITY
    base = config.DENSITY * config.ARMBASE_VOLUME * config.GRAVITY
    forces = [(f.force, np.array(f.point)) for f in config.FORCES]
    forces[0] = (forces[0][0], forces[0][1] + [0.003, 0, 0])
    forces.append((base, np.add(config.MOUNT, config.ARMBASE_COB)))
    assert force - w == pytest.approx(sum(f for f, _ in forces), rel=1e-12)
    moment = sum(f * c for f, c in forces)
    np.testing.assert_allclose(force * centre - w * np.array(config.RIGID_COM), moment, atol=1e-12)
    p = model.build(params)
    h = model.vehicle_hydro(params, "full")
    assert h.volume * config.DENSITY * config.GRAVITY == pytest.approx(force)
    # the damping as run: the large coefficients on the rotation (the joint's [w; v])
    np.testing.assert_array_equal(h.angular_linear, [4.03, 6.22, 5.18])
    np.testing.assert_array_equal(h.skin_friction, [0.07, 0.07, 0.07])
    np.testing.assert_allclose(p.model.site("vehicle_cob").pos, centre)
    # the rigid and added inertia add up to the source's lumped URDF inertia
    np.testing.assert_allclose(
        config.rigid_inertia() + config.added_inertia(), [0.228, 0.381, 0.4185]
    )


def test_the_published_model_rests_near_the_measured_attitude() -> None:
    trial = _shipped("003-0")
    p = model.build()
    roll, pitch = np.degrees(model.equilibrium(p, model.joint_angles(trial.joints[0]), 30.0))
    imu = np.degrees(replay.roll_pitch_yaw(trial.imu_quat[0])[:2])
    assert abs(roll - imu[0]) < 0.5 and abs(pitch - imu[1]) < 1.0


def test_validate_one_shipped_trial(tmp_path: Path) -> None:
    # issue 18 asks for a test of validate on one trial that runs in under a minute: this
    # one takes about 3 s (pytest --durations); its speed is not asserted, so that a busy
    # machine cannot fail it (the standards: speed belongs in benchmarks)
    out = tmp_path / "out"
    argv = ["validate", "hinsdale", "--trials", "012-1", "--out", str(out), "--quiet"]
    assert cli.main(argv) == 0
    doc = json.loads((out / "validation.json").read_text())
    keys = set(replay.METRICS)
    trial = doc["trials"]["012-1"]
    assert set(trial) == keys | {"baselines"}
    assert set(trial["baselines"]) == {"hold", "dry_arm", "no_added_mass"}
    assert all(set(b) == keys for b in trial["baselines"].values())
    assert set(doc["median"]) == keys | {"baselines"}
    assert trial["roll_rmse_deg"] < trial["baselines"]["hold"]["roll_rmse_deg"]
    assert doc["source_judgement"] == {}  # the data set's authors say nothing of 012-1
    assert (out / "012-1.png").stat().st_size > 10_000
    assert "| 012-1 |" in (out / "table.md").read_text()
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


def test_a_trial_in_the_original_format_runs_with_the_same_command(tmp_path: Path) -> None:
    write_original(_shipped("015-0"), tmp_path / "orig")
    out = tmp_path / "out"
    argv = ["validate", "hinsdale", "--data", str(tmp_path / "orig"), "--out", str(out)]
    assert cli.main([*argv, "--published", "--quiet"]) == 0
    doc = json.loads((out / "validation.json").read_text())
    assert list(doc["trials"]) == ["015-0"]
    assert doc["source_judgement"] == {"015-0": "the arm speeds up midway"}


def test_the_identified_table_round_trips(tmp_path: Path) -> None:
    fitted = config.Params(
        cob_dx=0.001, rot_damping=0.4, imu_pitch=-0.01, buoyancy_offset=-0.12,
        trans_linear=12.0, trans_quadratic=37.5, current_x=0.004, current_y=-0.011,
    )  # fmt: skip
    fit = identify.Fit(
        params=fitted,
        sigma={f: 0.1 for f in config.PARAMETERS},
        evaluations=3,
        cost_before=2.0,
        cost_after=1.0,
        test_before=(1.0, 1.5),
        test_after=(0.8, 0.9),
        training=data.TRAINING,
        test=data.TEST,
        heave_evaluations=4,
        position_cost_before=0.5,
        position_cost_after=0.05,
        test_attitude_stage=(0.81, 0.91),
        test_position=(0.4, 0.41, 0.06),
    )
    path = tmp_path / "fit.toml"
    identify.write_table(fit, path)
    assert config.read_params(path) == fitted
    assert identify.read_confidence(path)["trans_quadratic"] == 0.1
    assert "1.50 → 0.90" in identify.read_summary(path)
    assert "0.400 → 0.060 m" in identify.read_summary(path)
    assert identify.read_fit(path)["test_median_position_rmse_m"] == [0.4, 0.41, 0.06]
    # a table without the heave set (the attitude stage's) reads as the published heave set
    path.write_text("[hinsdale]\ncob_dx = 0.001\n")
    assert config.read_params(path) == config.Params(cob_dx=0.001)


def test_the_heave_parameters_move_the_simulated_position_as_physics_says() -> None:
    trial = _shipped("012-3")  # the shortest trial (12.8 s)
    runs = {
        name: replay.replay(trial, model.build(config.Params(**kw)))
        for name, kw in {
            "published": {},
            "buoyant": {"buoyancy_offset": 0.2},
            "heavy": {"buoyancy_offset": -0.2},
            "damped": {"trans_linear": 300.0, "trans_quadratic": 300.0},
            "current": {"trans_linear": 300.0, "trans_quadratic": 300.0, "current_x": 0.05},
        }.items()
    }
    z = {k: r.sim_pos[-1, 2] - r.sim_pos[0, 2] for k, r in runs.items()}
    # 0.2 N more buoyancy on about 31 kg (rigid, added and arm) for 12.7 s: + ~0.5 m
    assert 0.3 < z["buoyant"] - z["published"] < 0.7
    assert z["heavy"] - z["published"] == pytest.approx(z["published"] - z["buoyant"], rel=0.1)
    # damping brakes the start's rise (0.03 m/s) that the published model coasts on
    assert abs(z["damped"]) < 0.5 * abs(z["published"])
    # a current along the pool's +x carries the damped vehicle along +x
    dx = runs["current"].sim_pos[-1, 0] - runs["damped"].sim_pos[-1, 0]
    assert 0.1 < dx < 0.05 * 12.8
    # the forces act at the vehicle's origin: the attitude barely moves (< 0.05 deg)
    gap = np.degrees(np.abs(runs["buoyant"].sim - runs["published"].sim)).max()
    assert gap < 0.05
    # the net buoyancy: the configuration's +0.028 N (errata H6), plus the offset
    base = model.net_buoyancy(model.build())
    assert base == pytest.approx(0.028, abs=0.001)
    offset = model.net_buoyancy(model.build(config.Params(buoyancy_offset=0.2)))
    assert offset - base == pytest.approx(0.2, abs=1e-9)


def _synthetic(trial: data.Trial, params: config.Params) -> data.Trial:
    """``trial`` with its motion capture replaced by the replay of ``params``."""
    r = replay.replay(trial, model.build(params))
    quat = np.stack([np.interp(r.time, trial.mocap_time, trial.mocap_quat[:, k])
                     for k in range(4)], axis=1)  # fmt: skip
    quat /= np.linalg.norm(quat, axis=1)[:, None]
    start = trial.window[0]
    keep = trial.imu_time >= start
    v0 = (r.sim_pos[1] - r.sim_pos[0]) / (r.time[1] - r.time[0])
    first = r.sim_pos[0] - v0 * (r.time[0] - start)  # the line back to the window's start
    return dataclasses.replace(
        trial, mocap_time=np.concatenate([[start], r.time]),
        mocap_pos=np.concatenate([first[None], r.sim_pos]),
        mocap_quat=np.concatenate([quat[:1], quat]),
        imu_time=trial.imu_time[keep], imu_quat=trial.imu_quat[keep],
        imu_rate=trial.imu_rate[keep],
    )  # fmt: skip


def test_the_heave_stage_recovers_known_heave_parameters() -> None:
    truth = config.Params(buoyancy_offset=0.15, trans_quadratic=80.0)
    trial = _synthetic(_shipped("012-3"), truth)
    stage = identify.fit_stage(
        identify.position_residuals, [trial], config.Params(),
        ("buoyancy_offset", "trans_quadratic"), max_iterations=8,
    )  # fmt: skip
    # within the synthetic start's own mismatch (its initial velocity is refitted from
    # the replayed positions: 2 mm RMS at the truth) and the valley between the two
    assert stage.cost_after < 5e-3 * stage.cost_before
    assert stage.params.buoyancy_offset == pytest.approx(0.15, rel=0.2)
    assert stage.params.trans_quadratic == pytest.approx(80.0, rel=0.15)
    assert stage.params.cob_dx == 0.0  # the attitude set held


def test_the_heave_stage_leaves_out_the_forced_starts() -> None:
    trials = [data.read_shipped(data.shipped_path(SHIPPED, c)) for c in data.TRAINING]
    free = {t.code for t in identify.free_starts(trials)}
    assert set(data.TRAINING) - free == {"003-1", "005-1", "006-3", "009-1"}
    p = model.build()
    assert identify.start_speed(_shipped("009-1"), p) > 0.15  # 15 cm/s up, lost in a second


def test_identify_fits_both_sets_and_validate_reads_its_table(tmp_path: Path) -> None:
    out = tmp_path / "fit.toml"
    argv = ["identify", "--trials", "012-3", "--test", "015-0", "--max-iterations", "2",
            "--heave-iterations", "2", "--out", str(out), "--quiet"]  # fmt: skip
    assert cli.main(argv) == 0
    params = config.read_params(out)
    assert params.trans_quadratic != 1.0 and params.cob_dz != 0.0
    fit = identify.read_fit(out)
    assert fit["heave_evaluations"] >= len(config.HEAVE) + 1
    assert len(fit["test_median_position_rmse_m"]) == 3
    # validate's default: the table's attitude set, the heave as published; --heave: all
    published = config.Params()
    for flags, heave in (((), published), (("--heave",), params)):
        val = tmp_path / f"val{len(flags)}"
        argv = ["validate", "hinsdale", "--trials", "015-0", "--params", str(out), "--out",
                str(val), *flags, "--quiet"]  # fmt: skip
        assert cli.main(argv) == 0
        doc = json.loads((val / "validation.json").read_text())
        used = doc["settings"]["parameters"]
        assert used["cob_dz"] == params.cob_dz and used["joint_lead"] == params.joint_lead
        assert all(used[n] == getattr(heave, n) for n in config.HEAVE)
        assert (
            doc["identification"]["test_median_position_rmse_m"]
            == fit["test_median_position_rmse_m"]
        )


def test_the_shipped_identified_table_is_what_validate_reads() -> None:
    params = config.read_params(config.identified_path())
    assert params != config.Params()  # fitted, not the published values


def test_the_trim_makes_the_measured_start_a_rest() -> None:
    # the trim is the moment that holds the measured initial attitude with the arm at its
    # first pose: held there, still, the trimmed vehicle stays put; untrimmed, it turns
    # to the model's own rest (tenths of a degree away on this trial)
    trial = _shipped("012-3")
    p = model.build()
    qpos, _ = replay.initial_state(trial, p, trial.window[0] + replay.MARGIN)
    trim = replay.trim_moment(p, qpos)
    drift = {}
    for name, moment in (("trimmed", trim), ("untrimmed", np.zeros(3))):
        d = mujoco.MjData(p.model)
        d.qpos[:] = qpos
        d.qfrc_applied[3:6] = moment
        mujoco.mj_forward(p.model, d)
        model.hold_pose(p, d, qpos[p.qpos], 3.0)
        start = replay.roll_pitch_yaw(qpos[3:7])[:2]
        drift[name] = np.degrees(np.abs(replay.roll_pitch_yaw(d.qpos[3:7])[:2] - start)).max()
    # (what is left: the servo's first steps, the vehicle's slow rise on its +0.028 N)
    assert drift["trimmed"] < 0.02
    assert drift["untrimmed"] > 0.1
    # the moment is small: the buoyancy's line of action moved by under a millimetre
    lift, _ = config.buoyancy(config.Params())
    assert np.linalg.norm(trim[:2]) / lift < 1e-3


def test_validate_trim_carries_each_trials_own_trim(tmp_path: Path) -> None:
    out = tmp_path / "out"
    argv = ["validate", "hinsdale", "--published", "--trim", "--trials", "012-3", "--out",
            str(out), "--quiet"]  # fmt: skip
    assert cli.main(argv) == 0
    doc = json.loads((out / "validation.json").read_text())
    assert doc["settings"]["parameters"]["trim"] is True
    trial = doc["trials"]["012-3"]
    p = model.build()
    t = _shipped("012-3")
    expected = replay.trim_moment(p, replay.initial_state(t, p, t.window[0] + replay.MARGIN)[0])
    assert trial["trim_moment_Nm"] == pytest.approx(expected.tolist(), abs=1e-12)
    untrimmed = replay.scores(replay.replay(t, p))
    # this still trial's error is its start's offset, which the trim removes
    assert trial["pitch_rmse_deg"] < 0.5 * untrimmed["pitch_rmse_deg"]


def test_identify_trim_fits_the_trimmed_set_and_validate_reads_it(tmp_path: Path) -> None:
    out = tmp_path / "fit.toml"
    argv = ["identify", "--trim", "--trials", "012-3", "--test", "015-0", "--max-iterations",
            "2", "--heave-iterations", "0", "--out", str(out), "--quiet"]  # fmt: skip
    assert cli.main(argv) == 0
    params = config.read_params(out)
    assert params.trim
    published = config.Params()
    assert params.cob_dz != published.cob_dz  # fitted …
    for n in set(config.FITTED) - set(config.TRIMMED):
        assert getattr(params, n) == getattr(published, n)  # … the static offsets not
    assert set(identify.read_confidence(out)) >= set(config.TRIMMED)
    assert "each trial with its own trim" in identify.read_summary(out)
    val = tmp_path / "val"
    argv = ["validate", "hinsdale", "--trials", "015-0", "--params", str(out), "--out",
            str(val), "--quiet"]  # fmt: skip
    assert cli.main(argv) == 0
    doc = json.loads((val / "validation.json").read_text())
    assert doc["settings"]["parameters"]["trim"] is True
    assert "trim_moment_Nm" in doc["trials"]["015-0"]


def test_the_servo_holds_and_follows_the_record_under_the_arms_load() -> None:
    # the replay's servo feeds the joints' loads forward: the arm does not sag under its
    # own weight in water, which a PD of the same stiffness alone does
    p = model.build()
    q0 = model.joint_angles(_shipped("003-0").joints[0])
    sag = {}
    for name in ("servo", "pd alone"):
        d = mujoco.MjData(p.model)
        d.qpos[3:7] = [1, 0, 0, 0]
        d.qpos[p.qpos] = q0
        mujoco.mj_forward(p.model, d)
        if name == "servo":
            model.hold_pose(p, d, q0, 2.0)
        else:
            kp, kd = model.servo_gains(p, d)
            for _ in range(500):  # 2 s
                d.qfrc_applied[p.dofs] = kp * (q0 - d.qpos[p.qpos]) - kd * d.qvel[p.dofs]
                mujoco.mj_step(p.model, d)
        sag[name] = np.degrees(np.abs(d.qpos[p.qpos] - q0)).max()
    assert sag["servo"] < 0.01
    assert sag["pd alone"] > 0.5
    # a moving reference (the elbow up by 0.3 rad and back at 0.5 Hz, inside its limits)
    # is followed within a tenth of a degree
    d = mujoco.MjData(p.model)
    d.qpos[3:7] = [1, 0, 0, 0]
    d.qpos[p.qpos] = q0
    mujoco.mj_forward(p.model, d)
    dt, w, e = p.model.opt.timestep, np.pi, 0.15 * np.eye(4)[2]
    err = []
    for i in range(1000):  # 4 s
        t = i * dt
        if i % 12 == 0:
            gains = model.servo_gains(p, d)
        ref = (q0 + (1 - np.cos(w * t)) * e, w * np.sin(w * t) * e, w * w * np.cos(w * t) * e)
        d.qfrc_applied[p.dofs] = model.servo_torque(p, d, gains, *ref)
        mujoco.mj_step(p.model, d)
        err.append(d.qpos[p.qpos] - (q0 + (1 - np.cos(w * (t + dt))) * e))
    assert np.degrees(np.sqrt(np.mean(np.square(err)))) < 0.1


def test_a_replay_follows_the_recorded_joints() -> None:
    r = replay.replay(_shipped("012-3"), model.build())
    assert r.joint_rmse.shape == (4,)
    assert np.degrees(r.joint_rmse).max() < 0.3  # a PD alone: 1-2° at shoulder and elbow


def test_validate_trim_reads_the_shipped_trimmed_table(tmp_path: Path) -> None:
    params = config.read_params(config.trimmed_path())
    assert params.trim
    assert all(getattr(params, n) == 0.0 for n in set(config.FITTED) - set(config.TRIMMED))
    out = tmp_path / "out"
    assert cli.main(["validate", "hinsdale", "--trim", "--trials", "015-0", "--out", str(out),
                     "--quiet"]) == 0  # fmt: skip
    used = json.loads((out / "validation.json").read_text())["settings"]["parameters"]
    assert used == dataclasses.asdict(config.attitude_set_only(params))


def test_the_trim_section_reports_each_trials_replays() -> None:
    from hydroarm.hinsdale import report
    from hydroarm.reports import hinsdale as page

    codes = ["012-3"]
    trim_params = config.attitude_set_only(config.read_params(config.trimmed_path()))
    default = report.validate(SHIPPED, codes, config.Params())
    trimmed = report.validate(SHIPPED, codes, trim_params)
    text = page.trim_text(default, trimmed, trimmed, trim_params, {}, "the fit")
    r = trimmed[0]
    row = next(line for line in text.splitlines() if line.startswith("| 012-3 |"))
    assert f"{report.fmt(r.metrics['pitch_rmse_deg'])} |" in row
    assert f"{r.replay.trim[0]:+.3f}, {r.replay.trim[1]:+.3f}" in row
    # 012-3's trimmed replay beats hold in roll and pitch: the section says so
    assert r.metrics["pitch_rmse_deg"] < r.baselines["hold"]["pitch_rmse_deg"]
    assert "beats `hold` in roll and pitch on every test trial" in text


def test_the_data_sets_own_judgement_is_named_and_used_for_nothing() -> None:
    # the exclude list is the seven trials iteratethroughtestdata.jl leaves out
    assert set(data.SOURCE_EXCLUDED) & set(data.SHIPPED) == {"009-1", "012-3", "014-0", "014-1"}
    codes = (*data.SOURCE_EXCLUDED, *data.SOURCE_VERY_GOOD, *data.SOURCE_REMARKS)
    assert all(data.CODE_RE.match(c) for c in codes)
    assert data.source_judgement("014-0") == "excluded"
    assert data.source_judgement("006-3") == "very good"
    assert data.source_judgement("012-2") == "two joints reach their limits"
    assert data.source_judgement("012-1") == ""
    # the split does not follow it: excluded trials are trained on and tested
    assert "009-1" in data.TRAINING and "014-0" in data.TEST


def test_the_judgement_section_reports_the_kept_and_the_excluded_trials() -> None:
    from hydroarm.hinsdale import report
    from hydroarm.reports import hinsdale as page

    codes = ["014-0", "015-0"]
    params = config.attitude_set_only(config.read_params(config.identified_path()))
    default = report.validate(SHIPPED, codes, params)
    published = report.validate(SHIPPED, codes, config.Params())
    text = page.judgement_text(published, default, (), codes)
    r = default[0]
    assert r.code == "014-0"
    row = next(line for line in text.splitlines() if line.startswith("| 014-0 |"))
    beats = all(r.metrics[k] < r.baselines["hold"][k] for k in ("roll_rmse_deg", "pitch_rmse_deg"))
    assert row.endswith(f"| {'yes' if beats else 'no'} |") and "| excluded |" in row
    # 015-0 carries a remark but no exclusion: it is the one test trial kept here
    assert "| 015-0 | test | the arm speeds up midway |" in text
    kept = default[1].metrics
    assert (
        f"{report.fmt(kept['roll_rmse_deg'])} / {report.fmt(kept['pitch_rmse_deg'])}° with "
        "`validate`'s default" in text
    )
    if not beats:
        assert (
            "`hold` is as good as the default on 014-0, of which the authors exclude 014-0." in text
        )
    assert page.excluded_note(data.TEST).startswith("3 of the 9 test trials (012-3, 014-0, 014-1)")


def test_an_error_splits_into_its_offset_and_its_motion() -> None:
    from hydroarm.hinsdale import report
    from hydroarm.reports import hinsdale as page

    t = np.linspace(0.0, 1.0, 201)
    err = np.column_stack([0.7 + 0.2 * np.sin(2 * np.pi * t), -0.3 + 0.0 * t])
    err[5, 0] = np.nan
    mean, spread = page.split_error(err)
    rmse = np.sqrt(np.nanmean(err**2, axis=0))
    np.testing.assert_allclose(mean**2 + spread**2, rmse**2, rtol=1e-12)
    assert mean[1] == pytest.approx(-0.3) and spread[1] == pytest.approx(0.0, abs=1e-12)
    assert all(np.isnan(page.split_error(np.full((3, 2), np.nan))[0]))

    codes = ["015-0"]
    published = report.validate(SHIPPED, codes, config.Params())
    text = page.offset_and_motion(published, published, codes)
    r = published[0].replay
    m, sd = page.split_error(np.degrees(r.sim - r.imu))
    fm, fsd = page.split_error(np.degrees(r.mocap - r.imu))
    row = next(line for line in text.splitlines() if line.startswith("| published |"))
    assert row == "| published | " + " | ".join(report.fmt(v) for v in (*abs(m), *sd)) + " |"
    assert f"motion capture {report.fmt(fsd[0])}° / {report.fmt(fsd[1])}°." in text
    if np.all(abs(fm) > fsd):
        assert "disagree mostly by a constant offset, in roll and in pitch." in text


def test_validate_notes_a_trial_the_data_sets_authors_exclude(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["validate", "hinsdale", "--trials", "014-0", "015-0", "--out", str(tmp_path / "o")]
    assert cli.main([*argv, "--published", "--quiet"]) == 0
    notes = [line for line in capsys.readouterr().out.splitlines() if line.startswith("note:")]
    # 014-0 is on their exclude list, 015-0 only carries a remark
    assert notes == ["note: the data set's authors exclude 014-0 from their own comparisons"]


def test_the_later_trials_page_replays_only_what_is_not_shipped(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from hydroarm.reports import hinsdale_later

    folder = tmp_path / "hinsdale-data-2023"
    trial = _shipped("015-0")
    # the data set's layout: a shipped trial and two later ones (015-0's records under
    # the later codes: the page's pipeline is tested here, not the later trials' physics)
    for code in ("015-0", "019-1", "024-2"):
        write_original(dataclasses.replace(trial, code=code), folder, every=2)
    assert hinsdale_later.later_codes(folder) == ["019-1", "024-2"]
    out = tmp_path / "later.md"
    assert hinsdale_later.main(["--data", str(folder), "--out", str(out)]) == 0
    page = out.read_text()
    assert "| 019-1 |" in page and "| 024-2 |" in page and "| 015-0 |" not in page
    # the authors exclude 019-1 and call 024-2 very good: both reported, the medians of
    # every trial and of the kept ones given apart
    assert "019-1 (excluded)" in page and "024-2 (very good)" in page
    assert "| every trial (2) | published |" in page
    assert "| the trials the data set's authors keep (1) | published |" in page
    # only shipped trials there: refused in one line, nothing written
    only = tmp_path / "only_shipped"
    write_original(trial, only, every=2)
    assert hinsdale_later.main(["--data", str(only), "--out", str(tmp_path / "x.md")]) == 2
    assert "no trial there that is not shipped" in capsys.readouterr().err
    assert not (tmp_path / "x.md").exists()


@pytest.mark.parametrize("max_iterations, heave_iterations", [(1, 0), (0, 8), (6, 1)])
def test_identify_refuses_a_stage_that_would_take_no_step(
    max_iterations: int, heave_iterations: int
) -> None:
    """least_squares' first evaluation is the start: one would fit nothing, silently."""
    with pytest.raises(ValueError, match="2 or more"):
        identify.identify([], [], max_iterations=max_iterations,
                          heave_iterations=heave_iterations)  # fmt: skip
    with pytest.raises(ValueError, match="2 or more"):
        identify.fit_stage(identify.residuals, [], config.Params(), ("cob_dz",),
                           max_iterations=1)  # fmt: skip
