"""The closed loop's per-period work stays lean (issue 17: episode ≤ 2× its bare plant).

The figures themselves are bench/bench_closed_loop.py's; these tests hold the fixes
that got there: what must not run per period or per sample, counted, not timed.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np
import pytest
from mujoco import rollout

from hydroarm import controllers, episode, experiment, kinematics, plant, taskfile, trajectories
from hydroarm.kinematics import WorkspaceError
from hydroarm.params import ArmParams, Payload, Water

TASK = Path(__file__).resolve().parents[1] / "tasks" / "line_ideal.toml"


def _count_compiles(monkeypatch: pytest.MonkeyPatch, name: str) -> list:
    """Calls of ``hydroarm.plant.<name>`` from now on, each as its ``mode`` keyword."""
    compiles = []
    real = getattr(plant, name)

    def counted(*args: object, **kwargs: object) -> mujoco.MjModel:
        compiles.append(kwargs.get("mode"))
        return real(*args, **kwargs)

    monkeypatch.setattr(plant, name, counted)
    return compiles


def test_validate_checks_a_clear_path_in_one_batch(monkeypatch: pytest.MonkeyPatch) -> None:
    # every episode build validates its path: 401 single-point inverse kinematics
    # calls were a tenth of the episode's Python time
    calls = []
    single = kinematics.inverse
    monkeypatch.setattr(kinematics, "inverse", lambda *a, **k: calls.append(1) or single(*a, **k))
    trajectories.validate(ArmParams.paper(), trajectories.Line.paper())
    assert calls == []


def test_validate_still_names_the_first_point_out_of_reach() -> None:
    # the batch only decides "all clear"; a failure is found and named point by point
    far = trajectories.Line((0.2, 0.6, 0.5), (0.9, 0.9, 0.5), 10.0)
    with pytest.raises(WorkspaceError, match=r"at t = \d") as info:
        trajectories.validate(ArmParams.paper(), far)
    with pytest.raises(WorkspaceError) as again:
        trajectories.validate(ArmParams.paper(), far, samples=401)
    assert str(info.value) == str(again.value)


def test_recording_keeps_the_rows_mujocos_rollout_computes() -> None:
    # the recording plant steps in chunks of record_every with mj_step; its rows must be
    # what mujoco.rollout (an independent stepping loop that keeps every state and the
    # sensors computed at its start) gives for the same steps, and the data must be
    # at the state reached with its derived quantities current
    from hydroarm.suite import build_environment

    exp = taskfile.load(TASK)
    env, task = build_environment(exp.env)
    physics = env.physics
    m, d = physics.model.ptr, physics.data.ptr
    d.qpos[:] = task.q0
    d.ctrl[:] = [0.3, -0.2, 0.1]
    mujoco.mj_forward(m, d)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state0, spec)
    nstep, every = 100, 10
    control = np.tile(d.ctrl, (nstep, 1))
    states, sensors = rollout.rollout(m, mujoco.MjData(m), state0, control)
    states, sensors = states[0], sensors[0]
    physics.start_recording(every)
    physics.step(nstep)
    rows = physics.records()
    width = 1 + m.nq + m.nv
    assert rows.shape == (nstep // every, width + m.nsensordata)
    expected_state = np.vstack([state0[None, :width], states[every - 1 : -1 : every, :width]])
    np.testing.assert_array_equal(rows[:, :width], expected_state)
    np.testing.assert_array_equal(rows[:, width:], sensors[::every])
    np.testing.assert_array_equal(d.qpos, states[-1, 1 : 1 + m.nq])
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tool")
    tool = d.site_xpos[site].copy()
    mujoco.mj_forward(m, d)
    np.testing.assert_array_equal(tool, d.site_xpos[site])


def test_scalar_math_is_numpys_bit_for_bit() -> None:
    # kinematics' per-period functions use math on floats, numpy's arrays elsewhere:
    # both must round alike (np.hypot does not match math.hypot, and stays numpy)
    import math

    x = np.random.default_rng(5).uniform(-7.0, 7.0, 20000)
    y = np.roll(x, 1)
    for fn, ref in ((math.sin, np.sin), (math.cos, np.cos), (math.sqrt, np.sqrt)):
        v = np.abs(x) if fn is math.sqrt else x
        assert np.array_equal(np.array([fn(a) for a in v.tolist()]), ref(v)), fn
    atan2 = np.array([math.atan2(a, b) for a, b in zip(x.tolist(), y.tolist(), strict=True)])
    assert np.array_equal(atan2, np.arctan2(x, y))


def test_a_second_build_reuses_the_generated_textures_and_compiles_the_same_model() -> None:
    # the water's builtin skybox took MuJoCo longer to generate than the plant to compile
    arm, water = ArmParams.paper(), Water()
    plant._TEXTURES.clear()
    first = plant.build_model(arm, water, mode="paper")
    spec = plant.build_spec(arm, water, mode="paper")
    assert plant.reuse_builtin_textures(spec) == {}  # every one known now
    assert all(t.builtin == mujoco.mjtBuiltin.mjBUILTIN_NONE for t in spec.textures)
    second = plant.build_model(arm, water, mode="paper")
    arrays = [n for n in dir(first) if isinstance(getattr(first, n, None), np.ndarray)]
    assert "tex_data" in arrays
    for name in arrays:
        assert np.array_equal(getattr(first, name), getattr(second, name)), name


def test_with_payload_is_a_new_model_with_that_payload_bit_for_bit() -> None:
    # payload adaptation swaps the controller's model ~65 times an episode
    from hydroarm.dynamics import AnalyticModel
    from hydroarm.params import Payload

    arm = ArmParams.paper()
    base = AnalyticModel(arm, Water())
    for payload in (Payload(3.7, radius=0.05), None):
        fresh = AnalyticModel(dataclasses.replace(arm, payload=payload), Water())
        swapped = base.with_payload(payload)
        assert swapped.arm == fresh.arm
        q, qd, qdd = np.array([0.3, 0.4, -0.9]), np.array([0.2, -0.1, 0.5]), np.ones(3)
        for a, b in zip(
            fresh.mass_matrix_and_bias(q, qd), swapped.mass_matrix_and_bias(q, qd), strict=True
        ):
            assert np.array_equal(a, b)
        assert np.array_equal(
            fresh.inverse_dynamics(q, qd, qdd), swapped.inverse_dynamics(q, qd, qdd)
        )
    assert base.arm.payload is None  # the original is untouched


def test_payload_adaptation_builds_no_model_per_update(monkeypatch: pytest.MonkeyPatch) -> None:
    from hydroarm import dynamics

    exp = taskfile.load(TASK)
    policy = experiment.make_policy(exp, controllers.MRC)
    built = []
    real_init = dynamics.AnalyticModel.__init__
    monkeypatch.setattr(
        dynamics.AnalyticModel,
        "__init__",
        lambda s, *a, **k: built.append(1) or real_init(s, *a, **k),
    )
    ep, _ = episode.run_episode(dataclasses.replace(exp.env, duration=1.0), policy)
    assert np.any(ep.control_time) and built == []


def test_controllers_share_one_compile_of_their_model_but_not_the_model(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # every episode builds its controller: its MuJoCo model is compiled once per
    # parameters and copied, and each controller changes only its own copy
    exp = taskfile.load(TASK)
    first = experiment.make_policy(exp, controllers.MRC)

    def refused(*args: object, **kwargs: object) -> None:
        raise AssertionError("the controller's model compiled again")

    monkeypatch.setattr(plant, "build_model", refused)
    second = experiment.make_policy(exp, controllers.MRC)
    monkeypatch.undo()
    integrator = first.observer._model  # type: ignore[union-attr]
    a, b = integrator._mj[0], second.observer._model._mj[0]  # type: ignore[union-attr]
    assert a is not b
    body = integrator._payload_body
    before = float(b.body_mass[body])
    a.body_mass[body] = before + 7.0
    assert b.body_mass[body] == before
    a.body_mass[body] = before
    # the copy is the compiled model: equal, array for array, to a fresh compile
    model = integrator.model
    arm = model.arm
    if arm.payload is None:  # the controller's model always has the payload body
        arm = dataclasses.replace(arm, payload=Payload(1.0))
    fresh = plant.build_model(
        arm,
        model.water,
        mode="paper",
        timestep=integrator.timestep,
        integrator="RK4",
        gravity=model.gravity,
    )
    fresh.body_mass[body], fresh.body_inertia[body] = a.body_mass[body], a.body_inertia[body]
    for name in dir(fresh):
        value = getattr(fresh, name)
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(getattr(b, name), value, err_msg=name)


def test_episodes_share_one_compile_of_their_plant_keyed_by_everything_it_depends_on(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from hydroarm.suite import build_environment

    exp = taskfile.load(TASK)
    first, _ = build_environment(exp.env)
    compiles = _count_compiles(monkeypatch, "build_model")
    second, _ = build_environment(exp.env)
    assert compiles == []
    a, b = first.physics.model.ptr, second.physics.model.ptr
    assert a is not b
    b.opt.wind[:] = (0.5, 0.0, 0.0)  # a task changes its model: only its own
    assert not a.opt.wind.any()
    # what the plant depends on is in the key: another actuator, timestep or water compiles
    slower = dataclasses.replace(exp.env.actuator, time_constant=0.3)
    build_environment(dataclasses.replace(exp.env, actuator=slower))
    assert len(compiles) == 1
    third, _ = build_environment(dataclasses.replace(exp.env, actuator=slower))
    assert len(compiles) == 1
    assert third.physics.model.actuator_dynprm[0, 0] == pytest.approx(0.3)
    # and edits the caller adds (path markers) always compile
    build_environment(exp.env, extra_spec_edits=(lambda spec: None,))
    assert len(compiles) == 2


def test_any_arms_per_period_work_reuses_its_data_and_elements_with_the_same_results() -> None:
    # the payload estimate runs the tool's Jacobian and its derivative every period, and
    # changes the controller's model's payload: one MjData per model is reused, and the
    # new model takes its unit arm's hydrodynamic elements (a payload's mass changes none)
    from hydroarm import arms
    from hydroarm.arms import dynamics as arm_dynamics
    from hydroarm.arms import kinematics as arm_kinematics

    alpha, six = arms.load("alpha5"), arms.load("generic6")
    rng = np.random.default_rng(3)

    def fresh(arm: arms.ArmModel, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, ...]:
        m, d = arm.model, mujoco.MjData(arm.model)
        d.qpos[:], d.qvel[:] = q, qd
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
        jacp, jdp = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jacp, None, arm.tool_site_id)
        site = d.site_xpos[arm.tool_site_id]
        mujoco.mj_jacDot(m, d, jdp, None, site, int(m.site_bodyid[arm.tool_site_id]))
        return site.copy(), jacp, jdp

    for arm in (alpha, six, alpha, six):  # interleaved: each model's data its own
        q, qd = rng.uniform(-1, 1, arm.n), rng.uniform(-1, 1, arm.n)
        jdot = arm_kinematics.jacobian_dot(arm, q, qd)  # leaves a velocity in the data
        got = (arm_kinematics.forward(arm, q), arm_kinematics.jacobian(arm, q), jdot)
        for a, b in zip(got, fresh(arm, q, qd), strict=True):
            np.testing.assert_array_equal(a, b)
    model = arm_dynamics.ArmDynamics(alpha, Water()).with_payload(0.7)
    # the payload is known before the model is built (on first use), and the same after
    before = model.payload
    rebuilt = arm_dynamics.ArmDynamics(model.arm, Water())
    assert before == model.payload == rebuilt.payload and before.mass == 0.7
    q, qd, qdd = rng.uniform(-1, 1, (3, alpha.n))
    np.testing.assert_array_equal(
        model.inverse_dynamics(q, qd, qdd), rebuilt.inverse_dynamics(q, qd, qdd)
    )
    np.testing.assert_array_equal(model.mass_matrix(q), rebuilt.mass_matrix(q))


def test_any_arms_reference_is_its_quintic_spline_with_the_derivatives() -> None:
    # ArmReference.sample evaluates the spline's pieces in one product instead of three
    # scipy BSpline calls; it must be the spline, q̇_d and q̈_d its derivatives, at the
    # knots, between them and at the ends (an independent evaluation: scipy's BSpline)
    from hydroarm import arms

    arm = arms.load("alpha5")
    traj = trajectories.Line((0.20, -0.10, 0.68), (0.24, 0.10, 0.60), 10.0)
    ref = trajectories.JointReference(arm, traj)
    spline = ref._spline  # noqa: SLF001 - the test's independent reference
    d1, d2 = spline.derivative(1), spline.derivative(2)
    inner = np.linspace(0.0, traj.duration, 997)[1:-1]
    for t in [*ref.times[1:-1], *inner, 1e-9, traj.duration - 1e-9]:
        q, qd, qdd = ref.sample(float(t))
        assert q.shape == qd.shape == qdd.shape == (arm.n,)
        np.testing.assert_allclose(q, spline(t), rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(qd, d1(t), rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(qdd, d2(t), rtol=1e-11, atol=1e-12)
    # outside the path it holds its ends at rest, as before
    q, qd, qdd = ref.sample(traj.duration + 1.0)
    np.testing.assert_array_equal(q, ref.knots[-1])
    assert not qd.any() and not qdd.any()


# --- issue 17, second round (speed): the Alpha-class arm's 100 Hz period -------------


def test_drive_lag_over_substeps_on_floats_is_numpys_arithmetic() -> None:
    # DriveModel.advance_steps runs twice per period over every substep of the
    # observer's model on Python floats: the same roundings as numpy's loop on arrays
    from hydroarm.drive import DriveModel

    rng = np.random.default_rng(17)
    for lag, steps in ((0.02, 5), (0.3, 1), (1e-4, 7), (0.0, 5)):
        drive = DriveModel(lag=lag, gain=0.87, limit=10.0, period=0.01)
        for _ in range(200):
            tau_a, command = rng.normal(0.0, 5.0, (2, 4))
            dt = 0.01 / steps
            target, means, tau = drive.gain * command, [], tau_a
            for _ in range(steps):  # the straightforward loop on arrays
                if lag == 0.0:
                    means.append(target)
                    tau = target
                    continue
                decay = np.exp(-dt / lag)
                gap = tau - target
                means.append(target + gap * (lag / dt) * (1.0 - decay))
                tau = target + gap * decay
            got_means, got_end = drive.advance_steps(tau_a, command, dt, steps)
            assert got_means.shape == (steps, 4)
            assert np.array_equal(got_means, np.array(means))
            assert np.array_equal(got_end, tau)
            mean, end = drive.advance(tau_a, command, dt)
            assert np.array_equal(mean, got_means[0]) or steps > 1


def test_clip_and_all_finite_are_numpys() -> None:
    from hydroarm._checks import all_finite, clip

    rng = np.random.default_rng(4)
    x = rng.normal(0.0, 3.0, (3000, 4))
    x[::7, 1], x[::11, 2], x[::13, 0], x[::17, 3] = np.nan, 0.0, -0.0, np.inf
    lo, hi = -rng.uniform(0.1, 2.0, 4), rng.uniform(0.1, 2.0, 4)
    for a, b in ((lo, hi), (hi, lo), (lo, lo), (-1.0, 1.0), (-np.inf, np.inf)):
        for row in x:
            expected = np.clip(row, a, b)
            got = clip(row, a, b)
            same = np.isnan(expected) == np.isnan(got)
            assert same.all()
            assert np.array_equal(np.signbit(got), np.signbit(expected)) or np.isnan(got).any()
            assert np.array_equal(np.nan_to_num(got), np.nan_to_num(expected))
    big = rng.normal(size=100)
    for arrays in ((x[0], x[1]), (x[1],), (x[3], big), (big, x[7]), (x[2], x[4], x[5])):
        assert all_finite(*arrays) == bool(np.isfinite(np.concatenate(arrays)).all())
    assert all_finite()


def test_law_ahead_gain_is_the_diagonal_product() -> None:
    # the look-ahead's G = −M diag(v) M⁻¹ k, with the diagonal product as a column
    # scaling: the same numbers as the matrix product
    rng = np.random.default_rng(8)
    for n in (3, 4, 6):
        for _ in range(300):
            a = rng.normal(size=(n, n))
            M = a @ a.T + n * np.eye(n)
            v, k = rng.uniform(1e-4, 50.0, n), rng.uniform(0.5, 1.0)
            straightforward = -M @ np.diag(v) @ np.linalg.inv(M) * k
            assert np.array_equal((-M * v) @ np.linalg.inv(M) * k, straightforward)


def test_jacobian_and_its_derivative_from_one_pass_are_the_two_calls() -> None:
    # the payload regressor takes both from one kinematics pass of any arm
    from hydroarm import arms
    from hydroarm.adaptation import payload_regressor
    from hydroarm.arms import kinematics as arm_kinematics

    rng = np.random.default_rng(6)
    for arm in (arms.load("alpha5"), arms.load("generic6"), arms.load("alpha5")):
        for _ in range(20):
            q, qd, qdd = rng.uniform(-1, 1, (3, arm.n))
            J, Jd = arm_kinematics.jacobian_and_dot(arm, q, qd)
            np.testing.assert_array_equal(J, arm_kinematics.jacobian(arm, q))
            np.testing.assert_array_equal(Jd, arm_kinematics.jacobian_dot(arm, q, qd))
            accel = J @ qdd + Jd @ qd
            accel[2] += 9.81
            np.testing.assert_array_equal(
                payload_regressor(arm, q, qd, qdd, gravity=9.81), J.T @ accel
            )


def test_the_observers_model_steps_are_a_plain_mj_step_loop() -> None:
    # ModelIntegrator.steps reuses its data's array views: the states of a copy of its
    # data (the solver's warm start is history) stepped the straightforward way, and a
    # divergence still detected
    import copy

    from hydroarm._checks import NonFiniteError

    exp = taskfile.load(TASK.parent / "alpha5" / "line_ideal.toml")
    policy = experiment.make_policy(exp, controllers.MRC)
    integrator = policy.observer._model  # type: ignore[union-attr]
    m = integrator._mj[0]
    rng = np.random.default_rng(2)
    for _ in range(20):
        q, qd = rng.uniform(-1, 1, (2, m.nq))
        taus = rng.normal(0.0, 2.0, (5, m.nv))
        d = copy.copy(integrator._mj[1])
        d.qpos[:], d.qvel[:] = q, qd
        for tau in taus:
            d.qfrc_applied[:] = tau
            mujoco.mj_step(m, d)
        got_q, got_qd = integrator.steps(q, qd, taus)
        np.testing.assert_array_equal(got_q, d.qpos)
        np.testing.assert_array_equal(got_qd, d.qvel)
        e = copy.copy(integrator._mj[2])
        M, bias = integrator.mass_matrix_and_bias(q, qd)
        e.qpos[:], e.qvel[:] = q, qd
        mujoco.mj_forward(m, e)
        np.testing.assert_array_equal(M, plant.joint_inertia(m, e))
        np.testing.assert_array_equal(bias, e.qfrc_bias - e.qfrc_passive)
    with pytest.raises(NonFiniteError, match="controller's model diverged"):
        integrator.steps(np.zeros(m.nq), np.full(m.nv, 1e300), [np.zeros(m.nv)])


def test_a_step_samples_its_desired_point_once_for_reward_and_observation(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from hydroarm.suite import build_environment

    exp = taskfile.load(TASK.parent / "alpha5" / "line_ideal.toml")
    env, task = build_environment(exp.env)
    traj = task.reference.traj
    times = []
    sample, point = type(traj).sample, type(traj).point  # the line's point alone

    def counted(self: object, t: float) -> np.ndarray:
        times.append(t)
        return point(self, t)  # type: ignore[arg-type]

    monkeypatch.setattr(type(traj), "point", counted)
    monkeypatch.setattr(type(traj), "sample", lambda *a: pytest.fail("sampled in full"))
    ts = env.reset()
    steps = 30
    for _ in range(steps):
        previous = ts.observation["p_ref"]
        ts = env.step(np.zeros(exp.env.n))
        p = env.physics.tool_position()
        # the reward is −‖p_ref − p‖ with numpy's norm, the observation's p_ref the same
        assert ts.reward == -float(np.linalg.norm(sample(traj, times[-1])[0] - p))
        np.testing.assert_array_equal(ts.observation["p_ref"], sample(traj, times[-1])[0])
        assert ts.observation["p_ref"] is not previous
    assert len(times) == steps + 1 == len(set(times))


def test_the_plants_physics_is_dm_controls_with_its_named_indexing_built_on_first_use() -> None:
    # dm_control builds named indexers for every field at each new Physics (~7 ms an
    # episode); ArmPhysics makes them when first used, and is otherwise dm_control's
    from dm_control import mujoco as dm_mujoco
    from dm_control.rl.control import PhysicsError

    from hydroarm.suite import ArmPhysics, build_environment

    exp = taskfile.load(TASK)
    env, _ = build_environment(exp.env)
    ours = env.physics
    theirs = dm_mujoco.Physics.from_model(ours.model)
    assert ours._named is None  # noqa: SLF001 - nothing built yet
    # the env sets legacy_step; the rest of the difference is ours, made lazily
    ours_only = {"_addresses", "legacy_step", "_views", "_reads"}
    assert set(vars(ours)) - ours_only == set(vars(theirs))
    for name in ("_warnings", "_warnings_before", "_new_warnings"):
        assert getattr(ours, name).shape == getattr(theirs, name).shape, name
    ours.data.qpos[:] = theirs.data.qpos[:] = [0.3, -0.5, 1.1]
    named = ours.named
    assert ours.named is named  # built once
    np.testing.assert_array_equal(
        named.data.qpos[list(plant.JOINT_NAMES)], theirs.named.data.qpos[list(plant.JOINT_NAMES)]
    )
    np.testing.assert_array_equal(
        named.model.body_mass[["link1", "link2"]], theirs.named.model.body_mass[["link1", "link2"]]
    )
    # a copy and a reload start lazy again; the warnings still raise per step
    copied = ours.copy()
    assert isinstance(copied, ArmPhysics) and copied._named is None  # noqa: SLF001
    copied.data.qvel[:] = np.inf
    with pytest.raises(PhysicsError):
        copied.step()


def test_any_arms_episodes_share_one_compile_of_the_files_plant_and_controller_model(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # the Alpha-class arm compiled its plant and its controller's model (and that arm
    # with a unit payload) every episode: now once per arm object, inputs and process,
    # and copied; a perturbed plant (a new arm every episode) still compiles
    from hydroarm.arms import with_payload
    from hydroarm.suite import build_environment
    from hydroarm.suite.tracking import arm_readouts

    ideal = taskfile.load(TASK.parent / "alpha5" / "line_ideal.toml")
    first, _ = build_environment(ideal.env)
    policy = experiment.make_policy(ideal, controllers.MRC)
    real = plant.build_arm_model  # the unpatched compile, for the fresh models below
    compiles = _count_compiles(monkeypatch, "build_arm_model")
    second, _ = build_environment(ideal.env)
    again = experiment.make_policy(ideal, controllers.MRC)
    assert compiles == []
    assert first.physics.model.ptr is not second.physics.model.ptr
    integrator = again.observer._model  # type: ignore[union-attr]
    assert policy.observer._model._mj[0] is not integrator._mj[0]  # type: ignore[union-attr]
    # each is the model a fresh compile gives, array for array
    env, arm = ideal.env, ideal.env.arm_model()
    fresh_plant = real(
        arm,
        env.water(),
        mode=env.mode,
        timestep=env.timestep,
        edit_spec=(lambda spec: arm_readouts(spec, env),),
    )
    controller = integrator.model
    fresh_controller = real(
        with_payload(arm, 1.0),
        controller.water,
        mode="paper",
        timestep=integrator.timestep,
        integrator="RK4",
        gravity=controller.gravity,
        scene=False,
    )
    body = integrator._payload_body
    fresh_controller.body_mass[body] = integrator._mj[0].body_mass[body]
    fresh_controller.body_inertia[body] = integrator._mj[0].body_inertia[body]
    for fresh, copied in (
        (fresh_plant, second.physics.model.ptr),
        (fresh_controller, integrator._mj[0]),
    ):
        for name in dir(fresh):
            value = getattr(fresh, name)
            if isinstance(value, np.ndarray):
                np.testing.assert_array_equal(getattr(copied, name), value, err_msg=name)
    disturbed = taskfile.load(TASK.parent / "alpha5" / "line_disturbed.toml")
    compiles.clear()
    build_environment(disturbed.env)
    build_environment(disturbed.env)
    assert compiles == ["mujoco", "mujoco"]  # its perturbed plant, each episode


def test_the_look_ahead_is_the_straightforward_computation() -> None:
    # MRCController._law_ahead keeps the numbers of the gains and the drive once (per
    # drive and invert_lag) and its diagonal product as a scaling: the same torque as
    # the formula evaluated in full every period
    exp = taskfile.load(TASK.parent / "alpha5" / "line_ideal.toml")
    policy = experiment.make_policy(exp, controllers.MRC)
    episode.run_episode(dataclasses.replace(exp.env, duration=0.3), policy)
    pred = policy.predictor
    assert pred is not None
    rng = np.random.default_rng(9)

    def straightforward(tau_now: np.ndarray, M: np.ndarray, refs: np.ndarray) -> np.ndarray:
        q_ref, qd_ref, qdd_ref = refs
        drive, T, limit = pred.drive, policy.period, policy.torque_limit
        c0 = policy._command(tau_now)
        q1, qd1, _ = pred.predict_ahead(np.clip(c0, -limit, limit))
        M1, bias1 = pred.mass_matrix_and_bias(q1, qd1)
        q_ref1 = q_ref + T * qd_ref + 0.5 * T * T * qdd_ref
        tau0 = policy._law(M1, bias1, q1, qd1, q_ref1, qd_ref + T * qdd_ref, qdd_ref)
        s_q, s_v = pred.command_sensitivity
        v = np.diag(policy._KP * s_q + policy._KD * s_v)
        G = -M @ v @ np.linalg.inv(M) * drive.gain
        alpha = drive.alpha if policy.invert_lag else 0.0
        scale = drive.gain * (1.0 - alpha)
        rhs = tau0 - G @ c0 - alpha * pred.joint_torque
        c = np.linalg.solve(scale * np.eye(policy.n) - G, rhs)
        return scale * c + alpha * pred.joint_torque

    q_hat, qd_hat = pred.estimate
    M, _ = pred.mass_matrix_and_bias(q_hat, qd_hat)
    for invert in (True, False, True):
        policy.invert_lag = invert
        for _ in range(10):
            tau_now = rng.normal(0.0, 2.0, policy.n)
            refs = q_hat + rng.normal(0.0, 0.01, (3, policy.n))
            got = policy._law_ahead(tau_now, M, *refs)
            assert np.array_equal(got, straightforward(tau_now, M, refs))


# --- the environment's floor (bench (d)): the episode loop without a controller ------


@pytest.mark.filterwarnings("ignore:The 'warn' function is deprecated")  # dm_control's log
def test_the_recordings_warning_check_is_dm_controls(caplog: pytest.LogCaptureFixture) -> None:
    # ArmPhysics.step compares the warning counts' bytes over the steps and only on a
    # change runs dm_control's check_invalid_state: the same error and message, the same
    # log under suppress_physics_errors, and no error for warnings from before the steps
    from dm_control import mujoco as dm_mujoco
    from dm_control.rl.control import PhysicsError

    from hydroarm.suite import build_environment

    exp = taskfile.load(TASK)
    env, _ = build_environment(exp.env)
    ours = env.physics
    env.reset()
    ours.start_recording(10)
    bad = int(mujoco.mjtWarning.mjWARN_BADQACC)
    ours.data.warning.number[bad] = 2  # before the steps: not new
    ours.step(20)
    assert len(ours.records()) == 2
    theirs = dm_mujoco.Physics.from_model(ours.model)
    messages = []
    for physics in (ours, theirs):
        physics.data.qvel[:] = np.inf
        with pytest.raises(PhysicsError) as info:
            physics.step(20)
        messages.append(str(info.value))
    assert messages[0] == messages[1] and "mjWARN_BADQVEL" in messages[0]
    np.testing.assert_array_equal(ours.data.warning.number, theirs.data.warning.number)
    ours.data.warning.number[:] = 0  # (a count already at 1 would not rise: not new)
    ours.data.qvel[:] = np.inf
    with caplog.at_level("WARNING"), ours.suppress_physics_errors():
        ours.step(20)  # logged instead
    assert any("mjWARN_BADQVEL" in r.getMessage() for r in caplog.records)


def test_the_arms_readouts_on_views_made_once_are_dm_controls_named_reads() -> None:
    # joint angles, velocities and the tool's position come from views of the data made
    # once (slices for consecutive joints): the named indexing's values, new arrays each
    # call, current after the data changes, and right for joints out of order
    from hydroarm.suite import build_environment

    for path in (TASK, TASK.parent / "alpha5" / "line_ideal.toml"):
        exp = taskfile.load(path)
        env, _ = build_environment(exp.env)
        physics = env.physics
        env.reset()
        joints, site = list(physics.joint_names), physics.tool_site
        rng = np.random.default_rng(11)
        for _ in range(3):
            physics.data.qpos[:] = rng.uniform(-1, 1, physics.model.nq)
            physics.data.qvel[:] = rng.uniform(-1, 1, physics.model.nv)
            physics.forward()
            named = physics.named.data
            q, qd, p = physics.joint_angles(), physics.joint_velocities(), physics.tool_position()
            np.testing.assert_array_equal(q, named.qpos[joints])
            np.testing.assert_array_equal(qd, named.qvel[joints])
            np.testing.assert_array_equal(p, named.site_xpos[site])
            assert q.base is None and qd.base is None and p.base is None  # the caller's
        reverse = tuple(reversed(physics.joint_names))
        physics.for_arm(reverse, site, reverse)
        np.testing.assert_array_equal(physics.joint_angles(), named.qpos[list(reverse)])
        np.testing.assert_array_equal(physics.joint_velocities(), named.qvel[list(reverse)])


def test_the_loops_plant_watch_is_state_row_and_check_plant() -> None:
    # run_periods keeps the period's start and checks the plant on views made once
    # after the reset: state_row's row, and check_plant's divergences with its messages
    from hydroarm.suite import build_environment

    exp = taskfile.load(TASK.parent / "alpha5" / "line_ideal.toml")
    env, _ = build_environment(exp.env)
    physics = env.physics
    env.reset()
    watch = episode._PlantWatch(physics)  # noqa: SLF001 - the loop's own helper
    for _ in range(3):
        env.step(np.full(exp.env.n, 0.5))
        row = watch.keep_row()
        assert np.array_equal(row, episode.state_row(physics))
        watch.check()
    assert watch.keep_row() is row  # one buffer (run_periods copies it on a failure)
    data = physics.data.ptr
    for field, value in (("qpos", np.nan), ("qvel", np.inf), ("qvel", -np.inf)):
        saved = getattr(data, field).copy()
        getattr(data, field)[1] = value
        causes = []
        for check in (watch.check, lambda: episode.check_plant(physics)):
            with pytest.raises(episode.Divergence) as info:
                check()
            causes.append((info.value.time, info.value.cause))
        assert causes[0] == causes[1] and "non-finite" in causes[0][1]
        getattr(data, field)[:] = saved
    data.warning.number[int(mujoco.mjtWarning.mjWARN_CONTACTFULL)] = 1
    with pytest.raises(episode.Divergence, match="MuJoCo warned: mjWARN_CONTACTFULL"):
        watch.check()


def test_checked_estimate_takes_and_refuses_what_it_did() -> None:
    # the estimate is unpacked, then converted (no generator): the same arrays, and the
    # same values refused
    class Estimating:
        def __init__(self, value: object) -> None:
            self.estimate = value

    q, qd = np.arange(3.0), np.ones(3)
    q_hat, qd_hat = controllers.checked_estimate(Estimating((q, qd)), 3)
    assert np.array_equal(q_hat, q) and np.array_equal(qd_hat, qd)
    rows = controllers.checked_estimate(Estimating(np.stack([q, qd])), 3)  # two rows
    assert np.array_equal(rows[0], q) and np.array_equal(rows[1], qd)
    ints = controllers.checked_estimate(Estimating(([1, 2, 3], [0, 0, 0])), 3)
    assert ints[0].dtype == ints[1].dtype == np.float64
    for bad in (None, (q,), (q, qd, q), (q, np.ones(4)), ("a", "b"), (q, None), 3.0):
        with pytest.raises(controllers.ControllerOutputError, match="estimate is"):
            controllers.checked_estimate(Estimating(bad), 3)


def test_a_trajectorys_point_is_its_samples_first_bit_for_bit() -> None:
    # the reward and the observation's p_ref take the line's and the circle's point
    # alone (no derivatives): sample's first, to the bit, before, along and after
    paths = (
        trajectories.Line.paper(),
        trajectories.Line((0.20, -0.10, 0.68), (0.24, 0.10, 0.60), 10.0),
        trajectories.Circle.paper(),
        trajectories.Circle((0.1, 0.2, 0.3), 0.05, (0.0, 0.0, 1.0), 7.0, revolutions=2.5),
    )
    for traj in paths:
        ends = [0.0, traj.duration, float(np.nextafter(traj.duration, 0.0))]
        for t in [*np.linspace(-1.0, traj.duration + 1.0, 4001).tolist(), *ends]:
            assert traj.point(t).tobytes() == traj.sample(t)[0].tobytes(), (traj, t)


def test_the_drivers_saturation_flags_are_the_three_comparisons() -> None:
    # ActuatorDriver.command flags a joint where its clipped command differs from it
    # (one comparison) when every range is ordered: numpy's (motor < lo) | (motor > hi)
    from hydroarm.actuators import ActuatorDriver, ActuatorParams

    params = ActuatorParams(time_constant=0.0, control_period=0.01)
    ranges = np.array([[-5.0, 5.0], [-2.0, 3.0], [0.0, 0.0], [-np.inf, np.inf]])
    driver = ActuatorDriver(params, ranges=ranges)
    lo, hi = ranges.T
    rng = np.random.default_rng(13)
    edges = [e * params.gear_ratio for e in (-5.0, 5.0, -2.0, 3.0, 0.0, -0.0)] + [1e308, -1e308]
    for tau in [*rng.normal(0.0, 600.0, (200, 4)), *(np.full(4, e) for e in edges)]:
        motor = driver.command(tau)
        expected = tau / params.gear_ratio
        np.testing.assert_array_equal(driver.saturated, (expected < lo) | (expected > hi))
        np.testing.assert_array_equal(motor, np.clip(expected, lo, hi))
    # a range out of order keeps the three comparisons (0 is below lo = 1: flagged)
    flipped = ActuatorDriver(params, ranges=np.array([[1.0, 0.0]]))
    flipped.command(np.zeros(1))
    assert flipped.saturated.tolist() == [True]
