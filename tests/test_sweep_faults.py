"""Sweeps under faults (issue 16): two sweeps at once, read-only stores, full disks,
a SIGKILLed sweep's workers, episodes.csv of an interrupted sweep.

The concurrency and signal tests use real processes and wait for conditions (a file,
a store row, a process gone) with generous deadlines, never for time to pass.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import errno
import functools
import hashlib
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from _sweep_sizes import LONG_SWEEP, LONG_SWEEP_EPISODES

from hydroarm import cli, sweeps

ROOT = Path(__file__).resolve().parents[1]
TASKS = ROOT / "tasks"
ENV = {**os.environ, "MUJOCO_GL": "osmesa", "PYTHONPATH": str(ROOT / "src")}
DEADLINE_S = 180.0


def _spec(tmp_path: Path, body: str, name: str = "spec.toml") -> Path:
    path = tmp_path / name
    path.write_text(
        f'[sweep]\nbase = "{TASKS / "line_ideal.toml"}"\n' + body.lstrip("\n"), encoding="utf-8"
    )
    return path


def _sigint_as_in_a_terminal() -> None:
    """In the child, before it runs: SIGINT at its default, as a terminal's Ctrl-C finds it.

    A shell starts its background jobs with SIGINT ignored, and children inherit
    that: under ``make test &`` (or a CI runner that does so) the sweep would rightly
    ignore the test's SIGINT and run to its end (Python keeps an inherited SIG_IGN).
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _cli(*argv: str) -> list[str]:
    return [sys.executable, "-m", "hydroarm.cli", *argv]


def _count(db: Path) -> int:
    """Stored episodes (0 while the store is being created)."""
    if not db.exists():
        return 0
    try:
        conn = sqlite3.connect(f"{db.absolute().as_uri()}?mode=ro", uri=True, timeout=5)
        try:
            return conn.execute("SELECT COUNT(*) FROM episodes").fetchone()[0]
        finally:
            conn.close()
    except sqlite3.OperationalError:
        return 0


def _stored_idx(db: Path) -> list[int]:
    conn = sqlite3.connect(db)
    try:
        return sorted(i for (i,) in conn.execute("SELECT idx FROM episodes"))
    finally:
        conn.close()


def _csv_idx(path: Path) -> list[int]:
    with open(path, newline="") as fh:
        return sorted(int(row["idx"]) for row in csv.DictReader(fh))


def _snapshot(root: Path) -> dict[str, str]:
    """Every path below ``root`` → a hash of its bytes ("dir" for a folder)."""
    out = {}
    for p in sorted(root.rglob("*")):
        key = str(p.relative_to(root))
        out[key] = "dir" if p.is_dir() else hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def _one_line_error(err: str, *words: str) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hydroarm: error: "), err
    for word in words:
        assert word in lines[0], f"{word!r} not in {lines[0]!r}"


def _wait(condition, what: str, proc: subprocess.Popen | None = None) -> None:
    """Poll ``condition`` until it holds (a dead ``proc`` or the deadline fails the test)."""
    deadline = time.monotonic() + DEADLINE_S
    while not condition():
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"the process ended (status {proc.returncode}) before {what}")
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


# --- processes from /proc (no psutil) -------------------------------------------------------


def _stat(pid: int) -> tuple[str, int] | None:
    """(state, parent pid) of ``pid``, None if it is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    state, ppid = text[text.rindex(")") + 2 :].split()[:2]
    return state, int(ppid)


def _descendants(pid: int) -> set[int]:
    parents: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and (st := _stat(int(entry.name))) is not None:
            parents.setdefault(st[1], []).append(int(entry.name))
    out, todo = set(), [pid]
    while todo:
        for child in parents.get(todo.pop(), []):
            out.add(child)
            todo.append(child)
    return out


def _running(pid: int) -> bool:
    st = _stat(pid)
    return st is not None and st[0] not in ("Z", "X")  # a zombie has exited


needs_proc = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")


# --- 5. two sweeps at once ------------------------------------------------------------------

#: A sweep process: imports, waits at the barrier (the file ``go``), then runs the sweep;
#: its episodes wait for the file ``release`` (after touching ``working``), so that the
#: sweep that gets the folder is still running when the other one tries.
BARRIER = textwrap.dedent(
    """
    import sys, time
    from pathlib import Path
    ready, go, release, working = map(Path, sys.argv[1:5])
    from hydroarm import cli  # the slow imports before the barrier
    from hydroarm.sweeps import store

    run_task = store.run_task

    def held(task):
        working.touch()
        while not release.exists():
            time.sleep(0.001)
        return run_task(task)

    store.run_task = held
    ready.touch()
    while not go.exists():
        time.sleep(0.001)
    sys.exit(cli.main(sys.argv[5:]))
    """
)


def test_two_sweeps_started_together_on_a_new_folder_one_runs_the_other_exits_2(tmp_path):
    spec = _spec(tmp_path, 'replicates = 2\n[set]\n"task.duration" = 0.2\n')
    out = tmp_path / "out"
    go, release = tmp_path / "go", tmp_path / "release"
    working = [tmp_path / f"working{i}" for i in range(2)]
    argv = ["sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet"]
    procs = []
    for i in range(2):
        ready = tmp_path / f"ready{i}"
        cmd = [sys.executable, "-c", BARRIER, str(ready), str(go), str(release), str(working[i])]
        procs.append(
            subprocess.Popen([*cmd, *argv], env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        )
    try:
        for i, proc in enumerate(procs):
            _wait((tmp_path / f"ready{i}").exists, f"process {i} at the barrier", proc)
        go.touch()  # both start now
        # one is refused while the other holds its first episode; both working is the bug
        _wait(
            lambda: any(p.poll() is not None for p in procs) or all(w.exists() for w in working),
            "one sweep to be refused",
        )
        assert not all(w.exists() for w in working), "both sweeps run the episodes"
        release.touch()
        results = [p.communicate(timeout=DEADLINE_S) for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    statuses = sorted(p.returncode for p in procs)
    outs = {
        p.returncode: (o.decode(), e.decode()) for p, (o, e) in zip(procs, results, strict=True)
    }
    assert statuses == [0, 2], outs
    _one_line_error(outs[2][1], str(out), "another sweep is running on this folder", "pid ")
    assert "4 episodes: 0 already stored, 4 run now" in outs[0][0]
    assert sum(w.exists() for w in working) == 1
    # the store is complete, once each, and the report works
    db = out / sweeps.STORE_NAME
    assert _stored_idx(db) == [0, 1, 2, 3]
    assert _csv_idx(out / sweeps.CSV_NAME) == [0, 1, 2, 3]
    assert not (out / sweeps.LOCK_NAME).exists()  # released
    assert cli.main(["sweep-report", str(out)]) == 0


def test_an_episode_already_stored_is_an_error_naming_it(tmp_path):
    spec = sweeps.load_spec(_spec(tmp_path, '[set]\n"task.duration" = 0.2\n'))
    tasks = sweeps.expand(spec)
    result = {"status": "ok", "reason": "", "metrics": {"task_rms": 1.0}, "wall_s": 0.1}
    result["worker"] = "host:1"
    store = sweeps.open_store(tmp_path / "out")
    try:
        store.claim(spec, tasks)
        store.put(tasks[0], result)
        with pytest.raises(sweeps.SweepError, match=r"idx 0 .*already has idx 0 with key"):
            store.put(tasks[0], result)
        # another key at a stored index: never ignored either
        with pytest.raises(sweeps.SweepError, match=r"cannot store episode idx 0 "):
            store.put(dataclasses.replace(tasks[1], index=0), result)
        assert [r["key"] for r in store.rows()] == [tasks[0].key]
    finally:
        store.close()


def test_a_held_lock_refuses_a_second_sweep_and_a_released_one_is_taken(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    with sweeps.SweepLock(out):
        assert f"pid {os.getpid()} on " in (out / sweeps.LOCK_NAME).read_text()
        # another open file description of the same lock file: refused (as another process)
        with pytest.raises(sweeps.SweepError, match=f"pid {os.getpid()} on .*another --out"):
            sweeps.SweepLock(out).acquire()
    assert not (out / sweeps.LOCK_NAME).exists()
    with sweeps.SweepLock(out):
        pass


# --- 11. read-only stores -------------------------------------------------------------------


@contextlib.contextmanager
def _read_only(path: Path) -> Iterator[None]:
    """``path`` (a file or a folder) read-only: a read-only bind mount as root, else chmod."""
    if os.geteuid() != 0:
        mode = path.stat().st_mode
        path.chmod(0o555 if path.is_dir() else 0o444)
        try:
            yield
        finally:
            path.chmod(mode)
        return
    bind = subprocess.run(["mount", "--bind", str(path), str(path)], capture_output=True)
    if bind.returncode != 0:
        pytest.skip(f"cannot bind-mount as root: {bind.stderr.decode().strip()}")
    try:
        subprocess.run(
            ["mount", "-o", "remount,ro,bind", str(path), str(path)],
            check=True,
            capture_output=True,
        )
        yield
    finally:
        subprocess.run(["umount", str(path)], check=True)


@pytest.fixture
def one_episode_sweep(tmp_path: Path) -> tuple[Path, Path]:
    """(spec, folder) of a finished one-episode sweep."""
    spec = _spec(tmp_path, 'controllers = ["mrc"]\n[set]\n"task.duration" = 0.2\n')
    out = tmp_path / "out"
    assert cli.main(["sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    return spec, out


def test_a_read_only_store_is_reported_and_a_resume_says_it_is_read_only(
    one_episode_sweep, tmp_path, capsys
):
    spec, out = one_episode_sweep
    db = out / sweeps.STORE_NAME
    capsys.readouterr()
    with _read_only(db):
        before = db.read_bytes()
        assert cli.main(["sweep-report", str(out)]) == 0, capsys.readouterr().err
        assert "1 of 1 episodes stored" in (out / "report.txt").read_text()
        capsys.readouterr()
        argv = ["sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet"]
        assert cli.main(argv) == 2
        err = capsys.readouterr().err
        _one_line_error(err, str(db), "read-only", "sweep-report")
        assert "--fresh" not in err and "cannot open" not in err
        assert db.read_bytes() == before


def test_a_store_in_a_read_only_folder_is_reported_elsewhere(one_episode_sweep, tmp_path, capsys):
    spec, out = one_episode_sweep
    elsewhere = tmp_path / "elsewhere"
    capsys.readouterr()
    with _read_only(out):
        before = _snapshot(out)
        report = elsewhere / "report.txt"
        argv = ["sweep-report", str(out), "--report", str(report), "--plots", str(elsewhere)]
        assert cli.main(argv) == 0, capsys.readouterr().err
        assert "1 of 1 episodes stored" in report.read_text()
        capsys.readouterr()
        # its default report.txt cannot be written there: said before anything is written
        assert cli.main(["sweep-report", str(out)]) == 2
        _one_line_error(capsys.readouterr().err, "--report", "cannot write")
        argv = ["sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet"]
        assert cli.main(argv) == 2
        _one_line_error(capsys.readouterr().err, "--out", "cannot write")
        assert _snapshot(out) == before


# --- 12. full disks (fault injection) -------------------------------------------------------


def _enospc(*args: object, **kwargs: object) -> None:
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


class _FullConnection(sqlite3.Connection):
    """A connection whose writes of ``FULL_ON`` fail as SQLite's do on a full disk."""

    FULL_ON: tuple[str, ...] = ()

    def _maybe_full(self, sql: str) -> None:
        if any(word in sql for word in self.FULL_ON):
            raise sqlite3.OperationalError("database or disk is full")

    def execute(self, sql: str, *args: object) -> sqlite3.Cursor:  # type: ignore[override]
        self._maybe_full(sql)
        return super().execute(sql, *args)

    def executescript(self, sql: str) -> sqlite3.Cursor:  # type: ignore[override]
        self._maybe_full(sql)
        return super().executescript(sql)


def _full_sqlite(monkeypatch: pytest.MonkeyPatch, *words: str) -> None:
    monkeypatch.setattr(_FullConnection, "FULL_ON", words)
    monkeypatch.setattr(
        sqlite3, "connect", functools.partial(sqlite3.connect, factory=_FullConnection)
    )


def test_a_full_disk_in_run_is_one_line_exit_1_and_creates_nothing(tmp_path, monkeypatch, capsys):
    task = tmp_path / "task.toml"
    task.write_text("[task]\nduration = 0.2\n")
    out = tmp_path / "run"
    monkeypatch.setattr(np, "savez_compressed", _enospc)
    assert cli.main(["run", str(task), "--controller", "mrc", "--out", str(out), "--quiet"]) == 1
    _one_line_error(capsys.readouterr().err, str(out), "no space left on device")
    assert not out.exists()


@pytest.mark.parametrize("where", ["PRAGMA journal_mode", "CREATE TABLE", "BEGIN IMMEDIATE"])
def test_a_new_sweep_on_a_full_disk_leaves_no_store(tmp_path, monkeypatch, capsys, where):
    spec = _spec(tmp_path, 'controllers = ["mrc"]\n[set]\n"task.duration" = 0.2\n')
    out = tmp_path / "new" / "out"
    _full_sqlite(monkeypatch, where)
    assert cli.main(["sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet"]) == 1
    err = capsys.readouterr().err
    _one_line_error(err, str(out / sweeps.STORE_NAME), "no space left on device")
    assert "--fresh" not in err
    assert not (tmp_path / "new").exists()  # no 0-byte store, no lock file, no folder


def test_a_resume_on_a_full_disk_keeps_the_store(one_episode_sweep, tmp_path, monkeypatch, capsys):
    spec, out = one_episode_sweep
    spec.write_text(spec.read_text().replace('["mrc"]', '["mrc", "pid"]'))
    assert cli.main(["sweep", str(spec), "--out", str(out), "--fresh", "--quiet"]) == 0
    db = out / sweeps.STORE_NAME
    conn = sqlite3.connect(db)
    with conn:
        conn.execute("DELETE FROM episodes WHERE idx = 1")
    conn.close()
    capsys.readouterr()
    _full_sqlite(monkeypatch, "INSERT INTO episodes")
    argv = ["sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet"]
    assert cli.main(argv) == 1
    _one_line_error(capsys.readouterr().err, str(db), "no space left on device")
    assert _stored_idx(db) == [0]
    monkeypatch.undo()
    assert cli.main(argv) == 0  # once there is space, it resumes
    assert _stored_idx(db) == [0, 1]


@pytest.mark.parametrize("writer", ["report", "plot"])
def test_a_full_disk_in_sweep_report_keeps_the_old_outputs(
    one_episode_sweep, monkeypatch, capsys, writer
):
    spec, out = one_episode_sweep
    if writer == "plot":  # a sweep with an axis, so that there is a plot to write
        spec.write_text(spec.read_text() + "[axes]\npayload = [0.0, 1.0]\n")
        out = out.parent / "axes"
        assert cli.main(["sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    (out / "report.txt").write_text("the old report\n")
    before = _snapshot(out)
    if writer == "report":
        monkeypatch.setattr(Path, "write_text", _enospc)
        target = out / "report.txt"
    else:
        from matplotlib.figure import Figure

        monkeypatch.setattr(Figure, "savefig", _enospc)
        target = out / "plots" / "axis_payload.png"
    capsys.readouterr()
    assert cli.main(["sweep-report", str(out)]) == 1
    _one_line_error(capsys.readouterr().err, f"{target}: no space left on device")
    assert _snapshot(out) == before


def _mount_tmpfs(folder: Path, size: str) -> bool:
    if os.geteuid() != 0:
        return False
    folder.mkdir()
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)], capture_output=True
    )
    return done.returncode == 0


def _fill(folder: Path) -> None:
    """Write a file in ``folder`` until its file system is full."""
    fd = os.open(folder / "filler", os.O_WRONLY | os.O_CREAT, 0o644)
    try:
        while True:
            os.write(fd, b"\0" * 512)
    except OSError as exc:
        assert exc.errno == errno.ENOSPC
    finally:
        os.close(fd)


def test_a_real_full_disk(tmp_path, capsys):
    fs = tmp_path / "fs"
    if not _mount_tmpfs(fs, "1m"):
        pytest.skip("needs root and `mount -t tmpfs` (a real full file system)")
    try:
        spec = _spec(tmp_path, 'controllers = ["mrc", "pid"]\n[set]\n"task.duration" = 0.2\n')
        task = tmp_path / "task.toml"
        task.write_text("[task]\nduration = 0.2\n")
        old = fs / "old"
        sweep = ["sweep", str(spec), "--workers", "1", "--quiet", "--out"]
        assert cli.main([*sweep, str(old)]) == 0
        assert cli.main(["sweep-report", str(old)]) == 0
        conn = sqlite3.connect(old / sweeps.STORE_NAME)
        with conn:
            conn.execute("DELETE FROM episodes WHERE idx = 1")
        conn.close()
        _fill(fs)
        before = _snapshot(fs)
        capsys.readouterr()
        for argv in (
            [*sweep, str(fs / "new")],  # a new sweep
            [*sweep, str(old)],  # a resume
            ["sweep-report", str(old)],
            ["run", str(task), "--controller", "mrc", "--out", str(fs / "run"), "--quiet"],
        ):
            status = cli.main(argv)
            err = capsys.readouterr().err
            assert status == 1, (argv, err)
            _one_line_error(err, str(fs), "no space left on device")
            assert _snapshot(fs) == before, argv  # nothing created, the old outputs kept
        (fs / "filler").unlink()
        assert cli.main([*sweep, str(old)]) == 0
        assert _stored_idx(old / sweeps.STORE_NAME) == [0, 1]
    finally:
        subprocess.run(["umount", "-l", str(fs)], check=False)


# --- 13. a SIGKILLed sweep's workers --------------------------------------------------------


@needs_proc
def test_the_workers_of_a_sigkilled_sweep_exit(tmp_path):
    spec = _spec(tmp_path, LONG_SWEEP)
    out = tmp_path / "out"
    db = out / sweeps.STORE_NAME
    cmd = _cli("sweep", str(spec), "--out", str(out), "--workers", "2", "--quiet")
    proc = subprocess.Popen(
        cmd, env=ENV, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    children: set[int] = set()
    try:
        # two workers and multiprocessing's resource tracker, and an episode stored
        def started() -> bool:
            children.update(_descendants(proc.pid))
            return len(children) >= 3 and _count(db) >= 1

        _wait(started, "the workers and a stored episode", proc)
        os.kill(proc.pid, signal.SIGKILL)  # the main process only
        proc.wait()
        _wait(lambda: not any(_running(p) for p in children), "the workers to exit")
    finally:
        for pid in children:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    # 20. episodes.csv was written as the episodes finished
    stored = _stored_idx(db)
    written = _csv_idx(out / sweeps.CSV_NAME)
    assert written and set(written) <= set(stored)


# --- 20. episodes.csv of an interrupted sweep ---------------------------------------------


def test_an_interrupted_first_sweep_leaves_episodes_csv_of_what_is_done(tmp_path):
    spec = _spec(tmp_path, LONG_SWEEP)
    out = tmp_path / "out"
    db = out / sweeps.STORE_NAME
    csv_path = out / sweeps.CSV_NAME
    cmd = _cli("sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet")
    proc = subprocess.Popen(
        cmd,
        env=ENV,
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        preexec_fn=_sigint_as_in_a_terminal,
    )
    try:
        # written while it runs, not only at the end
        _wait(csv_path.exists, "episodes.csv", proc)
        _wait(lambda: _count(db) >= 2, "two stored episodes", proc)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=DEADLINE_S)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, err.decode()
    stored = _stored_idx(db)
    assert 2 <= len(stored) < LONG_SWEEP_EPISODES
    assert _csv_idx(csv_path) == stored  # every stored episode, written on the interrupt
    assert not list(out.glob(".episodes.*"))  # no temporary file left
