"""Shared fixtures of the physics test suite.

Every reference used by the tests is independent of the code under test: MuJoCo's own
dynamics, closed forms written out in the tests, conservation laws and the paper's
numbers.
"""

from __future__ import annotations

import inspect
import os
from collections.abc import Callable

# headless rendering unless the caller chose a backend (as `make test` does): without a
# display, GLFW would abort the interpreter when a test opens a renderer
if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
    os.environ.setdefault("MUJOCO_GL", "osmesa")
    os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from hydroarm import plant  # noqa: E402
from hydroarm.params import ArmParams, LinkParams, Water  # noqa: E402

PlantFactory = Callable[..., tuple[mujoco.MjModel, mujoco.MjData]]


def _backends() -> list[str | None]:
    """The passive-callback implementations the plant offers.

    None is the plant's default. When build_model can choose (``backend=``), the
    Python reference is tested, and the native one too where it can be built.
    """
    if "backend" not in inspect.signature(plant.build_model).parameters:
        return [None]
    out: list[str | None] = ["python"]
    try:
        from hydroarm import native

        if native.available():
            out.append("native")
    except ImportError:
        pass
    return out


BACKENDS = _backends()


def rel_err(actual: np.ndarray, expected: np.ndarray) -> float:
    """‖actual − expected‖ / ‖expected‖ (absolute when the reference is ~0)."""
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    scale = max(float(np.linalg.norm(expected)), 1e-12)
    return float(np.linalg.norm(actual - expected)) / scale


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20240607)


@pytest.fixture
def make_plant() -> PlantFactory:
    """Build a plant model and its data: make_plant(arm, water, mode=..., **options)."""

    def factory(
        arm: ArmParams | None = None,
        water: Water | None = None,
        *,
        mode: str,
        backend: str | None = None,
        **options: object,
    ) -> tuple[mujoco.MjModel, mujoco.MjData]:
        if backend is not None:
            options["backend"] = backend
        model = plant.build_model(arm, water, mode=mode, **options)  # type: ignore[arg-type]
        return model, mujoco.MjData(model)

    return factory


@pytest.fixture(params=BACKENDS, ids=lambda b: b or "default")
def backend(request: pytest.FixtureRequest) -> str | None:
    """Each passive-callback implementation in turn (see :func:`_backends`)."""
    return request.param


def offset_arm(payload: float | None = None) -> ArmParams:
    """The paper's arm with centres of gravity and buoyancy off the cylinder centres.

    The centres of gravity are moved along and across each link (y and z too), the
    centres of buoyancy elsewhere again, and the inertias are no longer those of a
    homogeneous cylinder.
    """
    paper = ArmParams.paper(payload=payload)
    l1, l2, l3 = paper.links
    links = (
        LinkParams(
            "link1",
            l1.length,
            l1.radius,
            l1.mass,
            com=(0.04, 0.01, -0.02),
            cob=(0.06, -0.01, 0.015),
            inertia=(0.02, 0.012, 0.011),
        ),
        LinkParams(
            "link2",
            l2.length,
            l2.radius,
            l2.mass,
            com=(0.15, 0.02, -0.01),
            cob=(0.23, -0.015, 0.01),
            inertia=(0.09, 0.26, 0.23),
        ),
        LinkParams(
            "link3",
            l3.length,
            l3.radius,
            l3.mass,
            com=(0.25, -0.01, 0.02),
            cob=(0.18, 0.02, -0.012),
            inertia=(0.07, 0.22, 0.25),
        ),
    )
    return ArmParams(d1=paper.d1, links=links, payload=paper.payload)
