"""Joint sensors: latency, lag, noise statistics, reproducibility, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydroarm.params import ParameterError
from hydroarm.sensors import JointSensor, SensorParams


def test_delay_model_returns_position_one_response_time_earlier() -> None:
    params = SensorParams(period=0.1, response_time=0.2, noise_mean=0.0, noise_std=0.0)
    sensor = JointSensor(params, np.random.default_rng(0))
    q0 = np.array([0.1, 0.2, 0.3])
    sensor.reset(q0)
    truth = [q0 + 0.01 * k for k in range(1, 8)]
    out = [sensor.measure(q) for q in truth]
    np.testing.assert_array_equal(out[0], q0)
    np.testing.assert_array_equal(out[1], q0)
    for k in range(2, 7):
        np.testing.assert_array_equal(out[k], truth[k - 2])


def test_paper_default_is_one_sample_latency() -> None:
    params = SensorParams()
    assert params.delay_samples == 1 and params.response_model == "delay"
    sensor = JointSensor(SensorParams.ideal(), np.random.default_rng(0))
    sensor.reset(np.zeros(3))
    np.testing.assert_array_equal(sensor.measure([1.0, 2.0, 3.0]), [1.0, 2.0, 3.0])


def test_lag_model_matches_first_order_step_response() -> None:
    params = SensorParams(response_model="lag", response_time=0.3, noise_mean=0, noise_std=0)
    sensor = JointSensor(params, np.random.default_rng(0))
    sensor.reset(np.zeros(3))
    step = np.array([1.0, -2.0, 0.5])
    for k in range(1, 31):
        y = sensor.measure(step)
        t = k * 0.1
        np.testing.assert_allclose(y, step * (1 - math.exp(-t / 0.3)), rtol=1e-12)


def test_noise_statistics_with_fixed_seed() -> None:
    sensor = JointSensor(SensorParams(response_time=0.0), np.random.default_rng(123))
    q = np.array([0.5, -1.0, 2.0])
    sensor.reset(q)
    err = np.array([sensor.measure(q) - q for _ in range(20000)])
    # standard error of the mean 0.01/√20000 = 7e-5; of the std ≈ 5e-5
    np.testing.assert_allclose(err.mean(axis=0), 0.01, atol=4e-4)
    np.testing.assert_allclose(err.std(axis=0), 0.01, atol=3e-4)
    # independent joints
    c = np.corrcoef(err.T)
    assert np.all(np.abs(c[np.triu_indices(3, 1)]) < 0.03)


def test_same_seed_same_readings() -> None:
    def run(seed: int) -> np.ndarray:
        s = JointSensor(SensorParams(), np.random.default_rng(seed))
        s.reset(np.zeros(3))
        return np.array([s.measure(np.full(3, 0.1 * k)) for k in range(10)])

    np.testing.assert_array_equal(run(5), run(5))
    assert not np.array_equal(run(5), run(6))


def test_validation() -> None:
    with pytest.raises(ParameterError, match="response_time.*multiple of period"):
        SensorParams(response_time=0.15)
    SensorParams(response_time=0.15, response_model="lag")  # fine for the lag
    with pytest.raises(ParameterError, match="noise_std"):
        SensorParams(noise_std=-0.1)
    with pytest.raises(ParameterError, match="period"):
        SensorParams(period=0.0)
    with pytest.raises(ParameterError, match="response_model"):
        SensorParams(response_model="fast")  # type: ignore[arg-type]
    with pytest.raises(RuntimeError, match="reset"):
        JointSensor(SensorParams(), np.random.default_rng(0)).measure(np.zeros(3))
    with pytest.raises(TypeError, match="Generator"):
        JointSensor(SensorParams(), 42)  # type: ignore[arg-type]
