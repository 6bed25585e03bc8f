"""The shipped tasks track: issue targets measured on the ideal and disturbed line.

Thresholds are those of docs/reproduction.md's targets; the episodes are
deterministic for their seeds (the disturbed line's noise and uncertainty are drawn
from seed 0). The observer is integrated by MuJoCo's RK4 on the same equations
(equal to the analytic RK4 to round-off, tests/test_observer_integrator.py), for speed.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from hydroarm import experiment, taskfile
from hydroarm.episode import run_episode

TASKS = Path(__file__).resolve().parents[1] / "tasks"


def _run(name: str, controller: str = "mrc", **changes: object) -> tuple:
    exp = taskfile.load(TASKS / name)
    env = {k: v for k, v in changes.items() if k in ("payload", "seed")}
    opts = {k: v for k, v in changes.items() if k not in env}
    exp = dataclasses.replace(
        exp,
        env=dataclasses.replace(exp.env, **env),
        options=dataclasses.replace(exp.options, observer_integrator="mujoco", **opts),
    )
    policy = experiment.make_policy(exp, controller)
    ep, _ = run_episode(exp.env, policy)
    err = np.linalg.norm(ep.p_des - ep.p, axis=1)
    after = ep.time >= experiment.TRANSIENT_CUTOFF
    return exp, ep, err, after, policy


def test_mrc_tracks_the_ideal_line() -> None:
    exp, ep, err, after, _ = _run("line_ideal.toml")
    assert err[0] == pytest.approx(np.linalg.norm(exp.env.initial_error), rel=1e-6)
    assert err[-1] <= 0.002  # m, final
    assert np.sqrt(np.mean(err[after] ** 2)) <= 0.01  # m, RMS after 2 s
    assert np.abs(ep.motor[after]).max() <= 1.0  # N·m, motor side
    assert not ep.saturated.any()


def test_mrc_tracks_the_disturbed_line_and_identifies_the_payload() -> None:
    exp, ep, err, after, policy = _run("line_disturbed.toml")
    assert exp.env.payload == 10.0 and not exp.options.payload_known
    assert err[-1] <= 0.02
    # issue 8's target (its 5 cm aim is missed by about 7 mm: docs/reproduction.md)
    assert np.sqrt(np.mean(err[after] ** 2)) <= 0.10
    assert policy.payload_estimate == pytest.approx(exp.env.payload, rel=0.15)
    assert not ep.saturated.any()


def test_the_literal_reading_does_not_track() -> None:
    """tasks/paper/: the same settings with the paper's PD observer (a finding)."""
    exp = taskfile.load(TASKS / "paper" / "line_ideal.toml")
    exp = dataclasses.replace(exp, env=dataclasses.replace(exp.env, duration=5.0))
    ep, _ = run_episode(exp.env, experiment.make_policy(exp, "mrc"))
    err = np.linalg.norm(ep.p_des - ep.p, axis=1)
    assert np.sqrt(np.mean(err[ep.time >= 2.0] ** 2)) > 0.1


@pytest.mark.parametrize("predict_law", [True, False])
def test_the_unloaded_arm_in_the_realistic_plant(predict_law: bool) -> None:
    """Held out: no payload, seed 5 (a light draw of the 10 % uncertainty).

    MuJoCo's added mass makes this plant about 0.7 of the model's inertia, below the
    0.75 the loop tolerates with the law on the state now (hydroarm.stability); with
    the law one period ahead (the working design) it tracks.
    """
    _, ep, err, after, _ = _run("line_disturbed.toml", payload=0.0, seed=5, predict_law=predict_law)
    rms = np.sqrt(np.mean(err[after] ** 2))
    motor_peak = np.abs(ep.motor[after]).max()
    if predict_law:
        assert rms <= 0.05 and motor_peak < 5.0
    else:  # it rings up to the ±5 N·m motor limit
        assert rms > 0.2 and motor_peak >= 5.0 * (1 - 1e-9)
