"""Parameters: the paper's numbers, validation, perturbation, current, immutability."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hydroarm.params import (
    ArmParams,
    CylinderCoefficients,
    LinkParams,
    ParameterError,
    Payload,
    Water,
    current_from_angles,
    perturb,
)


def test_paper_arm_matches_paper_section_4_1_and_table_1() -> None:
    arm = ArmParams.paper()
    assert arm.d1 == 0.1
    assert arm.lengths == (0.1, 0.4, 0.4)
    assert [lk.radius for lk in arm.links] == [0.1, 0.1, 0.1]
    assert [lk.mass for lk in arm.links] == [3.15, 15.67, 15.67]
    assert arm.reach == pytest.approx(0.8)
    assert arm.payload is None
    for lk in arm.links:
        # homogeneous cylinder along x: centres at mid-length, volume πr²L
        assert lk.com == (lk.length / 2, 0.0, 0.0)
        assert lk.cob == (lk.length / 2, 0.0, 0.0)
        assert lk.volume == pytest.approx(math.pi * 0.1**2 * lk.length, rel=1e-15)
        r, L, m = lk.radius, lk.length, lk.mass
        assert lk.inertia == pytest.approx(
            (m * r * r / 2, m * (3 * r * r + L * L) / 12, m * (3 * r * r + L * L) / 12), rel=1e-15
        )
    # link 2: 15.67 kg against ρπr²L = 1025·π·0.01·0.4 = 12.88 kg of displaced water
    assert 1025.0 * arm.links[1].volume == pytest.approx(12.881, abs=1e-3)
    heavy = ArmParams.paper(payload=10.0)
    assert heavy.payload == Payload(10.0)
    assert heavy.payload.inertia == pytest.approx(0.4 * 10.0 * 0.05**2)


@pytest.mark.parametrize(
    ("field", "value", "name"),
    [
        ("mass", 0.0, "link2.mass"),
        ("mass", -1.0, "link2.mass"),
        ("mass", float("nan"), "link2.mass"),
        ("radius", 0.0, "link2.radius"),
        ("radius", -0.1, "link2.radius"),
        ("length", 0.0, "link2.length"),
        ("length", -0.4, "link2.length"),
        ("volume", -1e-3, "link2.volume"),
        ("inertia", (0.1, -0.2, 0.2), "link2.inertia"),
        ("com", (0.1, 0.0), "link2.com"),
    ],
)
def test_link_rejects_bad_values_naming_the_field(field: str, value: object, name: str) -> None:
    kwargs: dict[str, object] = {"length": 0.4, "radius": 0.1, "mass": 15.67}
    kwargs[field] = value
    with pytest.raises(ParameterError, match=name.replace(".", r"\.")):
        LinkParams("link2", **kwargs)  # type: ignore[arg-type]


def test_inertia_triangle_inequality() -> None:
    with pytest.raises(ParameterError, match="triangle"):
        LinkParams("link2", 0.4, 0.1, 15.67, inertia=(0.1, 0.1, 0.3))


@pytest.mark.parametrize(
    ("build", "name"),
    [
        (lambda: Water(density=-1.0), "water.density"),
        (lambda: Water(density=float("inf")), "water.density"),
        (lambda: Water(viscosity=-1e-3), "water.viscosity"),
        (lambda: Water(current=(0.1, 0.2)), "water.current"),
        (lambda: Payload(0.0), "payload.mass"),
        (lambda: Payload(5.0, radius=-0.05), "payload.radius"),
        (lambda: CylinderCoefficients(drag_normal=-1.2), "coefficients.drag_normal"),
        (lambda: CylinderCoefficients(added_mass_axial=-0.1), "coefficients.added_mass_axial"),
        (lambda: ArmParams(d1=-0.1, links=ArmParams.paper().links), "d1"),
        (lambda: current_from_angles(-0.5, sideslip=0.0, attack=0.0), "current speed"),
        (lambda: perturb(ArmParams.paper(), rel=1.0, rng=np.random.default_rng(0)), "rel"),
    ],
)
def test_other_parameters_reject_bad_values(build: object, name: str) -> None:
    with pytest.raises(ParameterError, match=name.replace(".", r"\.")):
        build()  # type: ignore[operator]


def test_arm_needs_three_links() -> None:
    with pytest.raises(ParameterError, match="three"):
        ArmParams(d1=0.1, links=ArmParams.paper().links[:2])  # type: ignore[arg-type]


def test_air_is_density_zero_and_valid() -> None:
    air = Water.air()
    assert air.density == 0.0 and air.viscosity == 0.0


def test_current_from_angles_hand_value() -> None:
    # 0.5 m/s, β = α = 45°: (0.5·cos45·cos45, 0.5·sin45, 0.5·sin45·cos45)
    c = current_from_angles(0.5, sideslip=math.radians(45.0), attack=math.radians(45.0))
    assert c == pytest.approx((0.25, 0.5 / math.sqrt(2.0), 0.25), abs=1e-15)
    assert math.hypot(*c) == pytest.approx(0.5, abs=1e-15)
    w = Water().with_current(0.5, sideslip=math.radians(45.0), attack=math.radians(45.0))
    assert w.current == pytest.approx(c, abs=1e-15)
    # the conventions: β turns +x towards +y, α tilts towards +z
    assert current_from_angles(2.0, sideslip=math.pi / 2, attack=0.0) == pytest.approx(
        (0.0, 2.0, 0.0), abs=1e-15
    )
    assert current_from_angles(2.0, sideslip=0.0, attack=math.pi / 2) == pytest.approx(
        (0.0, 0.0, 2.0), abs=1e-15
    )


def _dynamic_values(arm: ArmParams) -> list[float]:
    out: list[float] = []
    for lk in arm.links:
        out += [lk.mass, lk.volume, *lk.inertia, lk.com[0], lk.cob[0]]
        out += [getattr(lk.coefficients, f.name) for f in dataclasses.fields(lk.coefficients)]
    return out


def test_perturb_is_reproducible_and_bounded() -> None:
    nominal = ArmParams.paper(payload=10.0)
    a = perturb(nominal, rel=0.1, rng=np.random.default_rng(7))
    b = perturb(nominal, rel=0.1, rng=np.random.default_rng(7))
    c = perturb(nominal, rel=0.1, rng=np.random.default_rng(8))
    assert a == b
    assert a != c
    nom = np.array(_dynamic_values(nominal))
    for seed in range(20):
        p = perturb(nominal, rel=0.1, rng=np.random.default_rng(seed))
        values = np.array(_dynamic_values(p))
        nonzero = nom != 0.0
        ratio = values[nonzero] / nom[nonzero]
        assert np.all(np.abs(ratio - 1.0) <= 0.1 + 1e-12)
        assert np.all(values[~nonzero] == 0.0)  # e.g. the zero lift coefficient
        assert np.any(np.abs(ratio - 1.0) > 1e-3)  # it does perturb
        # the kinematics and the payload stay as they are
        assert p.d1 == nominal.d1 and p.lengths == nominal.lengths
        assert [lk.radius for lk in p.links] == [lk.radius for lk in nominal.links]
        assert p.payload == nominal.payload
        # the principal moments keep their ratios (one factor per link)
        for lk, lk0 in zip(p.links, nominal.links, strict=True):
            assert np.allclose(
                np.array(lk.inertia) / np.array(lk0.inertia), lk.inertia[0] / lk0.inertia[0]
            )
    assert perturb(nominal, rel=0.0, rng=np.random.default_rng(1)) == nominal


@pytest.mark.parametrize(
    ("obj", "attr"),
    [
        (ArmParams.paper(), "d1"),
        (ArmParams.paper().links[0], "mass"),
        (CylinderCoefficients(), "drag_normal"),
        (Water(), "density"),
        (Payload(10.0), "mass"),
    ],
)
def test_parameters_are_frozen(obj: object, attr: str) -> None:
    before = getattr(obj, attr)
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(obj, attr, 1.0)
    assert getattr(obj, attr) == before


def test_undamped_keeps_added_mass_and_zeroes_damping() -> None:
    k = CylinderCoefficients().undamped()
    assert (k.drag_normal, k.drag_axial, k.lift, k.skin_friction) == (0.0, 0.0, 0.0, 0.0)
    d = CylinderCoefficients()
    assert (k.added_mass_normal, k.added_mass_axial, k.added_inertia_normal) == (
        d.added_mass_normal,
        d.added_mass_axial,
        d.added_inertia_normal,
    )
