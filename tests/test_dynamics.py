"""AnalyticModel against MuJoCo's own rigid-body dynamics, hand calculations of
added mass and of weight and buoyancy, and the plant's forward dynamics."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest
from conftest import PlantFactory, offset_arm, rel_err

from hydroarm import plant
from hydroarm._checks import StateError
from hydroarm.dynamics import AnalyticModel
from hydroarm.params import ArmParams, CylinderCoefficients, Water, current_from_angles

G = 9.81
RHO = 1025.0

ARMS = {
    "paper": ArmParams.paper(),
    "payload": ArmParams.paper(payload=10.0),
    "offset": offset_arm(),
    "offset+payload": offset_arm(payload=10.0),
}


def random_state(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    q = rng.uniform(-math.pi, math.pi, 3)
    qd = rng.uniform(-2.0, 2.0, 3)
    qdd = rng.uniform(-5.0, 5.0, 3)
    return q, qd, qdd


@pytest.mark.parametrize("name", list(ARMS))
def test_inverse_dynamics_equals_mj_inverse_rigid(
    name: str, rng: np.random.Generator, make_plant: PlantFactory
) -> None:
    arm = ARMS[name]
    model, data = make_plant(arm, Water(), mode="none")
    analytic = AnalyticModel(arm, Water.air())
    worst = 0.0
    for _ in range(50):
        q, qd, qdd = random_state(rng)
        data.qpos[:], data.qvel[:], data.qacc[:] = q, qd, qdd
        mujoco.mj_inverse(model, data)
        worst = max(worst, rel_err(analytic.inverse_dynamics(q, qd, qdd), data.qfrc_inverse))
    assert worst < 1e-9


@pytest.mark.parametrize("name", list(ARMS))
def test_mass_matrix_equals_plant_inertia(
    name: str, rng: np.random.Generator, make_plant: PlantFactory, backend: str | None
) -> None:
    arm = ARMS[name]
    wet, wet_data = make_plant(arm, Water(), mode="paper", backend=backend)
    dry, dry_data = make_plant(arm, Water(), mode="none", backend=backend)
    in_water, in_air = AnalyticModel(arm, Water()), AnalyticModel(arm, Water.air())
    for _ in range(30):
        q, qd, _ = random_state(rng)
        M = in_water.mass_matrix(q)
        assert np.array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0.0
        plant.set_state(wet, wet_data, q, qd)
        plant.set_state(dry, dry_data, q, qd)
        M_wet, M_dry = plant.joint_inertia(wet, wet_data), plant.joint_inertia(dry, dry_data)
        assert rel_err(M, M_wet) < 1e-12
        assert rel_err(in_air.mass_matrix(q), M_dry) < 1e-12
        # the added mass is there, and positive semi-definite
        added = M_wet - M_dry
        assert np.abs(added).max() > 0.1
        assert np.linalg.eigvalsh(added).min() > -1e-12


def strip_added_mass(q1: float, q2: float) -> np.ndarray:
    """Added joint inertia of the straight arm (θ₃ = 0) by strip theory, by hand.

    Every cross-section of a link, at distance s from the axis it turns about, moves
    normal to the cylinder with speed s·θ̇ and carries ρπr² ds of added mass (C_a = 1);
    the links' added inertia ρπr²L³/12 is exactly the strip integral about their
    centres. Joint 2 sees the cylinder from s = 0 to L₂ + L₃ = 0.8 m, joint 3 from 0
    to 0.4 m, and joints 2 and 3 share link 3 (s₂ = s₃ + 0.4). Joint 1 (vertical)
    decouples from 2 and 3 (motion normal to, and in, the arm's plane); its entry is
    written for θ₂ = 0, the arm lying along the radius from s = 0 to 0.9 m.
    """
    per_length = RHO * math.pi * 0.1**2
    m22 = 0.8**3 / 3
    m33 = 0.4**3 / 3
    m23 = (0.8**3 - 0.4**3) / 3 - 0.4 * (0.8**2 - 0.4**2) / 2  # ∫ s (s − 0.4) ds, s in [0.4, 0.8]
    m11 = 0.9**3 / 3 if q2 == 0.0 else np.nan
    return per_length * np.array([[m11, 0.0, 0.0], [0.0, m22, m23], [0.0, m23, m33]])


@pytest.mark.parametrize(
    "q", [(0.7, 0.0, 0.0), (-2.0, 0.0, 0.0), (0.7, 0.5, 0.0), (1.0, -1.2, 0.0)]
)
def test_added_mass_equals_strip_theory_by_hand(
    q: tuple[float, float, float], make_plant: PlantFactory, backend: str | None
) -> None:
    arm = ArmParams.paper()
    hand = strip_added_mass(q[0], q[1])
    known = ~np.isnan(hand)
    wet_model, dry_model = AnalyticModel(arm, Water()), AnalyticModel(arm, Water.air())
    analytic = wet_model.mass_matrix(q) - dry_model.mass_matrix(q)
    assert np.abs(analytic - hand)[known].max() < 1e-12
    wet, wet_data = make_plant(arm, Water(), mode="paper", backend=backend)
    dry, dry_data = make_plant(arm, Water(), mode="none", backend=backend)
    plant.set_state(wet, wet_data, np.array(q), np.zeros(3))
    plant.set_state(dry, dry_data, np.array(q), np.zeros(3))
    mujoco_added = plant.joint_inertia(wet, wet_data) - plant.joint_inertia(dry, dry_data)
    assert np.abs(mujoco_added - hand)[known].max() < 1e-12


@pytest.mark.parametrize("name", ["paper", "payload", "offset+payload"])
def test_forward_dynamics_equals_plant_qacc_with_current(
    name: str, rng: np.random.Generator, make_plant: PlantFactory, backend: str | None
) -> None:
    arm = ARMS[name]
    worst = 0.0
    for _ in range(12):
        current = current_from_angles(
            rng.uniform(0.0, 1.0),
            sideslip=rng.uniform(-math.pi, math.pi),
            attack=rng.uniform(-1.5, 1.5),
        )
        water = Water(current=current)
        model, data = make_plant(arm, water, mode="paper", backend=backend)
        analytic = AnalyticModel(arm, water)
        for _ in range(5):
            q, qd, _ = random_state(rng)
            tau = rng.uniform(-5.0, 5.0, 3)
            data.ctrl[:] = tau
            plant.set_state(model, data, q, qd)
            worst = max(worst, rel_err(analytic.forward_dynamics(q, qd, tau), data.qacc))
    assert worst < 1e-8


def test_paper_current_case_matches_plant(make_plant: PlantFactory, backend: str | None) -> None:
    """The paper's disturbed case: 0.5 m/s at 45° side slip and 45° angle of attack."""
    arm = ArmParams.paper(payload=10.0)
    water = Water().with_current(0.5, sideslip=math.radians(45), attack=math.radians(45))
    model, data = make_plant(arm, water, mode="paper", backend=backend)
    q, qd, tau = np.array([0.9, 0.6, -1.1]), np.zeros(3), np.zeros(3)
    plant.set_state(model, data, q, qd)
    qacc = AnalyticModel(arm, water).forward_dynamics(q, qd, tau)
    assert rel_err(qacc, data.qacc) < 1e-8
    # at rest the current's drag is felt: not the same as still water
    still = AnalyticModel(arm, Water()).forward_dynamics(q, qd, tau)
    assert np.abs(qacc - still).max() > 1e-3


def test_plant_uses_added_mass_in_its_inertia(
    make_plant: PlantFactory, backend: str | None
) -> None:
    """Guard the pipeline order: the callback's change to data.M reaches qacc."""
    arm = ArmParams.paper()
    no_added = arm.with_coefficients(
        dataclasses.replace(
            CylinderCoefficients(),
            added_mass_normal=0.0,
            added_mass_axial=0.0,
            added_inertia_normal=0.0,
        )
    )
    q = np.array([0.4, 0.3, 0.0])
    tau = np.array([1.0, 25.0, 2.0])
    with_model, with_data = make_plant(arm, Water(), mode="paper", backend=backend)
    rigid_model, rigid_data = make_plant(no_added, Water(), mode="paper", backend=backend)
    for model, data in ((with_model, with_data), (rigid_model, rigid_data)):
        data.ctrl[:] = tau
        plant.set_state(model, data, q, np.zeros(3))
    # at rest in still water both see the same forces (weight, buoyancy, motors) ...
    assert np.allclose(with_data.qfrc_smooth, rigid_data.qfrc_smooth, atol=1e-12)
    force = rigid_data.qfrc_smooth.copy()
    M_rigid = plant.joint_inertia(rigid_model, rigid_data)
    assert np.allclose(rigid_data.qacc, np.linalg.solve(M_rigid, force), rtol=1e-12)
    # ... but the arm in water accelerates as the rigid arm plus strip-theory added mass
    # (at θ₃ = 0 joint 1 decouples from joints 2 and 3, so the 2×2 block suffices)
    assert np.abs(M_rigid[0, 1:]).max() < 1e-12
    M_water = M_rigid[1:, 1:] + strip_added_mass(q[0], q[1])[1:, 1:]
    expected = np.linalg.solve(M_water, force[1:])
    assert np.allclose(with_data.qacc[1:], expected, rtol=1e-12)
    assert np.abs(with_data.qacc - rigid_data.qacc).max() > 0.1 * np.abs(rigid_data.qacc).max()
    # and one integrator step uses it too
    for integrator in ("Euler", "RK4"):
        model, data = make_plant(arm, Water(), mode="paper", integrator=integrator, backend=backend)
        data.ctrl[:] = tau
        plant.set_state(model, data, q, np.zeros(3))
        qacc0 = data.qacc.copy()
        mujoco.mj_step(model, data)
        assert np.allclose(data.qvel / model.opt.timestep, qacc0, rtol=1e-3)


def hand_holding_torque(arm: ArmParams, q: np.ndarray, density: float) -> np.ndarray:
    """Torque that holds the arm still against weight and buoyancy, by hand.

    Joint 1 is vertical: vertical forces have no moment about it. Joints 2 and 3 are
    horizontal; a vertical force at horizontal distance x (in the arm's plane, outwards)
    from the joint needs a holding torque of +x·(weight − buoyancy). A point (p_x, p_y)
    of link k's frame lies at x = p_x cos φ − p_y sin φ from joint k, φ being the link's
    elevation (θ₂ for link 2, θ₂ + θ₃ for link 3); p_z is along the joint axes.
    """
    _, t2, t3 = q
    l2, l3 = arm.links[1], arm.links[2]

    def x(p: tuple[float, float, float], phi: float) -> float:
        return p[0] * math.cos(phi) - p[1] * math.sin(phi)

    w2, w3 = l2.mass * G, l3.mass * G
    b2 = density * math.pi * l2.radius**2 * l2.length * G  # ρ·V·g with V = πr²L
    b3 = density * math.pi * l3.radius**2 * l3.length * G
    elbow = l2.length * math.cos(t2)  # horizontal distance of joint 3 from joint 2
    tau3 = w3 * x(l3.com, t2 + t3) - b3 * x(l3.cob, t2 + t3)
    tau2 = w2 * x(l2.com, t2) - b2 * x(l2.cob, t2) + (w3 - b3) * elbow + tau3
    if arm.payload is not None:
        wp = arm.payload.mass * G
        tip = l3.length * math.cos(t2 + t3)
        tau3 += wp * tip
        tau2 += wp * (elbow + tip)
    return np.array([0.0, tau2, tau3])


@pytest.mark.parametrize("name", list(ARMS))
@pytest.mark.parametrize("q", [(0.4, 0.3, -0.9), (-1.0, -0.5, 1.2), (2.5, 1.3, 0.4)])
def test_restoring_equals_hand_weight_and_buoyancy(
    name: str, q: tuple[float, float, float], make_plant: PlantFactory, backend: str | None
) -> None:
    arm = ARMS[name]
    q_arr = np.array(q)
    hand = hand_holding_torque(arm, q_arr, RHO)
    assert np.abs(AnalyticModel(arm, Water()).restoring(q_arr) - hand).max() < 1e-10
    in_air = hand_holding_torque(arm, q_arr, 0.0)
    assert np.abs(AnalyticModel(arm, Water.air()).restoring(q_arr) - in_air).max() < 1e-10
    # the plant: the ctrl that gives q̈ = 0 at rest
    model, data = make_plant(arm, Water(), mode="paper", backend=backend)
    plant.set_state(model, data, q_arr, np.zeros(3))
    hold = -plant.joint_inertia(model, data) @ data.qacc  # qacc is affine in ctrl, gear 1
    data.ctrl[:] = hold
    mujoco.mj_forward(model, data)
    assert np.abs(data.qacc).max() < 1e-10
    assert np.abs(hold - hand).max() < 1e-10


def test_buoyancy_hand_numbers_paper_pose() -> None:
    """One configuration worked through with numbers: θ = (0, 0, 0), arm horizontal."""
    arm = ArmParams.paper()
    net = (15.67 - RHO * math.pi * 0.01 * 0.4) * G  # (15.67 − 12.88) kg × g = 27.36 N per link
    expected = np.array([0.0, net * 0.2 + net * 0.6, net * 0.2])  # arms 0.2 m and 0.6 m
    assert expected == pytest.approx([0.0, 21.89, 5.47], abs=0.01)
    assert np.abs(AnalyticModel(arm, Water()).restoring(np.zeros(3)) - expected).max() < 1e-10


def test_centre_of_buoyancy_off_centre_of_gravity_changes_torque() -> None:
    """With the two centres apart, the buoyancy's moment arm is its own."""
    base = ArmParams.paper()
    l3 = dataclasses.replace(base.links[2], cob=(0.3, 0.0, 0.0))
    arm = dataclasses.replace(base, links=(base.links[0], base.links[1], l3))
    q = np.array([0.0, 0.0, 0.0])
    shift = AnalyticModel(arm, Water()).restoring(q) - AnalyticModel(base, Water()).restoring(q)
    buoyancy3 = RHO * math.pi * 0.01 * 0.4 * G
    # the buoyancy of link 3 moved 0.1 m outwards: 0.1 m × 126.4 N less holding torque
    assert shift == pytest.approx([0.0, -0.1 * buoyancy3, -0.1 * buoyancy3], abs=1e-10)


def test_analytic_model_rejects_bad_states() -> None:
    model = AnalyticModel(ArmParams.paper())
    ok = np.zeros(3)
    with pytest.raises(StateError, match=r"^q "):
        model.inverse_dynamics(np.array([np.nan, 0.0, 0.0]), ok, ok)
    with pytest.raises(StateError, match=r"^qd "):
        model.inverse_dynamics(ok, np.zeros(2), ok)
    with pytest.raises(StateError, match=r"^qdd "):
        model.inverse_dynamics(ok, ok, np.full(3, np.inf))
    with pytest.raises(StateError, match=r"^tau "):
        model.forward_dynamics(ok, ok, np.zeros((3, 1)))
    with pytest.raises(StateError, match=r"^q "):
        model.mass_matrix(np.zeros(4))
    with pytest.raises(StateError, match=r"^qd "):
        model.step_rk4(ok, [0.0, np.nan, 0.0], ok, 1e-3)
    with pytest.raises(StateError, match=r"^q "):
        model.potential_energy("not a state")  # type: ignore[arg-type]


def test_mass_matrix_and_bias_equal_the_separate_calls() -> None:
    from hydroarm.dynamics import AnalyticModel
    from hydroarm.params import ArmParams, Water

    model = AnalyticModel(ArmParams.paper(), Water(current=(0.2, -0.1, 0.3)))
    rng = np.random.default_rng(11)
    for _ in range(5):
        q, qd = rng.normal(size=3), rng.normal(size=3)
        M, bias = model.mass_matrix_and_bias(q, qd)
        np.testing.assert_allclose(M, model.mass_matrix(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(bias, model.bias(q, qd), rtol=0, atol=1e-12)
