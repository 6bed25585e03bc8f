"""Payload estimate: its regressor against the Newton–Euler model, its update law, an episode."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import hydroarm
from hydroarm.adaptation import PayloadAdaptation, PayloadEstimator, payload_regressor
from hydroarm.dynamics import AnalyticModel
from hydroarm.params import ParameterError, Payload

ARM = hydroarm.ArmParams.paper()
RNG = np.random.default_rng(11)


def test_regressor_is_the_newton_euler_torque_of_a_point_mass_at_the_tip() -> None:
    """φ from the Jacobian against the RNEA of the arm with and without a 1 kg payload."""
    point = dataclasses.replace(ARM, payload=Payload(1.0, radius=1e-9))
    bare, loaded = AnalyticModel(ARM), AnalyticModel(point)
    for _ in range(5):
        q, qd, qdd = RNG.uniform(-2, 2, 3), RNG.uniform(-1, 1, 3), RNG.uniform(-3, 3, 3)
        expected = loaded.inverse_dynamics(q, qd, qdd) - bare.inverse_dynamics(q, qd, qdd)
        np.testing.assert_allclose(payload_regressor(ARM, q, qd, qdd), expected, atol=1e-11)


def _estimate(mass: float, steps: int, *, time_constant: float = 0.3) -> PayloadEstimator:
    """The law in a loop where d̂ is exactly what the missing mass leaves (static pose)."""
    est = PayloadEstimator(ARM, PayloadAdaptation(time_constant=time_constant), period=0.1)
    q, zero = np.array([0.3, 1.0, -1.5]), np.zeros(3)
    phi = payload_regressor(ARM, q, zero, zero)
    for _ in range(steps):
        est.update(q, zero, zero, -(mass - est.mass) * phi)
    return est


def test_update_law_converges_geometrically_to_the_payload() -> None:
    # κ = T/τ_m = 1/3 of the gap per step (times φᵀφ/(φᵀφ + 1) ≈ 0.98 here)
    assert _estimate(10.0, 1).mass == pytest.approx(10.0 / 3, rel=0.03)
    assert _estimate(10.0, 30).mass == pytest.approx(10.0, rel=1e-4)


def test_estimate_is_bounded() -> None:
    assert _estimate(-5.0, 50).mass == 0.0  # never negative
    assert _estimate(500.0, 200).mass == PayloadAdaptation().max_mass


def test_returned_shift_is_the_change_times_the_regressor() -> None:
    est = PayloadEstimator(ARM, PayloadAdaptation(), period=0.1)
    q, zero = np.array([0.0, 0.8, -1.0]), np.zeros(3)
    phi = payload_regressor(ARM, q, zero, zero)
    delta, shift = est.update(q, zero, zero, -4.0 * phi)
    assert delta > 0 and est.mass == delta
    np.testing.assert_allclose(shift, delta * phi)


@pytest.mark.parametrize("field", ["time_constant", "max_mass"])
def test_bad_settings_are_named(field: str) -> None:
    with pytest.raises(ParameterError, match=field):
        PayloadAdaptation(**{field: 0.0})
