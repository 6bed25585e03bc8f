"""Tuning: orthogonal arrays, spec errors, determinism across executors, outputs."""

import itertools
import tomllib
from pathlib import Path

import numpy as np
import pytest

from hydroarm import taskfile, tuning

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("factors, runs", [(2, 9), (4, 9), (6, 27), (9, 27), (13, 27), (14, 81)])
def test_orthogonal_arrays_are_balanced_pairwise(factors, runs):
    arr = tuning.orthogonal_array(factors)
    assert arr.shape == (runs, factors)
    for a, b in itertools.combinations(range(factors), 2):
        pairs = np.zeros((3, 3), dtype=int)
        np.add.at(pairs, (arr[:, a], arr[:, b]), 1)
        assert np.all(pairs == runs // 9)


def _spec(
    tmp_path, gains="K_P = [0.5, 50.0]\nK_D = [0.1, 20.0]\n", tune="popsize = 2\nmaxiter = 1\n"
):
    path = tmp_path / "tune.toml"
    path.write_text(
        f'[tune]\ncontrollers = ["mrc"]\nseed = 3\n{tune}'
        f'[[scenario]]\ntask = "{ROOT / "tasks" / "line_ideal.toml"}"\n'
        'set = { "task.duration" = 0.3 }\n'
        f"[gains.mrc]\n{gains}"
    )
    return path


def test_shipped_spec_parses():
    spec = tuning.load_spec(ROOT / "tasks" / "tune_paper.toml")
    assert spec.controllers == ("mrc", "pid")
    assert len(spec.ranges["mrc"]) == 6 and len(spec.ranges["pid"]) == 9


@pytest.mark.parametrize(
    "gains, tune, message",
    [
        ("K_P = [0.5, 50.0]\n", "", r"\[gains.mrc\] K_D: range"),
        ("K_P = [5.0, 1.0]\nK_D = [0.1, 1.0]\n", "", "empty range"),
        ("K_P = [0.0, 1.0]\nK_D = [0.1, 1.0]\n", "", "must be a finite number > 0"),
        ("K_Q = [1.0, 2.0]\n", "", "unknown gain 'K_Q'"),
        ("K_P = [1.0, 2.0]\nK_D = [0.1, 1.0]\n", "generations = 3\n", "unknown key 'generations'"),
        ("K_P = [1.0, 2.0]\nK_D = [0.1, 1.0]\n", "maxiter = 0\n", "maxiter: an integer >= 1"),
        # issue 16 (validation): metric, gains and scenario checked before anything runs
        (
            "K_P = [1.0, 2.0]\nK_D = [0.1, 1.0]\n",
            'metric = "task_rsm"\n',
            r"\[tune\] metric: unknown metric 'task_rsm'; known: .*task_rms_after_cut",
        ),
        ("K_P = [1.0, 2.0]\nK_D = [0.1, 1.0]\n", "metric = 3\n", "unknown metric 3"),
        ("K_P = 5.0\nK_D = [0.1, 1.0]\n", "", r"\[gains.mrc\] K_P: must be \[low, high\]"),
        (
            "K_P = [1.0, 2.0]\nK_D = [0.1, 1.0]\n",
            "mutation = [0.5, 2.5]\n",
            r"\[tune\] mutation: \[low, high\] in \[0, 2\)",
        ),
    ],
)
def test_bad_tuning_specs(tmp_path, gains, tune, message):
    with pytest.raises(tuning.TuningError, match=message):
        tuning.load_spec(_spec(tmp_path, gains, tune))


def _scenario_spec(tmp_path, scenario):
    path = tmp_path / "tune.toml"
    path.write_text(
        '[tune]\ncontrollers = ["mrc"]\n'
        f'[[scenario]]\ntask = "{ROOT / "tasks" / "line_ideal.toml"}"\n'
        f'[[scenario]]\ntask = "{ROOT / "tasks" / "circle_ideal.toml"}"\n{scenario}'
        "[gains.mrc]\nK_P = [0.5, 50.0]\nK_D = [0.1, 20.0]\n"
    )
    return path


@pytest.mark.parametrize(
    "scenario, message",
    [
        (
            'set = { "task.initial_error" = [5.0, 5.0, 5.0] }\n',
            r"\[\[scenario\]\] 2: .*circle_ideal.toml with set: \[task\] initial_error: initial",
        ),
        (
            "set = { task = { circle = { radius = 2.0 } } }\n",
            r"\[\[scenario\]\] 2: .*circle_ideal.toml with set: \[task.circle\]: the path is out",
        ),
        (
            "set = { plant = { current = { speed = -1.0 } } }\n",
            r"\[\[scenario\]\] 2: .*\[plant.current\]: speed must be finite and >= 0",
        ),
        ("set = 3\n", r"\[\[scenario\]\] 2 set: must be a table"),
    ],
)
def test_a_bad_scenario_is_refused_by_name_before_anything_runs(
    tmp_path, monkeypatch, capsys, scenario, message
):
    import re

    import hydroarm.sweeps
    from hydroarm import cli

    def no_episode(task):
        raise AssertionError("an episode ran before the spec was checked")

    monkeypatch.setattr(hydroarm.sweeps, "run_task", no_episode)
    path = _scenario_spec(tmp_path, scenario)
    with pytest.raises(tuning.TuningError, match=message):
        tuning.load_spec(path)
    out = tmp_path / "out"
    assert cli.main(["tune", str(path), "--out", str(out), "--workers", "1", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert re.search(message, err) and "Traceback" not in err
    assert not out.exists()


def test_deterministic_on_every_executor_and_writes_a_task_fragment(tmp_path):
    spec = tuning.load_spec(_spec(tmp_path))
    with tuning.make_executor("local", 1) as ex:
        a = tuning.tune(spec, tmp_path / "a", executor=ex)
    with tuning.make_executor("local", 2) as ex:
        b = tuning.tune(spec, tmp_path / "b", executor=ex)
    assert a == b
    r = a[0]
    assert len(r.taguchi_objective) == 27 and len(r.history) >= 1
    assert r.best_objective <= min(r.taguchi_objective)
    # each GA bracket is centred (in log) on the factor's best Taguchi level
    for f, ((lo, hi), bl) in enumerate(zip(r.brackets, r.best_levels, strict=True)):
        assert lo < hi and bl in (0, 1, 2)
        assert np.sqrt(lo * hi) == pytest.approx(r.levels[f][bl], rel=1e-9)
    text = (tmp_path / "a" / "best_gains.toml").read_text()
    frag = tomllib.loads(text)
    base = tomllib.loads((ROOT / "tasks" / "line_ideal.toml").read_text())
    base["controller"]["mrc"] = frag["controller"]["mrc"]
    exp = taskfile.parse(base)
    np.testing.assert_allclose(exp.mrc.K_P, r.best_gains["K_P"], rtol=1e-5)
    assert (tmp_path / "a" / "convergence_mrc.png").stat().st_size > 1000


def test_matched_spec_parses_and_a_bad_match_is_named(tmp_path):
    spec = tuning.load_spec(ROOT / "tasks" / "tune_matched_pid.toml")
    assert spec.controllers == ("pid",) and spec.match == "mrc"
    with pytest.raises(tuning.TuningError, match="match"):
        tuning.load_spec(_spec(tmp_path, tune='match = "mrc"\n'))  # mrc is being tuned
    with pytest.raises(tuning.TuningError, match="match"):
        tuning.load_spec(_spec(tmp_path, tune='match = "lqr"\n'))


def test_matching_objective_is_the_squared_log_ratio(tmp_path, monkeypatch):
    """With targets, J = Σ w (log10(metric/target))²: zero when level, symmetric in ratio."""
    import hydroarm.sweeps

    spec = tuning.load_spec(_spec(tmp_path))
    value = {"v": 0.2}
    monkeypatch.setattr(
        hydroarm.sweeps,
        "run_task",
        lambda task: {"status": "ok", "reason": "", "metrics": {"task_ise": value["v"]}},
    )
    names = [f[0] for f in spec.ranges["mrc"]]
    obj = tuning.Objective("mrc", names, spec.scenarios, "task_ise", 100.0, targets=[0.2])
    x = [0.0] * len(names)
    assert obj(x) == 0.0
    value["v"] = 2.0
    assert obj(x) == pytest.approx(1.0)
    value["v"] = 0.02
    assert obj(x) == pytest.approx(1.0)
    assert tuning.Objective("mrc", names, spec.scenarios, "task_ise", 100.0)(x) == 0.02


@pytest.mark.parametrize(
    "spec_name, record",
    [
        ("tune_paper.toml", "docs/tuning/tuning.json"),
        ("tune_matched_pid.toml", "docs/tuning/matched_pid/tuning.json"),
    ],
)
def test_the_recorded_tuning_runs_are_what_the_code_gives_now(spec_name, record):
    """docs/tuning.md's records hold for this code: the matched run's targets (the MRC's
    ideal ISE) and each recorded best point's objective come out of fresh episodes.

    Both are well conditioned (a 1e-13 change of the log-gains moves a best point's
    objective by 4e-12 or less), so this should hold on another machine too. Most
    Taguchi runs are not (the same change moves them by up to a factor of 50: the sampled
    loop near or past its stability limit is chaotic; docs/tuning.md, "Reproducing the
    runs"), so they are not compared: their bits, and with them the search's path, are
    this machine's.
    """
    import json

    spec = tuning.load_spec(ROOT / "tasks" / spec_name)
    results = json.loads((ROOT / record).read_text())
    assert [r["controller"] for r in results] == list(spec.controllers)
    rerun = f"stale record {record}: rerun hydroarm tune tasks/{spec_name} (docs/tuning.md)"
    for r in results:
        targets = r.get("targets")
        if spec.match is not None:
            got = tuning.match_targets(spec)
            np.testing.assert_allclose(got, targets, rtol=1e-9, err_msg=rerun)
        names = tuple(f[0] for f in spec.ranges[r["controller"]])
        assert tuple(r["names"]) == names
        objective = tuning.Objective(
            r["controller"], names, spec.scenarios, spec.metric, spec.penalty, targets=targets
        )
        best = objective(r["best_x"])
        np.testing.assert_allclose(best, r["best_objective"], rtol=1e-9, err_msg=rerun)
        assert r["best_objective"] <= min(r["taguchi_objective"])
