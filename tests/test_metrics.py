"""Episode metrics against hand calculations."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from hydroarm._checks import StateError
from hydroarm.metrics import episode_metrics

T = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
# joint error norms 0, 5, 2, 1, 0 rad
JE = np.array([[0, 0, 0], [3, 4, 0], [0, 0, 2], [1, 0, 0], [0, 0, 0]], float)


def compute(**overrides):
    args = dict(
        time=T,
        joint_error=JE,
        task_error=0.01 * JE,
        observer_error=np.tile([0.0, 0.0, 0.1], (5, 1)),
        joint_torque=np.tile([3.0, -4.0, 0.0], (5, 1)),
        motor_command=np.array([[1, 0, 0], [5, 0, 0], [-5, 1, 0], [4.9, 0, 0], [0, 0, 0]], float),
        saturation=5.0,
    )
    args.update(overrides)
    return episode_metrics(**args)


def test_error_integrals_by_hand() -> None:
    m = compute()
    # trapezoid on ‖e‖² = 0, 25, 4, 1, 0: 12.5 + 14.5 + 2.5 + 0.5
    assert m["joint_ise"] == pytest.approx(30.0)
    assert m["joint_iae"] == pytest.approx(2.5 + 3.5 + 1.5 + 0.5)
    assert m["joint_rms"] == pytest.approx(math.sqrt(30.0 / 4.0))
    assert m["joint_max"] == 5.0
    # after t_cut = 2 s: ‖e‖ = 2, 1, 0 over 2 s
    assert m["joint_ise_after_cut"] == pytest.approx(2.5 + 0.5)
    assert m["joint_iae_after_cut"] == pytest.approx(1.5 + 0.5)
    assert m["joint_rms_after_cut"] == pytest.approx(math.sqrt(3.0 / 2.0))
    assert m["joint_max_after_cut"] == 2.0
    # task error is the joint error scaled by 0.01 m
    assert m["task_ise"] == pytest.approx(30.0e-4)
    assert m["task_max"] == pytest.approx(0.05)
    assert m["observer_rms"] == pytest.approx(0.1) and m["observer_max"] == pytest.approx(0.1)
    assert m["duration"] == 4.0 and m["t_cut"] == 2.0


def test_torques_and_saturation_by_hand() -> None:
    m = compute()
    assert m["torque_peak"] == 4.0
    assert m["torque_rms"] == pytest.approx(5.0)  # ‖(3, −4, 0)‖ constant
    assert m["motor_peak"] == 5.0
    # ‖cmd‖² = 1, 25, 26, 24.01, 0 by the trapezoid over 4 s
    ms = (0.5 * (1 + 25) + 0.5 * (25 + 26) + 0.5 * (26 + 24.01) + 0.5 * 24.01) / 4.0
    assert m["motor_rms"] == pytest.approx(math.sqrt(ms))
    # at the limit in samples 1 and 2 (+5 and −5); 4.9 is not
    assert m["saturated_fraction"] == pytest.approx(0.4)
    assert m["saturated_fraction_1"] == pytest.approx(0.4)
    assert m["saturated_fraction_2"] == 0.0
    per_joint = compute(saturation=[6.0, 1.0, 1.0])
    assert per_joint["saturated_fraction_1"] == 0.0
    assert per_joint["saturated_fraction_2"] == pytest.approx(0.2)


def test_json_ready_and_t_cut_keyword() -> None:
    m = compute(t_cut=3.0)
    assert all(type(v) is float for v in m.values())
    assert json.loads(json.dumps(m)) == m
    assert m["joint_ise_after_cut"] == pytest.approx(0.5)


def test_units_cover_every_key_and_observer_time() -> None:
    from hydroarm.metrics import UNITS

    m = compute()
    assert set(UNITS) == set(m)
    assert UNITS["task_ise"] == "m^2 s" and UNITS["joint_rms"] == "rad"
    # observer error sampled at its own times: 0.1 rad at t = 0, 2, 4 (hand value 0.1)
    m = compute(observer_time=[0.0, 2.0, 4.0], observer_error=np.tile([0.1, 0, 0], (3, 1)))
    assert m["observer_rms"] == pytest.approx(0.1) and m["observer_rms_after_cut"] == pytest.approx(
        0.1
    )
    with pytest.raises(StateError, match="observer_error"):
        compute(observer_time=[0.0, 2.0, 4.0])


def test_input_checks() -> None:
    with pytest.raises(StateError, match="joint_error"):
        compute(joint_error=JE[:4])
    with pytest.raises(StateError, match="increasing"):
        compute(time=np.array([0.0, 1.0, 1.0, 2.0, 3.0]))
    with pytest.raises(StateError, match="t_cut"):
        compute(t_cut=4.0)
    with pytest.raises(StateError, match="saturation"):
        compute(saturation=0.0)
