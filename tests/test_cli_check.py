"""The physics-core commands: ``hydroarm check`` and ``hydroarm compare``."""

from __future__ import annotations

import numpy as np
import pytest

from hydroarm import cli, compare, validation


def test_check_prints_every_row_and_passes(capsys: pytest.CaptureFixture[str]) -> None:
    status = cli.main(["check", "--samples", "3"])
    out = capsys.readouterr().out
    assert status == 0
    rows = [line for line in out.splitlines() if line.endswith(("PASS", "FAIL"))]
    assert len(rows) == len(validation.checks(samples=3))
    assert all(row.endswith("PASS") for row in rows)
    assert out.strip().splitlines()[-1] == f"{len(rows)} passed, 0 failed"


def test_check_fails_on_a_wrong_model(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    # a deliberately wrong analytic model (gravity 5 % off) must make `check` exit 1
    original = validation.AnalyticModel

    def wrong(arm, water=None, **kw):  # type: ignore[no-untyped-def]
        return original(arm, water, gravity=9.81 * 1.05)

    monkeypatch.setattr(validation, "AnalyticModel", wrong)
    assert cli.main(["check", "--samples", "2"]) == 1
    assert "FAIL" in capsys.readouterr().out


def test_compare_paper_mode_agrees_and_writes_plot(tmp_path) -> None:  # type: ignore[no-untyped-def]
    comp = compare.run_comparison(duration=1.0, modes=("paper", "none"))
    assert comp.divergence("paper").max() < 1e-9
    # the rigid arm without water falls away from the hydrodynamic model
    assert comp.divergence("none").max() > 1e-2
    out = tmp_path / "c.png"
    assert cli.main(["compare", "--duration", "0.2", "--out", str(out), "--quiet"]) == 0
    assert out.stat().st_size > 10_000
    assert not list(tmp_path.glob(".c.*"))  # no temporary file left behind
    assert np.all(np.isfinite(comp.analytic))


def test_outputs_get_the_usual_permissions(tmp_path) -> None:  # type: ignore[no-untyped-def]
    import os

    from hydroarm.outputs import atomic_path

    target = tmp_path / "x.txt"
    with atomic_path(target) as tmp:
        tmp.write_text("hello")
    umask = os.umask(0)
    os.umask(umask)
    assert target.read_text() == "hello"
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask
