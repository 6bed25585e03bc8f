"""Outputs: all staged files moved together or none, stale staging folders removed."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from hydroarm import outputs


def _dead_pid() -> int:
    """The id of a process that has just ended."""
    proc = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        text=True,
        capture_output=True,
        check=True,
    )
    return int(proc.stdout)


def test_commit_moves_everything_or_puts_it_back(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out, videos = tmp_path / "out", tmp_path / "videos"
    out.mkdir()
    (out / "metrics.json").write_text("old\n")
    real = os.replace
    with outputs.Staging() as stage:
        a = stage.folder(out)
        (a / "metrics.json").write_text("new\n")
        (a / "trajectory.npz").write_text("new\n")
        b = stage.folder(videos)
        (b / "v.mp4").write_text("video\n")
        stage.move(a / "metrics.json", out / "metrics.json")
        stage.move(a / "trajectory.npz", out / "trajectory.npz")
        stage.move(b / "v.mp4", videos / "v.mp4")

        def replace(src: object, dst: object) -> None:
            if Path(str(dst)) == videos / "v.mp4":
                raise OSError(30, "Read-only file system")
            real(src, dst)  # type: ignore[arg-type]

        monkeypatch.setattr(outputs.os, "replace", replace)
        with pytest.raises(OSError, match="Read-only"):
            stage.commit()
        monkeypatch.setattr(outputs.os, "replace", real)
    # the folder is as it was: the old file back, nothing new, no staging folder
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json"]
    assert (out / "metrics.json").read_text() == "old\n"
    assert not videos.exists()  # created for staging only, removed again


def test_commit_replaces_old_files(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "metrics.json").write_text("old\n")
    with outputs.Staging() as stage:
        a = stage.folder(out)
        (a / "metrics.json").write_text("new\n")
        stage.move(a / "metrics.json", out / "metrics.json")
        stage.commit()
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json"]
    assert (out / "metrics.json").read_text() == "new\n"


def test_staging_folders_of_dead_processes_are_removed(tmp_path: Path) -> None:
    dead = tmp_path / f"{outputs.STAGING_PREFIX}{_dead_pid()}-abc"
    alive = tmp_path / f"{outputs.STAGING_PREFIX}{os.getppid()}-def"
    old = tmp_path / f"{outputs.STAGING_PREFIX}x1y2z3"  # older versions: no pid in the name
    for folder in (dead, alive, old):
        folder.mkdir()
        (folder / "metrics.json").write_text("{}")
    os.utime(old, (0, 0))
    with outputs.Staging() as stage:  # the next run into this folder
        stage.folder(tmp_path)
    assert not dead.exists() and not old.exists()
    assert alive.exists()
