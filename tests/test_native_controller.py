"""The controller period in C against the Python controllers, and the "frozen" prediction.

The native period (:mod:`hydroarm.native_controller`) is held to the Python reference
over whole episodes of an MJCF arm (payload estimate, current, noise, both laws, both
predictions); the hand-over between the two (a read of the controller's objects in the
middle of an episode) keeps the run the same. The "frozen" prediction
(:meth:`hydroarm.observer.PredictorObserver.frozen_step`) is checked against the exact
solution where M and b are truly constant, and the loop's analysis of it
(:func:`hydroarm.stability.frozen_model`) against the code on a linear model.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from hydroarm import episode, experiment, native, stability, taskfile
from hydroarm._checks import NonFiniteError
from hydroarm.drive import DriveModel
from hydroarm.observer import ModelIntegrator, PredictorObserver, SampledGains

ROOT = Path(__file__).resolve().parents[1]
ALPHA = ROOT / "tasks" / "alpha5"

needs_native = pytest.mark.skipif(not native.available(), reason="no native library")


def _observation(t: float = 0.0, q: np.ndarray | None = None) -> dict:
    """A controller's observation of the Alpha-class arm at rest at the origin."""
    zero = np.zeros(4)
    return {
        "time": t,
        "joint_pos": zero if q is None else q,
        "q_ref": zero,
        "qd_ref": zero,
        "qdd_ref": zero,
    }


def _experiment(name: str, *, duration: float, **options: object) -> taskfile.Experiment:
    exp = taskfile.load(ALPHA / f"{name}.toml")
    env = dataclasses.replace(exp.env, duration=duration)
    return dataclasses.replace(exp, env=env, options=dataclasses.replace(exp.options, **options))


@needs_native
@pytest.mark.parametrize("prediction", ["rk4", "frozen"])
@pytest.mark.parametrize("controller", ["mrc", "pid"])
def test_the_native_period_runs_the_python_controllers_episode(
    prediction: str, controller: str
) -> None:
    """The disturbed line (payload estimate moving, current, noise): the same episode."""
    runs = {}
    for use_native in (False, True):
        exp = _experiment("line_disturbed", duration=3.0, prediction=prediction, native=use_native)
        policy = experiment.make_policy(exp, controller)
        ep, _ = episode.run_episode(exp.env, policy)
        runs[use_native] = (ep, policy)
    (py, py_policy), (c, c_policy) = runs[False], runs[True]
    assert py_policy.native_reason == "native is off"
    assert c_policy.native_reason is None  # it ran in C
    assert py.q.shape == c.q.shape
    for field in ("q", "q_hat", "qd_hat", "command", "p"):
        a, b = getattr(py, field), getattr(c, field)
        assert np.max(np.abs(a - b)) <= 1e-9, field
    # the payload estimate moved (the regressor and the model's payload body in C)
    assert py_policy.payload_estimate > 0.1
    assert c_policy.payload_estimate == pytest.approx(py_policy.payload_estimate, abs=1e-9)


@needs_native
def test_the_six_joint_arm_runs_the_same_episode_in_c() -> None:
    """generic6's disturbed line (n = 6, its own payload body and tool site)."""
    runs = []
    for use_native in (False, True):
        exp = taskfile.load(ROOT / "tasks" / "generic6" / "line_disturbed.toml")
        exp = dataclasses.replace(
            exp,
            env=dataclasses.replace(exp.env, duration=2.0),
            options=dataclasses.replace(exp.options, native=use_native),
        )
        policy = experiment.make_policy(exp, "mrc")
        ep, _ = episode.run_episode(exp.env, policy)
        assert (policy.native_reason is None) == use_native
        runs.append(ep)
    assert runs[0].q.shape[1] == 6
    assert np.max(np.abs(runs[0].q - runs[1].q)) <= 1e-9
    assert np.max(np.abs(runs[0].command - runs[1].command)) <= 1e-9


@needs_native
def test_reading_the_objects_mid_episode_hands_the_state_over_and_back() -> None:
    """A read of ``predictor`` syncs the objects; the next period loads them again."""
    exp = _experiment("line_disturbed", duration=2.0, prediction="frozen")
    plain, _ = episode.run_episode(exp.env, experiment.make_policy(exp, "mrc"))
    policy = experiment.make_policy(exp, "mrc")
    reads = []

    class Inspecting:
        def reset(self, obs: dict) -> None:
            policy.reset(obs)

        def __call__(self, obs: dict) -> np.ndarray:
            command = policy(obs)
            if len(reads) < 200:  # the first 200 periods read the objects every time
                reads.append(policy.predictor.disturbance.copy())
            return command

        @property
        def estimate(self) -> tuple[np.ndarray, np.ndarray]:
            return policy.estimate

    inspected, _ = episode.run_episode(exp.env, Inspecting())
    assert policy.native_reason is None
    assert len(reads) == 200 and np.any(np.abs(reads[-1]) > 0)
    assert np.max(np.abs(inspected.q - plain.q)) <= 1e-9
    assert np.max(np.abs(inspected.command - plain.command)) <= 1e-9
    # the objects after the episode equal the state the C period ended with
    mass = policy.payload_estimate
    assert policy.payload.mass == mass
    assert policy.model.payload is not None and policy.model.payload.mass == mass


@needs_native
def test_a_model_replaced_mid_episode_is_run_in_python_from_then_on() -> None:
    """use_integrator after the start (a moving base's model, say) ends the native period."""
    exp = _experiment("line_disturbed", duration=1.0, prediction="frozen")
    plain, _ = episode.run_episode(exp.env, experiment.make_policy(exp, "mrc"))
    policy = experiment.make_policy(exp, "mrc")
    calls = [0]

    class Swapping:
        def reset(self, obs: dict) -> None:
            policy.reset(obs)

        def __call__(self, obs: dict) -> np.ndarray:
            calls[0] += 1
            if calls[0] == 50:  # an integrator of the same model, a new object
                pred = policy.predictor
                pred.use_integrator(
                    ModelIntegrator(
                        pred.model, timestep=pred.period / pred.substeps, integrator="mujoco"
                    )
                )
            return policy(obs)

        @property
        def estimate(self) -> tuple[np.ndarray, np.ndarray]:
            return policy.estimate

    swapped, _ = episode.run_episode(exp.env, Swapping())
    assert policy.native_reason is not None  # Python since the swap
    assert np.max(np.abs(swapped.q - plain.q)) <= 1e-9
    assert np.max(np.abs(swapped.command - plain.command)) <= 1e-9


def test_the_paper_arm_and_the_pd_observer_run_in_python() -> None:
    paper = taskfile.load(ROOT / "tasks" / "line_ideal.toml")
    literal = taskfile.load(ROOT / "tasks" / "paper" / "line_ideal.toml")
    for exp in (paper, literal):
        policy = experiment.make_policy(exp, "mrc")
        episode.run_episode(dataclasses.replace(exp.env, duration=0.3), policy)
        reason = policy.native_reason
        assert reason is not None and ("analytic model" in reason or "PD observer" in reason)


@needs_native
def test_a_bad_reading_is_named_as_in_python() -> None:
    exp = _experiment("line_ideal", duration=0.5, prediction="frozen")
    policy = experiment.make_policy(exp, "mrc")
    policy.reset(_observation())
    policy(_observation())
    assert policy.native_reason is None
    with pytest.raises(ValueError, match="joint_pos"):
        policy(_observation(0.01, np.array([0.0, math.nan, 0.0, 0.0])))
    with pytest.raises(ValueError, match="every period"):
        policy(_observation(0.05))


@needs_native
def test_a_diverging_model_ends_with_the_python_error() -> None:
    """An absurd reading makes the model's state non-finite: NonFiniteError, both ways."""
    for use_native in (False, True):
        exp = _experiment("line_ideal", duration=0.5, prediction="frozen", native=use_native)
        policy = experiment.make_policy(exp, "mrc")
        policy.reset(_observation())
        policy(_observation())
        with pytest.raises((NonFiniteError, np.linalg.LinAlgError)):
            for k in range(1, 20):
                policy(_observation(0.01 * k, np.full(4, 1e300)))


# --- the "frozen" prediction ----------------------------------------------------------


class _ConstantModel:
    """M and b that do not depend on the state: the frozen step is then exact."""

    def __init__(self, M: np.ndarray, b: np.ndarray, timestep: float) -> None:
        self.M, self.b, self.timestep = M, b, timestep

    def set_model(self, model: object) -> None:
        pass

    def mass_matrix_and_bias(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.M, self.b


class _LinearModel(_ConstantModel):
    """b = K q + D q̇ about the origin (the loop analysis's linear model)."""

    def __init__(self, lin: stability.Linearisation, timestep: float) -> None:
        super().__init__(lin.mass, np.zeros(len(lin.mass)), timestep)
        self.lin = lin

    def mass_matrix_and_bias(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.lin.mass, self.lin.stiffness @ q + self.lin.damping @ qd


def _observer(n: int, lag: float, gain: float, period: float) -> PredictorObserver:
    model = stability.analysis_model(taskfile.load(ALPHA / "line_ideal.toml").env.arm_model())
    gains = SampledGains((0.5,) * n, (10.0,) * n, (0.0,) * n)
    drive = DriveModel(lag=lag, gain=gain, limit=100.0, period=period)
    obs = PredictorObserver(model, gains, drive, prediction="frozen")
    obs.reset(np.zeros(n))
    return obs


@pytest.mark.parametrize("lag", [0.02, 0.0])
def test_the_frozen_step_is_exact_where_m_and_b_are_constant(lag: float) -> None:
    """Against the matrix exponential of q̈ = M⁻¹(τ_a + d − b), τ̇_a = (kc − τ_a)/τ."""
    rng = np.random.default_rng(3)
    n, T, k = 4, 0.01, 1.3
    A = rng.normal(size=(n, n))
    M = A @ A.T + n * np.eye(n)
    b = rng.normal(size=n)
    obs = _observer(n, lag, k, T)
    obs.use_integrator(_ConstantModel(M, b, T / obs.substeps))
    d = rng.normal(size=n)
    obs.shift_disturbance(d)
    q0, qd0, tau0, c = (rng.normal(size=n) for _ in range(4))
    q1, qd1, tau1 = obs.frozen_step((q0, qd0, tau0), c)
    # the exact solution: state (q, q̇, τ_a, 1), linear and time-invariant
    minv = np.linalg.inv(M)
    z, eye = np.zeros((n, n)), np.eye(n)
    const = minv @ (d - b)
    if lag > 0.0:
        F = np.block(
            [
                [z, eye, z, np.zeros((n, 1))],
                [z, z, minv, const[:, None]],
                [z, z, -eye / lag, (k * c / lag)[:, None]],
                [np.zeros((1, 3 * n + 1))],
            ]
        )
        x = scipy.linalg.expm(F * T) @ np.concatenate([q0, qd0, tau0, [1.0]])
        exact = x[:n], x[n : 2 * n], x[2 * n : 3 * n]
    else:
        acc = minv @ (k * c) + const
        exact = q0 + T * qd0 + 0.5 * T * T * acc, qd0 + T * acc, k * c
    for got, want in zip((q1, qd1, tau1), exact, strict=True):
        assert np.allclose(got, want, rtol=1e-12, atol=1e-13)


def test_the_loop_analysis_models_the_frozen_step_as_the_code_runs_it() -> None:
    """frozen_model's (A, B_c, B_d) is PredictorObserver.frozen_step on b = Kq + Dq̇."""
    rng = np.random.default_rng(5)
    arm = taskfile.load(ALPHA / "line_ideal.toml").env.arm_model()
    lin = stability.linearise(None, arm=arm)
    lin = dataclasses.replace(lin, damping=lin.damping + 0.01 * np.eye(4))  # D ≠ 0 too
    n, T, k, lag = 4, 0.01, 1.0, 0.02
    A, B_c, B_d = stability.frozen_model(lin, lag, k, T)
    obs = _observer(n, lag, k, T)
    obs.use_integrator(_LinearModel(lin, T / obs.substeps))
    for _ in range(3):
        d = rng.normal(size=n)
        obs.shift_disturbance(d - obs.disturbance)
        x, c = rng.normal(size=3 * n), rng.normal(size=n)
        got = np.concatenate(obs.frozen_step((x[:n], x[n : 2 * n], x[2 * n :]), c))
        assert np.allclose(got, A @ x + B_c @ c + B_d @ d, rtol=1e-12, atol=1e-12)


def test_without_stiffness_and_damping_the_frozen_map_is_the_exact_one() -> None:
    arm = taskfile.load(ALPHA / "line_ideal.toml").env.arm_model()
    lin = stability.linearise(None, arm=arm)
    free = dataclasses.replace(lin, stiffness=0 * lin.stiffness, damping=0 * lin.damping)
    for lag in (0.02, 0.0):
        exact = stability.lagged_model(free, lag, 1.3, 0.01)
        frozen = stability.frozen_model(free, lag, 1.3, 0.01)
        for a, b in zip(exact, frozen, strict=True):
            assert np.allclose(a, b, rtol=1e-10, atol=1e-12 * np.abs(a).max())


@pytest.mark.parametrize("name", ["line_ideal", "line_disturbed", "circle_ideal"])
def test_the_alpha_loop_with_the_frozen_prediction_is_stable_with_margins(name: str) -> None:
    """At the path's start, middle and end, plant inertia ±10 %: ρ < 1, margins kept."""
    exp = _experiment(name, duration=10.0, prediction="frozen")
    design = stability.design_gains(exp)
    assert design.radius < 0.95
    assert min(m.gain_margin for m in design.margins) > 1.5
    assert min(m.phase_margin_deg for m in design.margins) > 20.0
    assert min(m.delay_margin for m in design.margins) > 0.015
