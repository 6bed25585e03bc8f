"""The controller's drive model: exact lag prediction, one-period inversion, limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydroarm.actuators import ActuatorParams
from hydroarm.drive import DriveModel
from hydroarm.params import ParameterError


def test_advance_is_the_exact_solution_of_the_lag() -> None:
    drive = DriveModel(lag=0.2, gain=0.95, period=0.1)
    tau0, cmd, dt = np.array([1.0, -2.0, 0.5]), np.array([10.0, 0.0, -3.0]), 0.03
    mean, end = drive.advance(tau0, cmd, dt)
    # by hand: τ(t) = k c + (τ0 − k c) e^{−t/τ}
    target = 0.95 * cmd
    np.testing.assert_allclose(end, target + (tau0 - target) * math.exp(-dt / 0.2), rtol=1e-14)
    # the mean is the integral over the interval / dt (fine midpoint sum)
    t = (np.arange(20000) + 0.5) * dt / 20000
    samples = target + (tau0 - target) * np.exp(-t[:, None] / 0.2)
    np.testing.assert_allclose(mean, samples.mean(axis=0), rtol=1e-8)


def test_invert_reaches_the_target_at_the_end_of_one_period() -> None:
    drive = DriveModel(lag=0.2, gain=0.95, limit=1e6, period=0.1)
    tau0, goal = np.array([3.0, -1.0, 0.0]), np.array([-4.0, 2.0, 7.0])
    command = drive.invert(tau0, goal)
    # the period in substeps, as the observer integrates it
    tau = tau0
    for _ in range(7):
        _, tau = drive.advance(tau, command, 0.1 / 7)
    np.testing.assert_allclose(tau, goal, rtol=1e-12, atol=1e-12)
    # 1/(1 − e^{−0.5}) ≈ 2.54: the command overshoots the target to get there in time
    assert abs(command[2]) > 2.5 * abs(goal[2]) / 0.95


def test_invert_is_clipped_at_the_command_limit() -> None:
    drive = DriveModel(lag=0.2, gain=1.0, limit=5.0, period=0.1)
    assert np.abs(drive.invert(np.zeros(3), np.full(3, 100.0))).max() == 5.0


def test_without_lag_the_command_is_the_target_over_the_gain() -> None:
    drive = DriveModel(lag=0.0, gain=0.95, period=0.1)
    assert drive.alpha == 0.0
    goal = np.array([1.0, 2.0, 3.0])
    np.testing.assert_allclose(drive.invert(np.ones(3), goal), goal / 0.95)
    np.testing.assert_allclose(drive.command_for(goal), goal / 0.95)


def test_of_reads_the_actuator_characteristics() -> None:
    act = ActuatorParams()  # §4.1: 200 ms lag, 95 %, driver divides by N only
    drive = DriveModel.of(act)
    assert (drive.lag, drive.gain, drive.limit) == (0.2, 0.95, act.command_limit)
    assert DriveModel.of(act, model_lag=False).lag == 0.0
    assert DriveModel.of(act, known_efficiency=False).gain == 1.0
    compensated = ActuatorParams(compensate_efficiency=True)
    assert DriveModel.of(compensated).gain == 1.0
    assert DriveModel.of(ActuatorParams(time_constant=0.0, dead_time=0.2)).lag == 0.0


@pytest.mark.parametrize(
    ("field", "value"), [("lag", -0.1), ("gain", 0.0), ("period", float("nan")), ("limit", 0.0)]
)
def test_bad_drive_parameters_are_named(field: str, value: float) -> None:
    with pytest.raises(ParameterError, match=field):
        DriveModel(**{field: value})


@pytest.mark.parametrize("lag", [0.0, 0.2])
def test_advance_steps_is_advance_repeated_bit_for_bit(lag: float) -> None:
    drive = DriveModel(lag=lag, gain=0.95, period=0.1)
    tau_a, command = np.array([0.3, -1.2, 2.0]), np.array([1.0, 0.5, -4.0])
    means, end = drive.advance_steps(tau_a, command, 0.02, 5)
    state, expected = tau_a, []
    for _ in range(5):
        mean, state = drive.advance(state, command, 0.02)
        expected.append(mean)
    assert len(means) == 5
    for got, want in zip(means, expected, strict=True):
        np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(end, state)
    if lag:  # and the lag's closed form: τ_a(t) = c + (τ_a(0) − c) e^(−t/τ)
        target = 0.95 * command
        np.testing.assert_allclose(end, target + (tau_a - target) * np.exp(-0.1 / lag))


def test_command_sensitivity_is_the_lag_step_integrated_once_and_twice() -> None:
    """s_v = ∫₀ᵀ (1 − e^(−t/τ)) dt, s_q = ∫₀ᵀ ∫₀ᵗ (1 − e^(−s/τ)) ds dt (quadrature)."""
    import math

    from scipy.integrate import quad

    from hydroarm.drive import command_sensitivity

    for T, lag in ((0.01, 0.02), (0.1, 0.2), (0.1, 0.0)):
        alpha, s_q, s_v = command_sensitivity(T, lag)

        def step(t: float, lag: float = lag) -> float:
            return 1.0 - math.exp(-t / lag) if lag > 0.0 else 1.0

        assert alpha == (math.exp(-T / lag) if lag > 0.0 else 0.0)
        assert s_v == pytest.approx(quad(step, 0.0, T)[0], rel=1e-10)
        assert s_q == pytest.approx(quad(lambda t: quad(step, 0.0, t)[0], 0.0, T)[0], rel=1e-8)
