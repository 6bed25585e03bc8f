"""SIGTERM and SIGHUP end a command like Ctrl-C: clean-up runs, exit status 128 + n."""

from __future__ import annotations

import os
import signal
import time

import pytest

from hydroarm import cli

# SIGTERM to a real `hydroarm sweep --workers 2`: tests/test_sweeps.py


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP])
def test_a_signal_unwinds_like_ctrl_c_and_gives_128_plus_n(
    signum: int, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    cleaned = []

    def command(args: object) -> int:
        try:
            os.kill(os.getpid(), signum)
            time.sleep(5)  # the handler raises before this ends
            return 0
        finally:
            cleaned.append(True)  # what `with` blocks and `finally` clauses do

    monkeypatch.setattr(cli, "_cmd_check", command)
    assert cli.main(["check"]) == 128 + signum
    assert cleaned == [True]
    assert signal.Signals(signum).name in capsys.readouterr().err
    # the handlers are the previous ones again
    assert signal.getsignal(signum) in (signal.SIG_DFL, signal.default_int_handler)
