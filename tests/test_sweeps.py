"""Sweeps: specs and their errors, seeds, executors, the store, resume after a kill, report."""

import importlib.util
import json
import math
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from _sweep_sizes import LONG_SWEEP, LONG_SWEEP_EPISODES

from hydroarm import stats, sweeps

ROOT = Path(__file__).resolve().parents[1]
TASKS = ROOT / "tasks"
HAVE_RAY = importlib.util.find_spec("ray") is not None


def _spec(tmp_path: Path, body: str, name: str = "spec.toml") -> Path:
    path = tmp_path / name
    path.write_text(
        f'[sweep]\nbase = "{TASKS / "line_ideal.toml"}"\n' + body.lstrip("\n"), encoding="utf-8"
    )
    return path


SMALL = """
replicates = 2
seed = 11
[set]
"task.duration" = 0.6
[axes]
payload = [0.0, 4.0]
noise = { distribution = "uniform", low = 0.0, high = 0.02 }
"""


def _rows(out: Path) -> list[dict]:
    """Stored rows without the fields that depend on where and when they ran."""
    store = sweeps.open_store(out, must_exist=True)
    try:
        rows = store.rows()
    finally:
        store.close()
    for r in rows:
        for k in ("wall_s", "worker", "finished_at"):
            r.pop(k)
    return rows


# --- specs -----------------------------------------------------------------------------


def test_shipped_specs_parse_and_expand():
    for path in sorted(TASKS.glob("sweep_*.toml")):
        spec = sweeps.load_spec(path)
        tasks = sweeps.expand(spec)
        assert len({t.key for t in tasks}) == len(tasks), path
        grid = math.prod(len(a.values) for a in spec.axes if not a.distribution)
        # a UVMS spec (sweep_uvms_*) runs each of its schemes too
        per_point = len(spec.controllers) * max(1, len(spec.schemes))
        assert len(tasks) == grid * spec.replicates * per_point, path


def test_expansion_and_seeds_are_deterministic(tmp_path):
    spec = sweeps.load_spec(_spec(tmp_path, SMALL))
    a, b = sweeps.expand(spec), sweeps.expand(spec)
    assert [t.key for t in a] == [t.key for t in b]
    assert [t.doc for t in a] == [t.doc for t in b]
    assert len(a) == 2 * 2 * 2
    # common random numbers: one seed per replicate, for every grid point and controller
    seeds = {(t.replicate, t.seed) for t in a}
    assert len(seeds) == 2 and len({s for _, s in seeds}) == 2
    assert all(t.doc["task"]["seed"] == t.seed for t in a)
    noise = {t.replicate: t.params["noise"] for t in a}
    assert all(0.0 <= v < 0.02 for v in noise.values()) and noise[0] != noise[1]
    assert all(t.doc["sensor"]["noise_std"] == t.params["noise"] for t in a)
    other = sweeps.load_spec(_spec(tmp_path, SMALL.replace("seed = 11", "seed = 12"), "o.toml"))
    assert {t.seed for t in sweeps.expand(other)}.isdisjoint({t.seed for t in a})


@pytest.mark.parametrize(
    "body, message",
    [
        ("[axes]\nwind = [0.0, 1.0]\n", "unknown axis 'wind'"),
        ("[axes]\ndelay = [0.1]\n", "axis 'delay' is renamed: use actuator_time_constant"),
        ("[axes]\npayload = []\n", "payload: empty range"),
        ("[axes]\npayload = { start = 0.0, stop = 1.0, num = 0 }\n", "payload: empty range"),
        ("[axes]\npayload = { start = 2.0, stop = 2.0, num = 3 }\n", "payload: empty range"),
        (
            '[axes]\npayload = { distribution = "uniform", low = 3.0, high = 1.0 }\n',
            "payload: empty range",
        ),
        (
            '[axes]\npayload = { distribution = "gamma", k = 2.0 }\n',
            "payload: unknown distribution 'gamma'",
        ),
        (
            '[axes]\npayload = { distribution = "normal", mean = 1.0 }\n',
            r"payload: distribution 'normal' takes mean, std \(and optionally low, high\); "
            "missing std",
        ),
        (
            '[axes]\npayload = { distribution = "normal", mean = 1.0, std = -1.0 }\n',
            "normal needs std > 0",
        ),
        (
            '[axes]\npayload = { distribution = "uniform", low = 0.0, high = "x" }\n',
            "payload high: must be a finite number",
        ),
        ("[axes]\npayload = [-1.0, 2.0]\n", "payload = -1.0.*payload must be >= 0"),
        ('[axes]\n"plant.paylod" = [1.0]\n', r"plant.paylod = 1.0.*unknown key 'paylod'"),
        ("[axes]\npayload = 3.0\n", "payload: must be a list of values or a table"),
        ("replicates = 0\n", r"\[sweep\] replicates: must be an integer >= 1"),
        ('controllers = ["lqr"]\n', r"\[sweep\] controllers"),
        ("repeats = 2\n", r"\[sweep\]: unknown key 'repeats'"),
        ('[set]\n"plant.mode" = "sph"\n', r"\[set\].*mode"),
        ("[grid]\n", "unknown table 'grid'"),
        # issue 16 (validation): every range end, every grid point, overlapping axes
        (
            "[axes]\ncurrent_speed = [0.0, -0.5]\n",
            r"\[axes\] current_speed = -0.5: \[plant.current\]: speed must be finite and >= 0",
        ),
        (
            '[set]\n"task.trajectory" = "circle"\n[axes]\n"task.circle.radius" = [0.1, 2.0]\n',
            r"\[axes\] task.circle.radius = 2.0: \[task.circle\]: the path is out of the arm's",
        ),
        (
            '[axes]\n"task.initial_error" = [[0.1, 0.3, 0.25], [5.0, 5.0, 5.0]]\n',
            r"initial_error = \[5.0, 5.0, 5.0\]: \[task\] initial_error: initial point",
        ),
        (
            '[axes]\nuncertainty = { distribution = "uniform", low = 0.0, high = 1.5 }\n',
            r"uncertainty = 1.5 \(high\): \[plant\] uncertainty.*not clipped",
        ),
        (
            '[axes]\npayload = { distribution = "normal", mean = 1.0, std = 1.0 }\n',
            r"payload = -3.0 \(mean - 4 std\): .*payload must be >= 0.*give low",
        ),
        (
            '[axes]\npayload = { distribution = "normal", mean = 1.0, std = 1.0, low = -1.0 }\n',
            r"payload = -1.0 \(low\): .*payload must be >= 0",
        ),
        (
            '[axes]\npayload = { distribution = "normal", mean = 1.0, std = 1.0, low = 2.0 }\n',
            r"payload: the clipping bounds must hold the mean",
        ),
        (
            '[axes]\npayload = { distribution = "normal", mean = 1.0, std = 1.0, top = 2.0 }\n',
            "payload: distribution 'normal' takes .* unknown top",
        ),
        (
            '[set]\n"controller.payload_adaptation" = false\n[axes]\n'
            '"controller.payload_adaptation" = [false, true]\n'
            '"controller.payload_known" = [false, true]\n',
            r"\[axes\] controller.payload_adaptation = true, controller.payload_known = true: "
            r"\[controller\]: payload_adaptation and payload_known exclude each other",
        ),
        (
            "[axes]\nnoise = [0.0, 0.01]\nnoise_std = [0.0, 0.02]\n",
            r"\[axes\] noise and noise_std both set sensor.noise_std",
        ),
        (
            '[axes]\ncurrent_speed = [0.0, 0.5]\n"plant.current.speed" = [0.1]\n',
            r"\[axes\] current_speed and plant.current.speed both set plant.current.speed",
        ),
        (
            '[axes]\n"plant.current" = [{ speed = 0.1 }]\ncurrent_direction = [0.0, 90.0]\n',
            r"\[axes\] plant.current and current_direction both set plant.current",
        ),
        (
            'metrics = ["task_ise", "task_rsm"]\n',
            r"\[sweep\] metrics: unknown metric 'task_rsm'; known: .*task_rms_after_cut",
        ),
        ('metrics = ["task_ise", 3]\n', r"\[sweep\] metrics: unknown metric 3"),
        ("metrics = []\n", r"\[sweep\] metrics: a non-empty list"),
    ],
)
def test_bad_specs_give_clear_errors(tmp_path, body, message):
    with pytest.raises(sweeps.SweepError, match=message):
        sweeps.load_spec(_spec(tmp_path, body))


def test_missing_base_and_bad_toml(tmp_path):
    bad = tmp_path / "b.toml"
    bad.write_text('[sweep]\nbase = "nope.toml"\n')
    with pytest.raises(sweeps.SweepError, match="base: cannot read"):
        sweeps.load_spec(bad)
    bad.write_text("[sweep\n")
    with pytest.raises(sweeps.SweepError, match="not valid TOML"):
        sweeps.load_spec(bad)
    with pytest.raises(sweeps.SweepError, match="cannot read"):
        sweeps.load_spec(tmp_path / "missing.toml")


def test_every_point_is_checked_once_per_geometry_for_its_reach(tmp_path, monkeypatch):
    """A 300-point grid over 3 geometries: each path is followed once, every point parsed."""
    from hydroarm import taskfile, trajectories

    body = """
replicates = 2
[set]
"task.trajectory" = "circle"
[axes]
"task.circle.radius" = [0.1, 0.15, 0.2]
current_speed = { start = 0.0, stop = 1.0, num = 10 }
payload = { start = 0.0, stop = 9.0, num = 10 }
noise = { distribution = "uniform", low = 0.0, high = 0.01 }
"""
    taskfile._reach_problem.cache_clear()
    followed = []
    validate = trajectories.validate
    monkeypatch.setattr(
        trajectories,
        "validate",
        lambda arm, path, **kw: (followed.append(path), validate(arm, path, **kw)),
    )
    parsed = []
    parse = taskfile.parse
    monkeypatch.setattr(
        taskfile, "parse", lambda doc, **kw: (parsed.append(1), parse(doc, **kw))[1]
    )
    spec = sweeps.load_spec(_spec(tmp_path, body))
    assert len(sweeps.expand(spec)) == 300 * 2 * 2
    assert len({p.radius for p in followed}) == 3 and len(followed) == 3
    assert len(parsed) >= 300 * 2  # every point with each replicate's draw of noise


def test_a_normal_axis_with_bounds_draws_clipped_values(tmp_path):
    body = """
replicates = 40
seed = 2
[axes]
payload = { distribution = "normal", mean = 0.5, std = 1.0, low = 0.0, high = 2.0 }
"""
    spec = sweeps.load_spec(_spec(tmp_path, body))
    draws = {t.replicate: t.params["payload"] for t in sweeps.expand(spec)}
    assert min(draws.values()) == 0.0 and max(draws.values()) <= 2.0
    assert 0.0 < sorted(draws.values())[len(draws) // 2] < 2.0
    # without bounds the same seeds draw the same values where they are inside
    free = dict(spec.axes[0].params)
    del free["low"], free["high"]
    axis = sweeps.Axis("payload", ("plant.payload",), (), "normal", tuple(free.items()))
    raw = {
        r: axis.draw(np.random.default_rng(np.random.SeedSequence(2, spawn_key=(r, 1))))
        for r in draws
    }
    assert all(draws[r] == min(max(raw[r], 0.0), 2.0) for r in draws)


def test_cli_refuses_a_bad_grid_point_before_anything_runs(tmp_path, capsys):
    from hydroarm import cli

    path = _spec(tmp_path, "[axes]\ncurrent_speed = [0.0, -0.5]\npayload = [0.0, 1.0]\n")
    out = tmp_path / "o"
    assert cli.main(["sweep", str(path), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "current_speed = -0.5" in err and "[plant.current]" in err
    assert not out.exists()


def test_cli_reports_a_bad_spec_with_exit_2(tmp_path, capsys):
    from hydroarm import cli

    path = _spec(tmp_path, "[axes]\nwind = [1.0]\n")
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert "unknown axis 'wind'" in capsys.readouterr().err


# --- statistics ------------------------------------------------------------------------------


def test_confidence_interval_equals_a_hand_calculation():
    x = [1.0, 2.0, 4.0, 7.0]
    s = stats.summarize(x)
    mean = 14.0 / 4
    var = ((1 - mean) ** 2 + (2 - mean) ** 2 + (4 - mean) ** 2 + (7 - mean) ** 2) / 3
    t975_3 = 3.182446305284263  # Student t, 0.975 quantile, 3 degrees of freedom (tables)
    half = t975_3 * math.sqrt(var) / math.sqrt(4)
    assert s.n == 4
    assert s.mean == pytest.approx(mean, rel=1e-14)
    assert s.std == pytest.approx(math.sqrt(var), rel=1e-14)
    assert s.ci_low == pytest.approx(mean - half, rel=1e-12)
    assert s.ci_high == pytest.approx(mean + half, rel=1e-12)
    assert stats.t_quantile(0.975, 10) == pytest.approx(2.228138851986, rel=1e-10)
    one = stats.summarize([3.0, float("nan")])
    assert one.n == 1 and one.mean == 3.0 and math.isnan(one.ci_low)


def test_report_rows_match_the_stored_metrics(tmp_path):
    spec = sweeps.load_spec(_spec(tmp_path, SMALL))
    out = tmp_path / "out"
    with sweeps.make_executor("local", 1) as ex:
        sweeps.run_sweep(spec, out, executor=ex)
    text, plots = sweeps.write_report(out, metrics=["task_ise"])
    rows = _rows(out)
    meta, _ = sweeps.load_results(out)
    report = sweeps.report_rows(rows, json.loads(meta["axes"]), ["task_ise"])
    sel = [r for r in report if r.axis == "payload" and r.value == "4.0" and r.controller == "pid"]
    assert len(sel) == 1
    vals = [
        r["metrics"]["task_ise"]
        for r in rows
        if r["controller"] == "pid" and r["params"]["payload"] == 4.0
    ]
    hand = stats.summarize(vals)
    assert sel[0].summary == hand and hand.n == 2
    assert "task_ise [m^2 s]" in text and (out / "report.txt").exists()
    assert {p.name for p in plots} == {"axis_payload.png", "axis_noise.png", "mrc_vs_pid.png"}
    assert all(p.stat().st_size > 1000 for p in plots)
    with pytest.raises(sweeps.SweepError, match="unknown metric 'ise'"):
        sweeps.write_report(out, metrics=["ise"])
    # CSV: one row per episode, every axis column, pandas-friendly header
    lines = (out / sweeps.CSV_NAME).read_text().splitlines()
    assert len(lines) == 1 + 8
    assert lines[0].startswith("idx,controller,replicate,seed,payload,noise,status,reason,wall_s")


# --- executors, store, resume ---------------------------------------------------------------


def test_worker_counts_give_identical_rows(tmp_path):
    spec = sweeps.load_spec(_spec(tmp_path, SMALL))
    outs = []
    for workers in (1, 2):
        out = tmp_path / f"w{workers}"
        with sweeps.make_executor("local", workers) as ex:
            res = sweeps.run_sweep(spec, out, executor=ex)
        assert res.counts == {"ok": 8, "diverged": 0, "failed": 0}
        outs.append(_rows(out))
    assert outs[0] == outs[1]


@pytest.mark.skipif(not HAVE_RAY, reason="ray is not installed (pip install 'hydroarm[ray]')")
def test_ray_executor_gives_identical_rows(tmp_path):
    spec = sweeps.load_spec(_spec(tmp_path, SMALL))
    with sweeps.make_executor("local", 1) as ex:
        sweeps.run_sweep(spec, tmp_path / "local", executor=ex)
    with sweeps.make_executor("ray", 2) as ex:
        sweeps.run_sweep(spec, tmp_path / "ray", executor=ex)
    assert _rows(tmp_path / "local") == _rows(tmp_path / "ray")


def test_failed_and_diverged_episodes_are_recorded_and_the_sweep_goes_on(tmp_path, monkeypatch):
    from hydroarm.sweeps import executors

    body = """
[set]
"task.duration" = 0.4
[axes]
payload = [0.0, 4.0]
"""
    spec = sweeps.load_spec(_spec(tmp_path, body))
    out = tmp_path / "out"
    arm_metrics = executors._arm_metrics

    def fails_with_a_payload(task):  # a failure no check before the run can foresee
        if task.params["payload"] > 0:
            raise RuntimeError("the plant broke")
        return arm_metrics(task)

    monkeypatch.setattr(executors, "_arm_metrics", fails_with_a_payload)
    with sweeps.make_executor("local", 1) as ex:
        res = sweeps.run_sweep(spec, out, executor=ex)
    assert res.counts == {"ok": 2, "diverged": 0, "failed": 2}
    failed = [r for r in _rows(out) if r["status"] == "failed"]
    assert all("RuntimeError: the plant broke" in r["reason"] for r in failed)
    assert all(r["metrics"] == {} for r in failed)
    monkeypatch.setattr(executors, "_arm_metrics", arm_metrics)

    from hydroarm import episode

    def boom(*args, **kwargs):
        raise episode.DivergedError("the plant diverged at t = 0.100 s")

    monkeypatch.setattr(episode, "run_episode", boom)
    spec2 = sweeps.load_spec(_spec(tmp_path, '[set]\n"task.duration" = 0.4\n', "d.toml"))
    with sweeps.make_executor("local", 1) as ex:
        res = sweeps.run_sweep(spec2, tmp_path / "div", executor=ex)
    assert res.counts == {"ok": 0, "diverged": 2, "failed": 0}
    assert all("diverged at t = 0.100" in r["reason"] for r in _rows(tmp_path / "div"))


def test_a_folder_of_another_sweep_is_refused(tmp_path):
    out = tmp_path / "out"
    spec = sweeps.load_spec(_spec(tmp_path, '[set]\n"task.duration" = 0.3\n'))
    with sweeps.make_executor("local", 1) as ex:
        sweeps.run_sweep(spec, out, executor=ex)
        again = sweeps.run_sweep(spec, out, executor=ex)
        assert (again.skipped, again.ran) == (2, 0)
        other = sweeps.load_spec(_spec(tmp_path, '[set]\n"task.duration" = 0.4\n', "o.toml"))
        with pytest.raises(sweeps.SweepError, match="holds results of a different sweep"):
            sweeps.run_sweep(other, out, executor=ex)


def test_a_resume_stores_the_edited_metrics(tmp_path):
    """Metrics are the report's: editing them keeps the episodes and changes the report."""
    from hydroarm import cli

    body = 'controllers = ["mrc"]\nmetrics = ["task_ise"]\n[set]\n"task.duration" = 0.3\n'
    path = _spec(tmp_path, body)
    out = tmp_path / "out"
    argv = ["sweep", str(path), "--out", str(out), "--workers", "1", "--quiet"]
    assert cli.main(argv) == 0
    # a store of an earlier version, whose spec's typo was not refused
    conn = sqlite3.connect(out / sweeps.STORE_NAME)
    with conn:
        conn.execute("UPDATE meta SET value = ? WHERE key = 'metrics'", ('["task_rsm"]',))
    conn.close()
    with pytest.raises(sweeps.SweepError, match="unknown metric 'task_rsm'"):
        sweeps.write_report(out)
    path.write_text(path.read_text().replace('["task_ise"]', '["task_rms", "joint_ise"]'))
    assert cli.main(argv) == 0  # the same episodes: nothing runs again
    meta, rows = sweeps.load_results(out)
    assert json.loads(meta["metrics"]) == ["task_rms", "joint_ise"] and len(rows) == 1
    text, _ = sweeps.write_report(out)
    assert "task_rms [m]" in text and "joint_ise [rad^2 s]" in text and "task_ise" not in text


def _count(db: Path) -> int:
    if not db.exists():
        return 0
    try:
        conn = sqlite3.connect(db, timeout=5)
        try:
            return conn.execute("SELECT COUNT(*) FROM episodes").fetchone()[0]
        finally:
            conn.close()
    except sqlite3.OperationalError:
        return 0


def test_kill_and_resume_runs_every_episode_exactly_once(tmp_path):
    # 120 episodes (a few seconds of work): the kill must come mid-sweep however long a
    # loaded machine stalls this polling test (24 could all finish inside one stall)
    body = """
replicates = 30
seed = 5
[set]
"task.duration" = 1.0
[axes]
payload = [0.0, 5.0]
"""
    spec_path = _spec(tmp_path, body)
    out = tmp_path / "out"
    db = out / sweeps.STORE_NAME
    cmd = [sys.executable, "-m", "hydroarm.cli", "sweep", str(spec_path), "--out", str(out)]
    cmd += ["--workers", "2", "--quiet"]
    env = {**os.environ, "MUJOCO_GL": "osmesa", "PYTHONPATH": str(ROOT / "src")}
    proc = subprocess.Popen(cmd, env=env, start_new_session=True, stdout=subprocess.PIPE)
    deadline = time.monotonic() + 120
    try:
        while _count(db) < 3 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the command and its workers, mid-sweep
        proc.wait()
    stored = _count(db)
    assert 3 <= stored < 120, f"kill came at {stored} stored episodes"
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert f"{stored} already stored, {120 - stored} run now" in done.stdout
    rows = _rows(out)
    assert sorted(r["idx"] for r in rows) == list(range(120))
    assert len({r["key"] for r in rows}) == 120
    assert all(r["status"] == "ok" for r in rows)
    # and the same as an uninterrupted run
    spec = sweeps.load_spec(spec_path)
    tasks = sweeps.expand(spec)
    assert {r["key"] for r in rows} == {t.key for t in tasks}
    lines = (out / sweeps.CSV_NAME).read_text().splitlines()
    assert len(lines) == 121
    np.testing.assert_array_equal(
        sorted(int(line.split(",")[0]) for line in lines[1:]), np.arange(120)
    )


def test_fresh_moves_an_unusable_store_aside_and_starts_over(tmp_path, capsys):
    from hydroarm import cli

    spec = _spec(tmp_path, 'controllers = ["mrc"]\n[set]\n"task.duration" = 0.2\n')
    out = tmp_path / "out"
    out.mkdir()
    garbage = b"not a database\n" * 100
    (out / sweeps.STORE_NAME).write_bytes(garbage)
    argv = ["sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet"]
    assert cli.main(argv) == 2
    assert "--fresh" in capsys.readouterr().err
    assert cli.main([*argv, "--fresh"]) == 0
    assert "moved the old store to" in capsys.readouterr().out
    (old,) = out.glob(f"{sweeps.STORE_NAME}.old-*")
    assert old.read_bytes() == garbage  # kept, not deleted
    assert [r["status"] for r in _rows(out)] == ["ok"]


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def test_sigterm_stops_the_workers_and_exits_143(tmp_path):
    spec = _spec(tmp_path, LONG_SWEEP)
    out = tmp_path / "out"
    db = out / sweeps.STORE_NAME
    cmd = [sys.executable, "-m", "hydroarm.cli", "sweep", str(spec), "--out", str(out)]
    cmd += ["--workers", "2", "--quiet"]
    env = {**os.environ, "MUJOCO_GL": "osmesa", "PYTHONPATH": str(ROOT / "src")}
    # its own process group: the command, its two workers and multiprocessing's helper
    proc = subprocess.Popen(
        cmd, env=env, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    try:
        deadline = time.monotonic() + 120
        while _count(db) < 2 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert proc.poll() is None, "the sweep ended before the signal"
        proc.send_signal(signal.SIGTERM)  # the command only, as a scheduler does
        _, stderr = proc.communicate(timeout=60)
        assert proc.returncode == 143, stderr.decode()
        assert b"terminated (SIGTERM)" in stderr and b"Traceback" not in stderr
        deadline = time.monotonic() + 120  # a loaded machine reaps slowly
        while _group_alive(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _group_alive(proc.pid), "a process of the sweep's group is left"
    finally:
        if _group_alive(proc.pid):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    # the store is consistent: intact, every stored episode complete and once
    conn = sqlite3.connect(db)
    try:
        assert conn.execute("PRAGMA integrity_check").fetchone() == ("ok",)
        rows = conn.execute("SELECT idx, status, metrics FROM episodes").fetchall()
    finally:
        conn.close()
    assert 2 <= len(rows) < LONG_SWEEP_EPISODES
    assert len({r[0] for r in rows}) == len(rows)
    assert all(status == "ok" and metrics != "{}" for _, status, metrics in rows)
