"""The Gauss–Markov (Ornstein–Uhlenbeck) current: statistics, seeding, use in episodes."""

import dataclasses
import math

import numpy as np
import pytest

from hydroarm import taskfile
from hydroarm.currents import GaussMarkovCurrent, current_rng
from hydroarm.params import ParameterError


def _ou(tau=2.0, sigma=0.3, dt=0.1, mean=(0.4, -0.2, 0.1), seed=7, start="stationary"):
    gm = GaussMarkovCurrent(tau=tau, sigma=sigma, start=start)
    return gm.process(mean, dt, np.random.default_rng(seed))


def test_mean_variance_and_correlation_time():
    tau, sigma, dt, n = 2.0, 0.3, 0.1, 200_000
    mean = np.array([0.4, -0.2, 0.1])
    x = _ou(tau, sigma, dt, mean).sample(n)
    # effective sample size of an AR(1) with a = exp(-dt/tau): n (1 - a) / (1 + a)
    a = math.exp(-dt / tau)
    n_eff = n * (1 - a) / (1 + a)
    se_mean = sigma / math.sqrt(n_eff)
    np.testing.assert_allclose(x.mean(axis=0), mean, atol=4 * se_mean)
    # variance: relative standard error about sqrt(2 / n_eff)
    np.testing.assert_allclose(x.var(axis=0), sigma**2, rtol=4 * math.sqrt(2 / n_eff))
    # lag-one autocorrelation is a = exp(-dt/tau); the correlation time from it
    d = x - x.mean(axis=0)
    rho1 = (d[1:] * d[:-1]).mean(axis=0) / d.var(axis=0)
    np.testing.assert_allclose(rho1, a, atol=4 * math.sqrt((1 - a**2) / n))
    tau_hat = -dt / np.log(rho1)
    np.testing.assert_allclose(tau_hat, tau, rtol=0.1)
    # the autocorrelation at lag tau is exp(-1)
    k = int(round(tau / dt))
    rho_tau = (d[k:] * d[:-k]).mean(axis=0) / d.var(axis=0)
    np.testing.assert_allclose(rho_tau, math.exp(-1), atol=0.03)


def test_statistics_do_not_depend_on_the_period():
    # exact discretisation: the same stationary variance at a coarse period
    x = _ou(tau=0.5, sigma=0.2, dt=1.0, seed=3).sample(50_000)
    np.testing.assert_allclose(x.std(axis=0), 0.2, rtol=0.03)


def test_reverts_to_its_mean_from_the_mean_start():
    p = _ou(sigma=0.0, start="mean")
    np.testing.assert_array_equal(p.sample(10), np.tile(p.mean, (10, 1)))
    p = _ou(tau=1.0, sigma=0.5, dt=0.1, start="mean", seed=1)
    p.value = p.mean + 1.0  # displaced: expected decay exp(-t/tau)
    paths = []
    for s in range(400):
        q = _ou(tau=1.0, sigma=0.5, dt=0.1, start="mean", seed=100 + s)
        q.value = q.mean + 1.0
        paths.append(q.sample(10)[-1] - q.mean)
    np.testing.assert_allclose(np.mean(paths), math.exp(-1.0), atol=0.06)


def test_seeded_and_reproducible():
    a = GaussMarkovCurrent().process((0, 0, 0), 0.1, current_rng(5)).sample(20)
    b = GaussMarkovCurrent().process((0, 0, 0), 0.1, current_rng(5)).sample(20)
    c = GaussMarkovCurrent().process((0, 0, 0), 0.1, current_rng(6)).sample(20)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


@pytest.mark.parametrize(
    "kwargs", [dict(tau=0.0), dict(tau=-1.0), dict(sigma=-0.1), dict(start="zero")]
)
def test_bad_parameters(kwargs):
    with pytest.raises(ParameterError):
        GaussMarkovCurrent(**kwargs)


def test_task_file_and_episode(tmp_path):
    from hydroarm import experiment

    text = (
        '[task]\nduration = 1.0\n[plant]\nmode = "mujoco"\n'
        "[plant.current]\nspeed = 0.5\n"
        "[plant.current.gauss_markov]\ntau = 2.0\nsigma = 0.2\n"
    )
    path = tmp_path / "t.toml"
    path.write_text(text)
    exp = taskfile.load(path)
    assert exp.env.current_process == GaussMarkovCurrent(tau=2.0, sigma=0.2)
    again = taskfile.parse(__import__("tomllib").loads(taskfile.dumps(exp)))
    assert again.env == exp.env
    r1 = experiment.run(exp, controllers=("pid",))["pid"]
    r2 = experiment.run(exp, controllers=("pid",))["pid"]
    assert r1 == r2
    const = dataclasses.replace(exp, env=dataclasses.replace(exp.env, current_process=None))
    r0 = experiment.run(const, controllers=("pid",))["pid"]
    assert r0["task_ise"] != r1["task_ise"]
    zero = dataclasses.replace(
        exp, env=dataclasses.replace(exp.env, current_process=GaussMarkovCurrent(sigma=0.0))
    )
    rz = experiment.run(zero, controllers=("pid",))["pid"]
    assert rz["task_ise"] == pytest.approx(r0["task_ise"], rel=1e-9)
    with pytest.raises(taskfile.TaskFileError, match="gauss_markov"):
        taskfile.parse({"plant": {"current": {"gauss_markov": {"tau": -1.0}}}})
    with pytest.raises(taskfile.TaskFileError, match="gauss_markov.*unknown key"):
        taskfile.parse({"plant": {"current": {"gauss_markov": {"tua": 1.0}}}})
