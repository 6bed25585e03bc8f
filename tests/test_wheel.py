"""The wheel: it holds the models and the C source, and runs installed outside the checkout.

The wheel is built from a copy of the sources (``pyproject.toml``, ``README.md``,
``src/``) in a temporary folder, so stale ``build/`` output or compiled files in the
checkout cannot leak into it and the checkout is left untouched. It is installed with
``pip install --no-deps`` into a fresh venv (``python -m venv --without-pip``) outside
the checkout; that venv then gets one ``.pth`` line naming the test interpreter's
site-packages, so the dependencies (mujoco, dm-control, …) are reused without a
download while the checkout's ``src`` stays off ``sys.path`` (the editable install's
own ``.pth`` in that folder is not processed through a path line). The ``.pth`` is
written after the install, so pip never sees the editable hydroarm.

Building needs setuptools (``[build-system]``) from the package index in pip's isolated
build environment; the test is skipped only when those build requirements cannot be
fetched (offline without a local index).
"""

from __future__ import annotations

import os
import shutil
import site
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from hydroarm import native

REPO = Path(__file__).resolve().parents[1]
BIN = "Scripts" if os.name == "nt" else "bin"
#: pip's words when the isolated build environment cannot get its requirements
UNREACHABLE_BUILD_DEPS = (
    "install build dependencies",
    "Could not find a version that satisfies the requirement setuptools",
    "No matching distribution found for setuptools",
)


def run(command: list[str], **kwargs: object) -> subprocess.CompletedProcess[str]:
    return subprocess.run(command, capture_output=True, text=True, timeout=300, **kwargs)


def build_wheel(tmp: Path) -> Path:
    """The wheel of a clean copy of the sources, or a skip if its build needs are offline."""
    source = tmp / "source"
    source.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(REPO / name, source / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "_build", "*.so", "*.egg-info")
    shutil.copytree(REPO / "src", source / "src", ignore=ignore)
    out = tmp / "dist"
    command = [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out)]
    result = run([*command, str(source)])
    if result.returncode != 0:
        output = result.stdout + result.stderr
        if not any(words in output for words in UNREACHABLE_BUILD_DEPS):
            pytest.fail(f"pip wheel failed:\n{output}")
        # offline: the setuptools of this interpreter, if it can build wheels itself
        local = run([*command, "--no-build-isolation", str(source)])
        if local.returncode != 0:
            lines = [ln.strip() for ln in output.splitlines() if ln.strip()]
            why = [ln for ln in lines if "setuptools" in ln] or lines[-1:]
            local_lines = (local.stdout + local.stderr).strip().splitlines()
            local_why = [ln.strip(" │") for ln in local_lines if "error: " in ln] or local_lines
            pytest.skip(
                "cannot build a wheel offline: the [build-system] requirements are not "
                f"obtainable ({why[0]}) and this interpreter's setuptools cannot build one "
                f"({'; '.join(local_why)})"
            )
    (wheel,) = out.glob("hydroarm-*.whl")
    return wheel


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_wheel(tmp_path_factory.mktemp("wheel"))


@pytest.fixture(scope="module")
def venv(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh venv outside the checkout with the wheel installed and the deps reused."""
    root = tmp_path_factory.mktemp("venv") / "venv"
    assert REPO not in root.parents
    result = run([sys.executable, "-m", "venv", "--without-pip", str(root)])
    assert result.returncode == 0, result.stderr
    python = root / BIN / "python"
    install = [sys.executable, "-m", "pip", "--python", str(python), "install"]
    result = run([*install, "--no-deps", "--no-index", "-q", str(wheel)])
    assert result.returncode == 0, result.stdout + result.stderr
    purelib = run([str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"])
    deps = [p for p in site.getsitepackages() if Path(p).is_dir()]
    (Path(purelib.stdout.strip()) / "_hydroarm_test_deps.pth").write_text("\n".join(deps) + "\n")
    return root


@pytest.fixture(scope="module")
def clean_env(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """Environment for the installed copy: no path or hydroarm overrides, a fresh cache."""
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP")
        and not k.startswith(("HYDROARM_", "VIRTUAL_ENV"))
    }
    env["XDG_CACHE_HOME"] = str(tmp_path_factory.mktemp("xdg_cache"))
    env.setdefault("MUJOCO_GL", "osmesa")
    return env


def test_wheel_holds_models_and_c_source(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    for required in (
        "hydroarm/models/scene.xml",
        "hydroarm/models/arm.xml",
        "hydroarm/native/hydro_passive.c",
        "hydroarm/plant.py",
    ):
        assert required in names, f"{required} missing from {wheel.name}"
    # no build output and nothing outside the package
    assert not [n for n in names if n.endswith((".so", ".dylib", ".pyc"))]
    version = wheel.name.split("-")[1]
    assert {n.split("/")[0] for n in names} == {"hydroarm", f"hydroarm-{version}.dist-info"}


def test_installed_wheel_runs_outside_the_checkout(
    venv: Path, clean_env: dict[str, str], tmp_path: Path
) -> None:
    python = str(venv / BIN / "python")
    site_dir = venv.resolve()
    cache = Path(clean_env["XDG_CACHE_HOME"]) / "hydroarm"

    def call(*command: str) -> subprocess.CompletedProcess[str]:
        return run(list(command), cwd=tmp_path, env=clean_env)

    # the installed copy is the one imported, models and C source included
    probe = call(
        python,
        "-c",
        "import sys, hydroarm; from hydroarm import native, plant; "
        "print(hydroarm.__file__); print(plant.models_dir()); print(native.SOURCE); "
        "print(native.installed()); print(native.cache_dir()); "
        "print(any(p.rstrip('/').endswith('src') and 'hydroarm' in p for p in sys.path))",
    )
    assert probe.returncode == 0, probe.stderr
    init, models, source, installed, cache_dir, src_on_path = probe.stdout.split("\n")[:6]
    for path in (init, models, source):
        assert site_dir in Path(path).resolve().parents, path
        assert REPO not in Path(path).resolve().parents, path
    assert (Path(models) / "scene.xml").is_file() and (Path(models) / "arm.xml").is_file()
    assert installed == "True" and Path(cache_dir) == cache and src_on_path == "False"

    # the native build compiles the packaged C source into the user cache, and says so
    built = call(python, "-m", "hydroarm.native")
    assert "installed wheel" in built.stderr and str(cache) in built.stderr, built.stderr
    if built.returncode == 0:
        assert Path(built.stdout.strip()).parent == cache, built.stdout
    else:  # acceptable only where the checkout cannot build it either (no compiler)
        assert native.unavailable_reason() is not None, built.stderr

    # the console entry point: the cross-validation table (native callback included if built)
    check = call(str(venv / BIN / "hydroarm"), "check")
    assert check.returncode == 0, check.stdout + check.stderr
    assert "0 failed" in check.stdout
    if built.returncode == 0:
        assert "native C callback vs Python reference" in check.stdout

    # a 1 s task of the working design, every other key at its default
    task = tmp_path / "short.toml"
    task.write_text("[task]\nduration = 1.0\n")
    out = tmp_path / "out"
    ran = call(
        python, "-m", "hydroarm.cli", "run", str(task), "--controller", "mrc", "--out", str(out)
    )
    assert ran.returncode == 0, ran.stdout + ran.stderr
    for name in ("metrics.json", "trajectory.npz", "joint_errors.png"):
        assert (out / name).is_file(), name
    assert '"status": "ok"' in (out / "metrics.json").read_text()


# --- where an installed copy builds the native library -------------------------------


def test_installed_copy_builds_into_the_user_cache(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    site_dir = tmp_path / "site-packages"
    (site_dir / "hydroarm-0.1.0.dist-info").mkdir(parents=True)
    monkeypatch.setattr(native, "SOURCE", site_dir / "hydroarm" / "native" / "hydro_passive.c")
    monkeypatch.delenv("HYDROARM_NATIVE_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert native.installed()
    assert native.cache_dir() == tmp_path / "xdg" / "hydroarm"
    assert not (site_dir / "hydroarm").exists()  # nothing written into site-packages


def test_unwritable_package_folder_falls_back_to_the_user_cache(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # a regular file where the package folder would be: no one can write there, root included
    blocker = tmp_path / "blocker"
    blocker.write_text("")
    monkeypatch.setattr(native, "SOURCE", blocker / "hydroarm" / "native" / "hydro_passive.c")
    monkeypatch.delenv("HYDROARM_NATIVE_CACHE", raising=False)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert not native.installed()
    assert native.cache_dir() == tmp_path / "home" / ".cache" / "hydroarm"
    folder, why = native._cache_choice()
    assert why is not None and "not writable" in why


def test_unwritable_cache_is_a_clear_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    try:
        native.compiler()
    except native.NativeUnavailableError as exc:
        pytest.skip(str(exc))
    blocker = tmp_path / "blocker"
    blocker.write_text("")
    monkeypatch.setenv("HYDROARM_NATIVE_CACHE", str(blocker / "cache"))
    with pytest.raises(native.NativeUnavailableError, match="HYDROARM_NATIVE_CACHE"):
        native.build(force=True)
