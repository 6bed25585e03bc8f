"""The MuJoCo plant: open-loop trajectories against the analytic model, conservation
and dissipation of energy, heavy added mass, and the arm in air."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest
from conftest import PlantFactory, offset_arm, rel_err

from hydroarm import hydro, plant
from hydroarm.dynamics import AnalyticModel
from hydroarm.params import ArmParams, CylinderCoefficients, Water

G = 9.81
RHO = 1025.0
DT = 1e-3


def torque_profile(t: float) -> np.ndarray:
    """A fixed smooth open-loop torque [N·m]: sinusoids of 1–3 N·m."""
    return np.array(
        [1.5 * math.sin(0.7 * t), 2.5 * math.sin(1.3 * t + 0.4), 1.0 + 1.0 * math.cos(2.1 * t)]
    )


def test_open_loop_trajectory_matches_analytic_rk4(make_plant: PlantFactory) -> None:
    """4 s, RK4 at 1 ms on both sides, the paper's disturbed case (payload and current).

    (The 10 s version of this comparison is ``hydroarm compare``'s and the native
    tests'; 4 s keeps the suite's time in bounds with the arm still moving by radians.)
    """
    arm = ArmParams.paper(payload=10.0)
    water = Water().with_current(0.5, sideslip=math.radians(45), attack=math.radians(45))
    model, data = make_plant(arm, water, mode="paper", timestep=DT, integrator="RK4")
    analytic = AnalyticModel(arm, water)
    q0 = np.array([0.0, math.pi / 4, -math.pi / 2])
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    assert np.array_equal(data.qpos, q0)
    q, qd = q0.copy(), np.zeros(3)
    worst = 0.0
    steps = 4_000
    for k in range(steps):
        tau = torque_profile(k * DT)
        data.ctrl[:] = tau
        mujoco.mj_step(model, data)
        q, qd = analytic.step_rk4(q, qd, tau, DT)
        worst = max(worst, float(np.abs(data.qpos - q).max()))
    assert data.time == pytest.approx(4.0)
    # the arm really moved (several radians), so agreement is not trivial
    assert np.abs(q - q0).max() > 0.5
    assert worst < 1e-6
    assert np.abs(data.qvel - qd).max() < 1e-5


def cylinder_volume(arm: ArmParams, i: int) -> float:
    lk = arm.links[i]
    return math.pi * lk.radius**2 * lk.length


def mechanical_energy(
    model: mujoco.MjModel, data: mujoco.MjData, arm: ArmParams, density: float
) -> tuple[float, float]:
    """Kinetic (added mass included) and potential energy [J] from MuJoCo's state.

    Kinetic ½ q̇ᵀ M q̇ with M the plant's inertia; potential Σ m g z_G − ρ V g z_B with
    z_G the body centres of mass (xipos) and z_B the centre-of-buoyancy sites, zero at
    the base, and the payload's weight at its centre.
    """
    mujoco.mj_forward(model, data)
    M = plant.joint_inertia(model, data)
    kinetic = 0.5 * data.qvel @ M @ data.qvel
    potential = 0.0
    for i, name in enumerate(plant.LINK_NAMES):
        z_g = data.body(name).xipos[2]
        z_b = data.site(f"{name}_cob").xpos[2]
        potential += arm.links[i].mass * G * z_g - density * cylinder_volume(arm, i) * G * z_b
    if arm.payload is not None:
        potential += arm.payload.mass * G * data.body("payload").xipos[2]
    return float(kinetic), float(potential)


def energy_history(
    make_plant: PlantFactory,
    arm: ArmParams,
    seconds: float,
    *,
    every: int = 10,
    check_analytic: bool = False,
    backend: str | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Free motion (no torque, still water) of the plant in mode paper from a fixed state.

    Returns the total and the kinetic energy every ``every`` steps.
    """
    model, data = make_plant(
        arm, Water(), mode="paper", timestep=DT, integrator="RK4", backend=backend
    )
    data.qpos[:] = [0.3, math.pi / 4, -math.pi / 2]
    data.qvel[:] = [1.0, -0.5, 1.5]
    analytic = AnalyticModel(arm, Water())
    total, kinetic = [], []
    steps = round(seconds / DT)
    for k in range(steps + 1):
        if k % every == 0:
            ke, pe = mechanical_energy(model, data, arm, RHO)
            total.append(ke + pe)
            kinetic.append(ke)
            if check_analytic and k % (20 * every) == 0:
                q, qd = data.qpos.copy(), data.qvel.copy()
                assert analytic.kinetic_energy(q, qd) == pytest.approx(ke, rel=1e-12)
                assert analytic.potential_energy(q) == pytest.approx(pe, rel=1e-12, abs=1e-12)
        if k < steps:
            mujoco.mj_step(model, data)
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    return np.array(total), np.array(kinetic)


@pytest.mark.parametrize(
    ("name", "seconds"),
    [("paper", 10.0), ("offset+payload", 5.0)],
)
def test_energy_conserved_without_damping(
    name: str, seconds: float, make_plant: PlantFactory, backend: str | None
) -> None:
    """Zero current, no damping: weight, buoyancy and added mass are conservative.

    The second arm has its centres of gravity and buoyancy apart and a payload.
    """
    arm = ArmParams.paper() if name == "paper" else offset_arm(payload=10.0)
    arm = arm.with_coefficients(CylinderCoefficients().undamped())
    total, kinetic = energy_history(make_plant, arm, seconds, check_analytic=True, backend=backend)
    scale = max(abs(total[0]), kinetic.max())
    assert kinetic.max() > 10.0  # a real motion: tens of joules exchanged
    assert np.abs(total - total[0]).max() / scale < 1e-6


def test_energy_never_increases_with_damping(make_plant: PlantFactory) -> None:
    arm = ArmParams.paper(payload=10.0)
    total, kinetic = energy_history(make_plant, arm, 3.0, every=1, check_analytic=True)
    # tolerance: 1e-9 J per 1 ms step, far above RK4's local energy error (~1e-12 J)
    # and far below the dissipation (mJ per step while moving)
    assert np.diff(total).max() < 1e-9
    assert total[-1] < total[0] - 1.0  # it does dissipate


def test_energy_functions_match_hand_values() -> None:
    """AnalyticModel's energies at a pose worked by hand: arm horizontal along x."""
    arm = ArmParams.paper()
    model = AnalyticModel(arm, Water())
    # every centre at height d₁ = 0.1 m
    net = sum(lk.mass - RHO * lk.volume for lk in arm.links) * G * 0.1
    assert model.potential_energy(np.zeros(3)) == pytest.approx(net, rel=1e-12)
    # spinning about joint 1 at 1 rad/s: ½ (Σ I_zz + m x²) plus strip added mass ρπr²·0.9³/3
    rigid = 0.0
    for lk, x in zip(arm.links, (0.05, 0.3, 0.7), strict=True):
        rigid += lk.inertia[2] + lk.mass * x * x
    added = RHO * math.pi * 0.01 * 0.9**3 / 3
    assert model.kinetic_energy(np.zeros(3), np.array([1.0, 0, 0])) == pytest.approx(
        0.5 * (rigid + added), rel=1e-12
    )


def heavy_added_mass_arm(*, damped: bool) -> ArmParams:
    """Added mass of 10 × each link's own mass, along and across the axis."""
    links = []
    for lk in ArmParams.paper().links:
        c_a = 10.0 * lk.mass / (RHO * math.pi * lk.radius**2 * lk.length)
        base = CylinderCoefficients() if damped else CylinderCoefficients().undamped()
        coeffs = dataclasses.replace(base, added_mass_normal=c_a, added_mass_axial=c_a)
        links.append(dataclasses.replace(lk, coefficients=coeffs))
    return dataclasses.replace(ArmParams.paper(), links=tuple(links))


def test_heavy_added_mass_is_stable_and_energy_consistent(
    make_plant: PlantFactory, backend: str | None
) -> None:
    arm = heavy_added_mass_arm(damped=False)
    for lk in arm.links:
        translational = hydro.LinkHydro.of(lk, Water()).added_mass[:3]
        assert translational == pytest.approx([10 * lk.mass] * 3, rel=1e-12)
    total, kinetic = energy_history(make_plant, arm, 3.0, check_analytic=True, backend=backend)
    assert kinetic.max() > 10.0
    assert np.abs(total - total[0]).max() / max(abs(total[0]), kinetic.max()) < 1e-6
    damped_total, _ = energy_history(
        make_plant, heavy_added_mass_arm(damped=True), 2.0, every=1, backend=backend
    )
    assert np.diff(damped_total).max() < 1e-9


@pytest.mark.parametrize("mode", ["paper", "mujoco"])
def test_air_gives_no_hydrodynamic_force(
    mode: str, rng: np.random.Generator, make_plant: PlantFactory, backend: str | None
) -> None:
    """Density 0: the fluid modes reduce exactly to the rigid arm, current or not."""
    arm = ArmParams.paper(payload=10.0)
    for water in (Water.air(), dataclasses.replace(Water.air(), current=(0.4, -0.2, 0.3))):
        for h in (hydro.LinkHydro.of(lk, water) for lk in arm.links):
            assert not h.added_mass.any() and not h.drag.any() and not h.skin_friction.any()
        wet, wet_data = make_plant(arm, water, mode=mode, backend=backend)
        dry, dry_data = make_plant(arm, water, mode="none", backend=backend)
        analytic = AnalyticModel(arm, water)
        for _ in range(20):
            q, qd = rng.uniform(-3, 3, 3), rng.uniform(-2, 2, 3)
            tau = rng.uniform(-5, 5, 3)
            wet_data.ctrl[:] = dry_data.ctrl[:] = tau
            plant.set_state(wet, wet_data, q, qd)
            plant.set_state(dry, dry_data, q, qd)
            assert np.array_equal(wet_data.qfrc_passive, np.zeros(3))
            assert np.array_equal(
                plant.joint_inertia(wet, wet_data), plant.joint_inertia(dry, dry_data)
            )
            assert rel_err(wet_data.qacc, dry_data.qacc) < 1e-14
            assert rel_err(analytic.forward_dynamics(q, qd, tau), dry_data.qacc) < 1e-9
