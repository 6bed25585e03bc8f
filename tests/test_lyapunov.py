"""The paper's Lyapunov function (3.1): hand values, its potential term, a run."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import hydroarm
from hydroarm import experiment, lyapunov, taskfile
from hydroarm.controllers import MRCGains
from hydroarm.dynamics import AnalyticModel
from hydroarm.episode import run_episode
from hydroarm.observer import ObserverGains
from hydroarm.params import ParameterError

TASKS = Path(__file__).resolve().parents[1] / "tasks"
ARM = hydroarm.ArmParams.paper()
Z = np.zeros(3)


def test_tracking_part_by_hand() -> None:
    """No observer error: V = ½|ė + εe|² + ½ eᵀ(K_P + εK_D − ε²)e."""
    model = AnalyticModel(ARM)
    q = np.array([0.3, 1.0, -1.2])
    e, ed = np.array([0.1, -0.2, 0.05]), np.array([0.3, 0.0, -0.1])
    v = lyapunov.value(
        model,
        MRCGains(),
        ObserverGains(),
        q=q,
        qd=Z,
        q_hat=q,
        qd_hat=Z,
        q_ref=q + e,
        qd_ref=ed,
        epsilon=1.0,
    )
    kp, kd = np.array([5.0, 10.0, 12.0]), np.array([3.0, 5.0, 8.0])
    expected = 0.5 * np.sum((ed + e) ** 2) + 0.5 * np.sum((kp + kd - 1.0) * e**2)
    assert v == pytest.approx(expected, rel=1e-12)


def test_observer_part_and_its_potential_term() -> None:
    """The potential term U(q) − U(q̂) − g(q̂)ᵀe_o is ½ e_oᵀ(∂g/∂q)e_o to second order."""
    model = AnalyticModel(ARM)
    q_hat = np.array([0.4, 0.9, -1.4])
    eo = 1e-3 * np.array([1.0, -2.0, 1.5])
    edo = np.array([0.2, -0.1, 0.3])
    v = lyapunov.value(
        model,
        MRCGains(),
        ObserverGains(),
        q=q_hat + eo,
        qd=edo,
        q_hat=q_hat,
        qd_hat=Z,
        q_ref=q_hat,
        qd_ref=Z,
        epsilon=1.0,
    )
    h = 1e-6
    dg = np.column_stack(
        [
            (model.restoring(q_hat + h * u) - model.restoring(q_hat - h * u)) / (2 * h)
            for u in np.eye(3)
        ]
    )
    M = model.mass_matrix(q_hat)
    L = np.array(ObserverGains().L)
    expected = 0.5 * edo @ M @ edo + 0.5 * eo @ (L * eo) + 0.5 * eo @ dg @ eo
    assert v == pytest.approx(expected, rel=1e-5)


def test_epsilon_must_be_below_the_smallest_derivative_gain() -> None:
    one = np.zeros((1, 3))
    with pytest.raises(ParameterError, match="epsilon"):
        lyapunov.evaluate(
            AnalyticModel(ARM),
            MRCGains(),
            ObserverGains(),
            time=np.zeros(1),
            q=one,
            qd=one,
            q_hat=one,
            qd_hat=one,
            q_ref=one,
            qd_ref=one,
            epsilon=3.0,
        )


def test_v_falls_by_orders_of_magnitude_along_the_ideal_line() -> None:
    exp = taskfile.load(TASKS / "line_ideal.toml")
    exp = dataclasses.replace(
        exp, options=dataclasses.replace(exp.options, observer_integrator="mujoco")
    )
    ep, _ = run_episode(exp.env, experiment.make_policy(exp, "mrc"))
    trace = lyapunov.of_episode(exp.env, ep, exp.mrc, exp.observer)
    m = trace.metrics()
    assert m["lyapunov_epsilon"] == 1.5  # λ_min(K_D)/2
    assert m["lyapunov_final"] < 1e-3 * m["lyapunov_initial"]
    assert 0.0 <= m["lyapunov_increasing_fraction"] <= 1.0
    assert len(trace.rate) == len(ep.control_time) - 1
