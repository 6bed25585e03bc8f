"""Failures that are the machine's, not the user's, end with a message too."""

from __future__ import annotations

from pathlib import Path

import pytest

from hydroarm import cli, video


def _short_task(tmp_path: Path) -> Path:
    text = (Path(__file__).parents[1] / "tasks" / "line_ideal.toml").read_text()
    text = text.replace("duration = 10.0", "duration = 0.5", 1)
    path = tmp_path / "short.toml"
    path.write_text(text)
    return path


def test_render_failure_is_reported_without_traceback(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def no_gl(*args: object, **kwargs: object) -> None:
        raise video.RenderError("cannot create an OpenGL context (test)")

    monkeypatch.setattr(video, "render_frames", no_gl)
    out = tmp_path / "out"
    status = cli.main(
        [
            "run",
            str(_short_task(tmp_path)),
            "--out",
            str(out),
            "--video",
            str(out / "v.mp4"),
            "--quiet",
        ]
    )
    err = capsys.readouterr().err
    assert status == 1
    assert "OpenGL" in err and "Traceback" not in err
    # nothing half-written: the folder holds no result and no staging folder
    assert not out.exists() or not any(out.iterdir())


def test_environment_errors_name_table_and_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for text, expected in (
        ("[plant]\ntimestep = -1.0\n", "[plant] timestep"),
        ('[task]\ntrajectory = "square"\n', "[task] trajectory"),
        ("[task]\nduration = 0.0\n", "[task] duration"),
    ):
        path = tmp_path / "bad.toml"
        path.write_text(text)
        assert cli.main(["run", str(path), "--out", str(tmp_path / "o"), "--quiet"]) == 2
        assert expected in capsys.readouterr().err
