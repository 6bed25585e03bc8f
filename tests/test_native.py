"""The native (C) hydrodynamics callback against the Python reference ``passive_python``.

The reference is :func:`hydroarm.plant.passive_python`; the C function must reproduce
it to rounding at random states, along a 10 s trajectory, for several models with
different parameters in one process and inside ``mujoco.rollout`` threads. Every test
is skipped, with the build error as the reason, only if the library cannot be built.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path

import mujoco
import numpy as np
import pytest
from mujoco import rollout

from hydroarm import native, plant
from hydroarm.params import ArmParams, LinkParams, Water, perturb

SRC = Path(native.__file__).resolve().parents[1]
CURRENTS = (
    (0.0, 0.0, 0.0),
    (0.5, 0.0, 0.0),
    (-0.3, 0.8, 0.2),
    (0.1, -0.4, -0.9),
)
# Tolerances. Measured (mujoco 4.0.1, gcc 12 -O2, x86-64; the -O3 -ffp-contract=off build
# since gives the same bits, mujoco 4.1.0, 14 episodes compared): qacc, M and qfrc_passive
# agree to ≤ 6e-15 relative at random states; along the 10 s trajectories qpos agrees to
# 5e-12 rad (paper mode, offset arm) and 5e-15 rad (mujoco mode): rounding differences
# grow along the fast, chaotic motion. TRAJECTORY_ATOL leaves a factor 20 of margin.
QACC_RTOL = 1e-12
TRAJECTORY_ATOL = 1e-10


@pytest.fixture(scope="module")
def c_callback() -> object:
    if not native.available():
        pytest.skip(f"native library cannot be built: {native.unavailable_reason()}")
    return native.callback()


@pytest.fixture(autouse=True)
def _restore_callback() -> Iterator[None]:
    """Put back whatever passive callback was installed before the test."""
    previous = mujoco.get_mjcb_passive()
    previous_installed = plant.installed_callback()
    yield
    mujoco.set_mjcb_passive(previous)
    plant._installed["callback"] = previous_installed


def offset_arm(payload: float | None = None) -> ArmParams:
    """The paper's arm with centres of gravity and buoyancy off the cylinder axes."""
    paper = ArmParams.paper(payload=payload)
    l1, l2, l3 = paper.links
    links = (
        LinkParams(
            "link1", l1.length, l1.radius, l1.mass,
            com=(0.04, 0.01, -0.02), cob=(0.06, -0.01, 0.015), inertia=(0.02, 0.012, 0.011),
        ),
        LinkParams(
            "link2", l2.length, l2.radius, l2.mass,
            com=(0.15, 0.02, -0.01), cob=(0.23, -0.015, 0.01), inertia=(0.09, 0.26, 0.23),
        ),
        LinkParams(
            "link3", l3.length, l3.radius, l3.mass,
            com=(0.25, -0.01, 0.02), cob=(0.18, 0.02, -0.012), inertia=(0.07, 0.22, 0.25),
        ),
    )  # fmt: skip
    return ArmParams(d1=paper.d1, links=links, payload=paper.payload)


def forward_with(
    callback: object, model: mujoco.MjModel, data: mujoco.MjData
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """qacc, full inertia and qfrc_passive of one mj_forward with ``callback`` installed."""
    mujoco.set_mjcb_passive(callback)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    return data.qacc.copy(), full, data.qfrc_passive.copy()


def rel(actual: np.ndarray, expected: np.ndarray) -> float:
    return float(np.max(np.abs(actual - expected)) / max(np.max(np.abs(expected)), 1e-300))


def native_equals_python(
    c_callback: object, model: mujoco.MjModel, data: mujoco.MjData
) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """Assert the C and Python callbacks agree at data's state.

    Returns:
        (qacc, inertia) with the Python callback and with none.
    """
    qacc_py, m_py, frc_py = forward_with(plant.passive_python, model, data)
    qacc_c, m_c, frc_c = forward_with(c_callback, model, data)
    qacc_0, m_0, _ = forward_with(None, model, data)
    assert rel(qacc_c, qacc_py) < QACC_RTOL
    assert rel(m_c, m_py) < QACC_RTOL
    assert rel(frc_c, frc_py) < QACC_RTOL
    return (qacc_py, m_py), (qacc_0, m_0)


def random_state(model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
    data.qpos[:] = rng.uniform(-np.pi, np.pi, model.nq)
    data.qvel[:] = rng.normal(0.0, 2.0, model.nv)
    data.ctrl[:] = rng.normal(0.0, 30.0, model.nu)


# --- the library itself -----------------------------------------------------------------


def test_build_is_cached_keyed_and_atomic(c_callback: object, tmp_path: Path) -> None:
    first = native.build()
    assert first == native.build()
    assert first.exists()
    assert native._build_key(native.compiler()) in first.name
    env = {**os.environ, "HYDROARM_NATIVE_CACHE": str(tmp_path), "PYTHONPATH": str(SRC)}
    # two processes building into an empty cache at once: both succeed, one library
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "hydroarm.native", "--force"],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(2)
    ]
    outputs = [p.communicate(timeout=600) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outputs
    paths = {out.strip() for out, _ in outputs}
    assert len(paths) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == [Path(paths.pop()).name]


def test_fallback_warns_once_and_uses_python(tmp_path: Path) -> None:
    code = textwrap.dedent(
        """
        import warnings
        from hydroarm import native, plant
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            plant.build_model(mode="paper")
            plant.build_model(mode="mujoco")
        assert not native.available()
        assert plant.installed_callback() is plant.passive_python
        hits = [w for w in caught if issubclass(w.category, native.NativeFallbackWarning)]
        assert len(hits) == 1, [str(w.message) for w in caught]
        assert "no-such-compiler" in str(hits[0].message)
        try:
            plant.install_callback(backend="native")
        except native.NativeUnavailableError as exc:
            assert "no-such-compiler" in str(exc)
        else:
            raise AssertionError("backend='native' must raise when unavailable")
        print("ok")
        """
    )
    env = {
        **os.environ,
        "CC": "no-such-compiler",
        "HYDROARM_NATIVE_CACHE": str(tmp_path),
        "PYTHONPATH": str(SRC),
    }
    env.pop("HYDROARM_NATIVE", None)
    result = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "ok"


# issue 16 (plugins): a prebuilt library is used without a compiler on PATH
def test_a_cached_library_is_used_without_a_compiler(c_callback: object, tmp_path: Path) -> None:
    cache, empty_bin = tmp_path / "cache", tmp_path / "bin"
    empty_bin.mkdir()
    env = {**os.environ, "HYDROARM_NATIVE_CACHE": str(cache), "PYTHONPATH": str(SRC)}
    env.pop("HYDROARM_NATIVE", None)
    env.pop("CC", None)
    built = subprocess.run(
        [sys.executable, "-m", "hydroarm.native"],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert built.returncode == 0, built.stderr
    code = textwrap.dedent(
        """
        import shutil, warnings
        from hydroarm import native
        assert shutil.which("cc") is None and shutil.which("gcc") is None
        warnings.simplefilter("error")  # no fallback warning
        print(native.build())
        assert native.available(), native.unavailable_reason()
        """
    )
    no_cc = {**env, "PATH": str(empty_bin)}
    result = subprocess.run(
        [sys.executable, "-c", code], env=no_cc, capture_output=True, text=True, timeout=600
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == built.stdout.strip()
    # an empty cache without a compiler: the reason says both
    no_cc["HYDROARM_NATIVE_CACHE"] = str(tmp_path / "empty")
    result = subprocess.run(
        [sys.executable, "-m", "hydroarm.native"],
        env=no_cc,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 1
    assert "no C compiler found" in result.stderr and "no library built earlier" in result.stderr


def test_backends_install_the_right_callback(c_callback: object) -> None:
    plant.build_model(mode="paper", backend="python")
    assert mujoco.get_mjcb_passive() is plant.passive_python
    plant.build_model(mode="paper", backend="native")
    assert mujoco.get_mjcb_passive() is c_callback
    plant.install_callback(backend="python")
    plant.install_callback(backend="auto")
    assert mujoco.get_mjcb_passive() is c_callback
    assert plant.installed_callback() is c_callback
    with pytest.raises(plant.PlantError):
        plant.install_callback(backend="fortran")  # type: ignore[arg-type]


def test_models_compile_with_the_c_callback_installed(c_callback: object) -> None:
    mujoco.set_mjcb_passive(c_callback)
    spec = plant.build_spec(ArmParams.paper(), Water(), mode="paper")
    model = spec.compile()  # fails with a Python callback installed
    assert model.nv == 3
    assert mujoco.get_mjcb_passive() is c_callback


def test_is_active_only_for_hydro_models(c_callback: object) -> None:
    assert native.is_active(plant.build_model(mode="paper"))
    assert native.is_active(plant.build_model(mode="mujoco"))
    assert not native.is_active(plant.build_model(mode="none"))
    assert not native.is_active(mujoco.MjModel.from_xml_string("<mujoco/>"))
    bad = plant.build_model(mode="paper")
    adr = bad.numeric_adr[mujoco.mj_name2id(bad, mujoco.mjtObj.mjOBJ_NUMERIC, "hydroarm_hydro")]
    bad.numeric_data[adr + plant.HEADER] = 999  # body id out of range
    assert not native.is_active(bad)


# --- agreement with the Python reference -------------------------------------------------


@pytest.mark.parametrize("payload", [None, 10.0], ids=["no-payload", "payload"])
@pytest.mark.parametrize("arm_kind", ["paper", "offset"])
@pytest.mark.parametrize("mode", plant.MODES)
def test_qacc_matches_python_at_random_states(
    c_callback: object, mode: str, arm_kind: str, payload: float | None
) -> None:
    arm = ArmParams.paper(payload=payload) if arm_kind == "paper" else offset_arm(payload)
    rng = np.random.default_rng(7)
    model = plant.build_model(arm, Water(), mode=mode, backend="native")  # type: ignore[arg-type]
    data = mujoco.MjData(model)
    effect = 0.0
    for current in CURRENTS:
        model.opt.wind[:] = current
        for _ in range(10):
            random_state(model, data, rng)
            (qacc_py, _), (qacc_0, _) = native_equals_python(c_callback, model, data)
            effect = max(effect, rel(qacc_0, qacc_py))
    if mode == "none":
        assert effect == 0.0
        assert not native.is_active(model)
    else:
        assert effect > 0.05  # the hydrodynamics changes the motion: not a no-op


def test_inverse_dynamics_matches_python(c_callback: object) -> None:
    rng = np.random.default_rng(3)
    model = plant.build_model(offset_arm(), Water(current=(0.4, -0.2, 0.1)), mode="paper")
    data = mujoco.MjData(model)
    for _ in range(10):
        random_state(model, data, rng)
        data.qacc[:] = rng.normal(0.0, 5.0, model.nv)
        results = []
        for callback in (plant.passive_python, c_callback):
            mujoco.set_mjcb_passive(callback)
            mujoco.mj_inverse(model, data)
            results.append(data.qfrc_inverse.copy())
        assert rel(results[1], results[0]) < QACC_RTOL


def _trajectory(callback: object, model: mujoco.MjModel, seconds: float) -> np.ndarray:
    data = mujoco.MjData(model)
    data.qpos[:] = (0.3, -0.8, 1.1)
    data.qvel[:] = (0.5, 1.0, -1.5)
    mujoco.set_mjcb_passive(callback)
    steps = round(seconds / model.opt.timestep)
    qpos = np.empty((steps, model.nq))
    for k in range(steps):
        t = data.time
        data.ctrl[:] = (20.0 * np.sin(2.0 * t), 40.0 * np.cos(1.3 * t), 10.0 * np.sin(3.1 * t))
        mujoco.mj_step(model, data)
        qpos[k] = data.qpos
    return qpos


@pytest.mark.parametrize("mode", ["paper", "mujoco"])
def test_ten_second_trajectory_matches_python(c_callback: object, mode: str) -> None:
    water = Water().with_current(0.6, sideslip=0.5, attack=0.2)
    model = plant.build_model(offset_arm(), water, mode=mode, timestep=0.001, integrator="RK4")  # type: ignore[arg-type]
    reference = _trajectory(plant.passive_python, model, 10.0)
    fast = _trajectory(c_callback, model, 10.0)
    rigid = _trajectory(None, model, 1.0)
    assert np.max(np.abs(fast - reference)) < TRAJECTORY_ATOL
    assert np.max(np.abs(rigid - reference[: len(rigid)])) > 1e-2


def test_two_models_with_different_parameters(c_callback: object) -> None:
    rng = np.random.default_rng(11)
    model_a = plant.build_model(ArmParams.paper(), Water(), mode="paper")
    arm_b = perturb(offset_arm(), rel=0.3, rng=rng)
    water_b = Water(density=998.0, viscosity=1.0e-3, current=(0.3, -0.6, 0.2))
    model_b = plant.build_model(arm_b, water_b, mode="paper", gravity=9.5)
    model_c = plant.build_model(arm_b, water_b, mode="mujoco")
    datas = [mujoco.MjData(m) for m in (model_a, model_b, model_c)]
    for _ in range(10):
        q, qd, ctrl = rng.uniform(-3, 3, 3), rng.normal(0, 2, 3), rng.normal(0, 20, 3)
        results = []
        for model, data in zip((model_a, model_b, model_c), datas, strict=True):
            data.qpos[:], data.qvel[:], data.ctrl[:] = q, qd, ctrl
            qacc_py, _, _ = forward_with(plant.passive_python, model, data)
            qacc_c, _, _ = forward_with(c_callback, model, data)
            assert rel(qacc_c, qacc_py) < QACC_RTOL
            results.append(qacc_c)
        assert rel(results[0], results[1]) > 1e-3
        assert rel(results[1], results[2]) > 1e-3


def test_threaded_rollout_matches_sequential_stepping(c_callback: object) -> None:
    rng = np.random.default_rng(5)
    models = []
    for k in range(4):
        arm = perturb(offset_arm(), rel=0.3, rng=rng)
        water = Water(current=tuple(rng.normal(0.0, 0.5, 3)))
        models.append(plant.build_model(arm, water, mode="paper" if k % 2 else "mujoco"))
    mujoco.set_mjcb_passive(c_callback)
    nstep = 300
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    nstate = mujoco.mj_stateSize(models[0], spec)
    initial = np.empty((len(models), nstate))
    for k, model in enumerate(models):
        data = mujoco.MjData(model)
        data.qpos[:] = rng.uniform(-2, 2, 3)
        data.qvel[:] = rng.normal(0, 1, 3)
        mujoco.mj_getState(model, data, initial[k], spec)
    control = rng.normal(0.0, 20.0, (len(models), nstep, models[0].nu))

    sequential = np.empty((len(models), nstep, nstate))
    for k, model in enumerate(models):
        data = mujoco.MjData(model)
        mujoco.mj_setState(model, data, initial[k], spec)
        for t in range(nstep):
            data.ctrl[:] = control[k, t]
            mujoco.mj_step(model, data)
            mujoco.mj_getState(model, data, sequential[k, t], spec)

    threads = [mujoco.MjData(models[0]) for _ in range(2)]
    state, _ = rollout.rollout(models, threads, initial, control)
    np.testing.assert_array_equal(state, sequential)
    single, _ = rollout.rollout(models, mujoco.MjData(models[0]), initial, control)
    np.testing.assert_array_equal(single, sequential)
    # the models really differ, and the rollout really ran the hydrodynamics
    assert np.max(np.abs(sequential[0, -1] - sequential[2, -1])) > 1e-3
    mujoco.set_mjcb_passive(None)
    bare, _ = rollout.rollout(models, threads, initial, control)
    assert np.max(np.abs(bare - sequential)) > 1e-3


def test_cache_dir_falls_back_to_xdg(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("HYDROARM_NATIVE_CACHE", raising=False)
    if native._writable(native.SOURCE.parent / "_build"):
        assert native.cache_dir() == native.SOURCE.parent / "_build"
    monkeypatch.setattr(native, "_writable", lambda folder: False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert native.cache_dir() == tmp_path / "hydroarm"
    monkeypatch.setenv("HYDROARM_NATIVE_CACHE", str(tmp_path / "explicit"))
    assert native.cache_dir() == tmp_path / "explicit"


@pytest.mark.parametrize("integrator", ["Euler", "implicit", "implicitfast"])
def test_other_integrators_match_python(c_callback: object, integrator: str) -> None:
    water = Water().with_current(0.4, sideslip=-0.3)
    model = plant.build_model(offset_arm(), water, mode="paper", integrator=integrator)
    reference = _trajectory(plant.passive_python, model, 0.5)
    fast = _trajectory(c_callback, model, 0.5)
    assert np.max(np.abs(fast - reference)) < TRAJECTORY_ATOL


@pytest.mark.parametrize(
    "flags",
    [
        plant.FLAG_BUOYANCY,
        plant.FLAG_DAMPING | plant.FLAG_GEOM_FRAME,
        plant.FLAG_ADDED_MASS | plant.FLAG_ADDED_MASS_VELOCITY,
    ],
    ids=["buoyancy", "damping-at-geom", "added-mass"],
)
def test_a_registered_mode_runs_natively_from_its_flags(c_callback: object, flags: int) -> None:
    # a mode is one registry entry: the callbacks read its flags, nothing else changes
    mode = plant.HydroMode("toy", fluid_model=False, flags=flags)
    plant.register_mode(mode)
    try:
        rng = np.random.default_rng(11)
        model = plant.build_model(offset_arm(10.0), Water(), mode="toy", backend="native")
        data = mujoco.MjData(model)
        assert native.is_active(model)
        model.opt.wind[:] = CURRENTS[-1]
        for _ in range(5):
            random_state(model, data, rng)
            (qacc_py, m_py), (qacc_0, m_0) = native_equals_python(c_callback, model, data)
            assert rel(qacc_0, qacc_py) > 1e-6  # the terms act
            # the inertia changes exactly when added mass is on
            assert (rel(m_0, m_py) > 0) == bool(flags & plant.FLAG_ADDED_MASS)
    finally:
        plant.MODES.remove("toy")
    assert "toy" not in plant.MODES


@pytest.mark.parametrize("mode", plant.MODES)
def test_any_arm_with_several_records_per_body_matches_python(
    c_callback: object, mode: str, tmp_path: Path
) -> None:
    """The C callback reuses one body's Jacobians for its further records (shifted) and
    sums over the dofs that move the body: the same as the reference to rounding."""
    from test_arms import FIVE_JOINTS

    from hydroarm import arms

    path = tmp_path / "five.xml"
    path.write_text(FIVE_JOINTS)
    rng = np.random.default_rng(3)
    shared = 0
    for arm in [arms.load(name) for name in arms.ARMS] + [arms.load(path, tool_site="tcp")]:
        model = plant.build_model(arm, Water(), mode=mode, backend="native")
        adr = model.numeric_adr[model.numeric(plant.NUMERIC_NAME).id]
        count = int(model.numeric_data[adr + 3])
        bodies = model.numeric_data[adr + plant.HEADER :][: count * plant.RECORD_STRIDE]
        bodies = bodies[:: plant.RECORD_STRIDE]
        shared += count - len(set(bodies))
        data = mujoco.MjData(model)
        for current in CURRENTS:
            model.opt.wind[:] = current
            for _ in range(5):
                random_state(model, data, rng)
                native_equals_python(c_callback, model, data)
    if mode != "none":
        assert shared > 0  # bodies with more than one record were exercised
