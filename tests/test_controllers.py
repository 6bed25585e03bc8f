"""MRC and PID controllers on the analytic model in ideal conditions."""

from __future__ import annotations

import numpy as np
import pytest

from hydroarm import kinematics
from hydroarm.controllers import MRCController, MRCGains, PIDController, PIDGains
from hydroarm.dynamics import AnalyticModel
from hydroarm.observer import ObserverGains, PDObserver
from hydroarm.params import ArmParams, LinkParams, ParameterError, Water
from hydroarm.sensors import JointSensor, SensorParams
from hydroarm.trajectories import PAPER_INITIAL_ERROR, JointReference, Line, initial_joints

ARM = ArmParams.paper()
MODEL = AnalyticModel(ARM, Water())
LINE = Line.paper()
REF = JointReference(ARM, LINE)
LIMIT = 475.0  # η·N·saturation = 0.95·100·5 N·m


def episode(ctrl, model, *, q0, period, seconds, plant_substeps=4, sensor=None):
    """Closed loop on the analytic model (RK4, torque held over the period)."""
    q, qd = np.array(q0, float), np.zeros(3)
    log = {"t": [], "e": [], "p": [], "obs": [], "tau": []}
    if sensor is not None:
        sensor.reset(q)
    for k in range(int(round(seconds / period)) + 1):
        t = k * period
        q_ref, qd_ref, qdd_ref = REF.sample(t)
        meas = q if sensor is None else sensor.measure(q)
        obs = {"time": t, "joint_pos": meas, "q_ref": q_ref, "qd_ref": qd_ref, "qdd_ref": qdd_ref}
        if k == 0:
            ctrl.reset(obs)
        tau = ctrl(obs)
        log["t"].append(t)
        log["e"].append(q_ref - q)
        log["p"].append(np.linalg.norm(LINE.sample(t)[0] - kinematics.forward(ARM, q)))
        log["obs"].append(q - ctrl.estimate[0])
        log["tau"].append(tau)
        for _ in range(plant_substeps):
            q, qd = model.step_rk4(q, qd, tau, period / plant_substeps)
    return {k: np.array(v) for k, v in log.items()}


def test_paper_gains_table_2() -> None:
    # as typeset in the article (doi 10.1155/2011/397092, Table 2; docs/errata.md)
    assert MRCGains.paper() == MRCGains(K_P=(5, 10, 12), K_D=(3, 5, 8))
    pid = PIDGains.paper()
    assert pid.K_P == (60, 80, 75) and pid.K_D == (35, 40, 50) and pid.K_I == (1, 1.5, 2)
    assert ObserverGains.paper() == ObserverGains(L=(10, 16, 18), L_D=(8, 10, 11))


def test_mrc_tracks_the_paper_line_from_the_paper_initial_error() -> None:
    q0 = initial_joints(ARM, LINE, PAPER_INITIAL_ERROR)
    mrc = MRCController(MODEL, MRCGains.paper(), ObserverGains.paper(), torque_limit=LIMIT)
    log = episode(mrc, MODEL, q0=q0, period=0.1, seconds=12.0)
    assert log["p"][0] == pytest.approx(np.linalg.norm(PAPER_INITIAL_ERROR))
    # the task error shrinks to millimetres by the end of the line
    assert log["p"][log["t"] >= 10.0].max() < 0.005
    assert np.abs(log["e"][log["t"] >= 8.0]).max() < 0.02
    # exact model, exact samples: the observer stays on the plant
    assert np.abs(log["obs"]).max() < 1e-4
    assert np.abs(log["tau"]).max() < LIMIT


def test_mrc_started_on_the_reference_stays_on_it() -> None:
    q0 = REF.sample(0.0)[0]
    mrc = MRCController(MODEL, MRCGains.paper(), ObserverGains.paper(), torque_limit=LIMIT)
    log = episode(mrc, MODEL, q0=q0, period=0.1, seconds=10.0)
    # computed torque with the model's feed-forward: only the sample-and-hold error
    assert np.abs(log["e"]).max() < 2e-3
    assert log["p"].max() < 1e-3


def neutral_arm() -> ArmParams:
    """The paper's arm with each link's volume set to float it (g(q) = 0)."""
    links = tuple(
        LinkParams(lk.name, lk.length, lk.radius, lk.mass, volume=lk.mass / 1025.0)
        for lk in ARM.links
    )
    return ArmParams(d1=ARM.d1, links=links)


def test_pid_tracks_in_ideal_conditions_at_a_fast_rate() -> None:
    """At 20 ms: Table 2's K_D needs T < 2/λ_max(M⁻¹K_D) ≈ 30 ms (next test)."""
    q0 = initial_joints(ARM, LINE, PAPER_INITIAL_ERROR)
    neutral = AnalyticModel(neutral_arm(), Water())
    assert np.abs(neutral.restoring(q0)).max() < 1e-9
    pid = PIDController(
        PIDGains.paper(),
        ObserverGains.paper(),
        neutral,
        torque_limit=LIMIT,
        period=0.02,
        substeps=1,
    )
    log = episode(pid, neutral, q0=q0, period=0.02, seconds=10.0, plant_substeps=1)
    assert log["p"][0] > 0.4
    assert log["p"][log["t"] >= 5.0].max() < 0.03
    assert np.abs(log["e"][log["t"] >= 8.0]).max() < 0.05
    # in the paper's water the arm is heavy and the PID (no gravity model) lags behind by
    # g/K_P until the slow integral catches up (Table 2's K_I = diag(1, 1.5, 2): measured
    # 0.079 m after 5 s)
    pid = PIDController(
        PIDGains.paper(), ObserverGains.paper(), MODEL, torque_limit=LIMIT, period=0.02, substeps=1
    )
    log = episode(pid, MODEL, q0=q0, period=0.02, seconds=10.0, plant_substeps=1)
    assert log["p"][log["t"] >= 5.0].max() < 0.09
    assert log["p"][-1] < log["p"][0] / 5


def test_pid_table_2_gains_are_unstable_when_sampled_at_100_ms() -> None:
    """Sampled-data finding: τ = −K_D q̇ held for T gives q̇⁺ ≈ (I − T M⁻¹K_D) q̇."""
    q0 = REF.sample(0.0)[0]
    Minv = np.linalg.inv(MODEL.mass_matrix(q0))
    rho = np.abs(np.linalg.eigvals(np.eye(3) - 0.1 * Minv @ np.diag(PIDGains.paper().K_D)))
    assert rho.max() > 2.0  # joint 3 (M₃₃ ≈ 1.6 kg·m², K_D = 50): far outside the unit circle
    pid = PIDController(PIDGains.paper(), ObserverGains.paper(), MODEL, torque_limit=LIMIT)
    log = episode(pid, MODEL, q0=q0, period=0.1, seconds=3.0, plant_substeps=2)
    assert np.abs(log["tau"][:, 2]).max() == LIMIT  # it bangs between the limits


def test_output_clipped_and_observer_fed_the_clipped_torque() -> None:
    q0 = initial_joints(ARM, LINE, PAPER_INITIAL_ERROR)
    mrc = MRCController(MODEL, MRCGains.paper(), ObserverGains.paper(), torque_limit=[5, 8, 3])
    twin = PDObserver(MODEL, ObserverGains.paper(), period=0.1, substeps=5)
    q_ref, qd_ref, qdd_ref = REF.sample(0.0)
    obs = {"time": 0.0, "joint_pos": q0, "q_ref": q_ref, "qd_ref": qd_ref, "qdd_ref": qdd_ref}
    mrc.reset(obs)
    twin.reset(q0)
    tau = mrc(obs)
    assert np.all(np.abs(tau) <= [5, 8, 3]) and mrc.saturated.any()
    twin.correct(q0)
    twin.predict(tau)
    np.testing.assert_array_equal(mrc.observer.estimate[0], twin.estimate[0])


def test_same_seed_same_closed_loop() -> None:
    q0 = REF.sample(0.0)[0]

    def once(seed: int) -> np.ndarray:
        ctrl = MRCController(MODEL, MRCGains.paper(), ObserverGains.paper(), torque_limit=LIMIT)
        sensor = JointSensor(SensorParams(), np.random.default_rng(seed))
        return episode(ctrl, MODEL, q0=q0, period=0.1, seconds=2.0, plant_substeps=2,
                       sensor=sensor)["tau"]  # fmt: skip

    np.testing.assert_array_equal(once(3), once(3))
    assert not np.array_equal(once(3), once(4))


def test_interface_errors() -> None:
    mrc = MRCController(MODEL, MRCGains.paper(), ObserverGains.paper(), torque_limit=LIMIT)
    q_ref, qd_ref, qdd_ref = REF.sample(0.0)
    obs = {"time": 0.0, "joint_pos": q_ref, "q_ref": q_ref, "qd_ref": qd_ref, "qdd_ref": qdd_ref}
    with pytest.raises(RuntimeError, match="reset"):
        mrc(obs)
    with pytest.raises(KeyError, match="qdd_ref"):
        mrc.reset({k: v for k, v in obs.items() if k != "qdd_ref"})
    mrc.reset(obs)
    mrc(obs)
    with pytest.raises(ValueError, match="every period"):
        mrc({**obs, "time": 0.25})
    with pytest.raises(ParameterError, match="torque_limit"):
        MRCController(MODEL, MRCGains.paper(), ObserverGains.paper(), torque_limit=[1, 2])
    with pytest.raises(ParameterError, match=r"unknown PIDGains key\(s\) \['kx'\]"):
        PIDGains.from_mapping({"K_P": 1, "kx": 2})
    g = PIDGains.from_mapping({"k_i": 0})
    assert g.K_I == (0.0, 0.0, 0.0) and g.K_P == PIDGains.paper().K_P
    with pytest.raises(ParameterError, match="K_P"):
        MRCGains.from_mapping({"K_P": [1, 0, 1]})
