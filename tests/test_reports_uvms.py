"""The UVMS report's table and its judgement of a run, on made-up metrics (no episodes)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from hydroarm.reports import uvms as report


def test_table_gives_median_and_worst_over_seeds() -> None:
    runs = {
        "coordinated": [
            {"status": "ok", "tool_rms_after_cut_m": 0.04, "tool_max_m": 0.07},
            {"status": "ok", "tool_rms_after_cut_m": 0.05, "tool_max_m": 0.09},
            {"status": "lost the path at 1.0 s", "tool_rms_after_cut_m": 0.10, "tool_max_m": 0.30},
        ]
    }
    rows = report.station_table(runs)
    assert rows[0].startswith("| scheme | runs |") and "|" not in rows[0].split("|")[-1]
    cells = [c.strip() for c in rows[2].split("|")[1:-1]]
    assert cells[0] == "coordinated" and cells[1] == "2/3 ok"
    assert cells[2] == "5.0 (10.0)"  # cm: median 0.05 m, worst 0.10 m
    assert cells[3] == "9.0 (30.0)"
    assert cells[4] == "–"  # a metric no run has
    assert len(cells) == 2 + len(report.COLUMNS)


def test_one_run_is_shown_alone_and_non_finite_values_are_skipped() -> None:
    assert report.median_cell([0.123], 100.0) == "12.3"
    assert report.median_cell([math.nan, 0.2, 0.4], 100.0) == "30.0 (40.0)"


def test_bad_arguments_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        report.main(["--seeds", "0"])
    assert exc.value.code == 2
    assert "--seeds must be >= 1" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        report.main(["--out", "report.txt"])
    assert exc.value.code == 2


def test_thruster_section_runs_each_scheme_again_with_the_other_model(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # the section re-runs the shipped task's schemes with only [vehicle] thruster_model
    # changed, and shows both side by side with what changed (made-up metrics, no episodes)
    from hydroarm.uvms import config

    exp = config.load(report.ALPHA5_TASK)
    assert exp.vehicle.thruster_model == "t200"
    seen = []

    def fake_runs(task, schemes, seeds, *, progress):
        seen.append((task.vehicle.thruster_model, schemes, seeds))
        assert dataclasses.replace(task.vehicle, thruster_model="t200") == exp.vehicle
        assert task.arm == exp.arm
        return {
            s: [{"status": "diverged at 3.0 s (x)", "thrust_saturated_fraction": 0.5}] * seeds
            for s in schemes
        }

    monkeypatch.setattr(report, "run_schemes", fake_runs)
    shipped = {
        s: [{"status": "ok", "thrust_saturated_fraction": 0.1, "tool_max_m": 0.05}] * 2
        for s in exp.vehicle.schemes
    }
    lines = report.thruster_section([(exp, shipped)], 2, progress=False)
    assert seen == [("article", tuple(exp.vehicle.schemes), 2)]
    text = "\n".join(lines)
    assert "`tasks/uvms_alpha5_station_line.toml`:" in text
    for scheme in exp.vehicle.schemes:
        assert f"| {scheme}, t200 | 2/2 ok |" in text
        assert f"| {scheme}, article | 0/2 ok |" in text
        assert f"{scheme} 2/2 → 0/2 runs ok, allocation saturated 10 → 50 % (medians)" in text
