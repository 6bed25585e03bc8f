"""The plant's hydrodynamic passive forces in C: build, cache and load the library.

``native/hydro_passive.c`` is a line-by-line C translation of
:func:`hydroarm.plant.passive_python` (the readable reference; the tests hold the two to
rounding). The library also holds ``native/controller.c``, the working design's
controller period (bound by :mod:`hydroarm.native_controller`, held to the Python
controllers by the tests). It is compiled on first use with the C compiler (``$CC``, else ``cc`` or
``gcc``) against the headers and ``libmujoco`` shipped in the installed ``mujoco`` wheel,
into a cache folder, named by a hash of the source, the mujoco version and library
path (the source key) and one of the compiler command
(``hydro_passive-<source key>-<compiler key>.so``):

* ``$HYDROARM_NATIVE_CACHE`` if set;
* else ``native/_build/`` next to the source, in a checkout (not an installed wheel)
  and if writable;
* else ``$XDG_CACHE_HOME/hydroarm`` (``~/.cache/hydroarm``): always for an installed
  wheel, whose package folder in site-packages may be read-only and whose files pip
  records (a library built there would outlive ``pip uninstall``).

``native/hydro_passive.c`` is package data, so an installed wheel builds the same way.

Without a compiler on ``PATH`` (and no ``$CC``), a cached library of the same source key
(built by any compiler, e.g. by ``make setup`` or on a machine with one) is used.

The library is written to a temporary file and moved into place with :func:`os.replace`,
so parallel processes building at once do not clash. Where it cannot be built (no
compiler, no headers, compiler error) :func:`load` returns None and warns once per
process with the reason, and the plant falls back to the Python callback.
``HYDROARM_NATIVE=0`` disables the native callback without a warning.

``python -m hydroarm.native`` builds the library and prints its path, and on stderr which
cache folder it chose and why when that is not the checkout's ``native/_build/`` (exit
status 1 and the reason on stderr if it cannot build).

The function handed to ``mujoco.set_mjcb_passive`` is a ctypes function pointer: the
bindings recognise ``ctypes._CFuncPtr`` and install its raw address as ``mjcb_passive``,
so MuJoCo calls the C function directly, without the GIL (``mujoco.rollout`` threads run
in parallel) and without the Python callback's restriction on compiling models.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import threading
import warnings
from pathlib import Path

import mujoco

SOURCE = Path(__file__).resolve().parent / "native" / "hydro_passive.c"
#: the other C sources of the library, next to :data:`SOURCE`
OTHER_SOURCES = ("controller.c",)
LIBRARY_STEM = "hydro_passive"


def sources() -> tuple[Path, ...]:
    """Every C source of the library: :data:`SOURCE` and :data:`OTHER_SOURCES` beside it."""
    return (SOURCE, *(SOURCE.parent / name for name in OTHER_SOURCES))


#: -O3: the Alpha-class arm's plant step 3-7 % faster than with -O2 (docs/performance.md),
#: the same results bit for bit (no -ffast-math: nothing reassociated); -ffp-contract=off:
#: no compiler fuses a multiply and an add that the Python reference rounds apart.
CFLAGS = (
    "-O3",
    "-ffp-contract=off",
    "-std=c11",
    "-fPIC",
    "-shared",
    "-fvisibility=hidden",
    "-Wall",
    "-Wextra",
)

_lock = threading.Lock()
_state: dict[str, object] = {"tried": False, "lib": None, "reason": None, "warned": False}


class NativeUnavailableError(RuntimeError):
    """The native callback was asked for but cannot be built or loaded."""


class NativeFallbackWarning(UserWarning):
    """The native callback is unavailable and the Python one is used instead."""


def _mujoco_dir() -> Path:
    return Path(mujoco.__file__).resolve().parent


def mujoco_include_dir() -> Path:
    """The folder holding ``mujoco/mujoco.h`` in the installed wheel."""
    return _mujoco_dir() / "include"


def mujoco_library() -> Path:
    """The ``libmujoco`` shared library of the installed wheel.

    Raises:
        NativeUnavailableError: the wheel holds no libmujoco next to the bindings.
    """
    here = _mujoco_dir()
    candidates = sorted(here.glob("libmujoco.so*")) + sorted(here.glob("libmujoco*.dylib"))
    if not candidates:
        raise NativeUnavailableError(f"no libmujoco shared library in {here}")
    # prefer the fully versioned name (the soname of the Linux wheels)
    return max(candidates, key=lambda p: len(p.name))


def compiler() -> list[str]:
    """The C compiler command: ``$CC`` split into words, else ``cc`` or ``gcc``.

    Raises:
        NativeUnavailableError: none is found.
    """
    env = os.environ.get("CC", "").strip()
    if env:
        words = shlex.split(env)
        if shutil.which(words[0]) is None:
            raise NativeUnavailableError(f"C compiler $CC={env!r} not found")
        return words
    for name in ("cc", "gcc"):
        path = shutil.which(name)
        if path is not None:
            return [path]
    raise NativeUnavailableError("no C compiler found (set $CC, or install gcc)")


def _source_key() -> str:
    """A hash of what the library's behaviour depends on: source, flags, mujoco, platform."""
    digest = hashlib.sha256()
    for source in sources():
        digest.update(source.read_bytes())
    digest.update(f"\0mujoco {mujoco.__version__} {mujoco_library()}\0".encode())
    digest.update(" ".join(CFLAGS).encode())
    digest.update(f"\0{sys.platform}".encode())
    return digest.hexdigest()[:16]


def _build_key(cc: list[str]) -> str:
    """``<source key>-<compiler key>``: the library's name for a build with ``cc``."""
    return f"{_source_key()}-{hashlib.sha256(shlex.join(cc).encode()).hexdigest()[:8]}"


def _suffix() -> str:
    return ".dylib" if sys.platform == "darwin" else ".so"


def cached_library() -> Path | None:
    """A cached library built from this source for this mujoco by any compiler, or None.

    The newest of them if several compilers built one.
    """
    try:
        found = list(cache_dir().glob(f"{LIBRARY_STEM}-{_source_key()}-*{_suffix()}"))
    except OSError:
        return None
    found = [p for p in found if p.is_file()]
    return max(found, key=lambda p: p.stat().st_mtime) if found else None


def _writable(folder: Path) -> bool:
    """Whether a file can be created in ``folder`` (made if missing); tried, not guessed."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError:
        return False
    return True


def installed() -> bool:
    """Whether this hydroarm is an installed wheel (a ``hydroarm-*.dist-info`` beside it).

    An editable install or a checkout on ``sys.path`` has none next to ``src/hydroarm``.
    """
    return any(SOURCE.parents[2].glob("hydroarm-*.dist-info"))


def user_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/hydroarm``, else ``~/.cache/hydroarm``."""
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "hydroarm"


def _cache_choice() -> tuple[Path, str | None]:
    """The cache folder and, unless it is the checkout's ``native/_build``, why it."""
    env = os.environ.get("HYDROARM_NATIVE_CACHE")
    if env:
        return Path(env), "set by $HYDROARM_NATIVE_CACHE"
    local = SOURCE.parent / "_build"
    if installed():
        return user_cache_dir(), f"hydroarm is an installed wheel in {SOURCE.parents[2]}"
    if _writable(local):
        return local, None
    return user_cache_dir(), f"{local} is not writable"


def cache_dir() -> Path:
    """The folder the library is built into (see the module docstring for the order)."""
    return _cache_choice()[0]


def library_path() -> Path:
    """Where the library for the current source, compiler and mujoco version lives.

    Raises:
        NativeUnavailableError: no compiler is found (see :func:`cached_library`).
    """
    return cache_dir() / f"{LIBRARY_STEM}-{_build_key(compiler())}{_suffix()}"


def build(force: bool = False) -> Path:
    """Compile the library unless an up-to-date one is cached; return its path.

    Without a compiler, a cached library of this source and mujoco built by another
    compiler (:func:`cached_library`) is returned.

    Args:
        force: rebuild even if the cached library exists.

    Returns:
        Path of the shared library.

    Raises:
        NativeUnavailableError: no compiler and no cached library, no headers or
            library, or the compiler failed (its output is in the message).
    """
    missing = [str(p) for p in sources() if not p.exists()]
    if missing:
        raise NativeUnavailableError(f"C source {', '.join(missing)} is missing")
    try:
        cc = compiler()
    except NativeUnavailableError as exc:
        cached = None if force else cached_library()
        if cached is None:
            raise NativeUnavailableError(
                f"{exc}, and no library built earlier is cached in {cache_dir()}"
            ) from exc
        return cached
    include = mujoco_include_dir()
    if not (include / "mujoco" / "mujoco.h").exists():
        raise NativeUnavailableError(f"MuJoCo headers not found in {include}")
    lib = mujoco_library()
    target = library_path()
    if target.exists() and not force:
        return target
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    except OSError as exc:
        raise NativeUnavailableError(
            f"cannot write the library into {target.parent} ({exc}); set "
            "HYDROARM_NATIVE_CACHE to a writable folder"
        ) from exc
    os.close(fd)
    tmp = Path(tmp_name)
    command = [
        *cc,
        *CFLAGS,
        f"-I{include}",
        *(str(p) for p in sources()),
        "-o",
        str(tmp),
        str(lib),
        f"-Wl,-rpath,{lib.parent}",
        "-lm",
    ]
    try:
        result = subprocess.run(command, capture_output=True, text=True, check=False)
        if result.returncode != 0:
            output = (result.stderr or result.stdout).strip()
            names = ", ".join(p.name for p in sources())
            raise NativeUnavailableError(
                f"compiling {names} failed ({shlex.join(command)}):\n{output}"
            )
        os.chmod(tmp, 0o755)
        os.replace(tmp, target)
    except OSError as exc:
        raise NativeUnavailableError(f"cannot build {target}: {exc}") from exc
    finally:
        tmp.unlink(missing_ok=True)
    return target


def _open(path: Path) -> ctypes.CDLL:
    lib = ctypes.CDLL(str(path))
    lib.hydroarm_passive.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    lib.hydroarm_passive.restype = None
    lib.hydroarm_active.argtypes = [ctypes.c_void_p]
    lib.hydroarm_active.restype = ctypes.c_int
    lib.hydroarm_ctl_step.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
    lib.hydroarm_ctl_step.restype = ctypes.c_int
    lib.hydroarm_ctl_size.argtypes = []
    lib.hydroarm_ctl_size.restype = ctypes.c_int
    return lib


def load() -> ctypes.CDLL | None:
    """The loaded library (built if needed), or None with one warning per process.

    Returns None without a warning if ``HYDROARM_NATIVE=0``.
    """
    with _lock:
        if not _state["tried"]:
            _state["tried"] = True
            if os.environ.get("HYDROARM_NATIVE", "").strip() == "0":
                _state["reason"] = "disabled by HYDROARM_NATIVE=0"
                _state["warned"] = True
            else:
                try:
                    _state["lib"] = _open(build())
                except (NativeUnavailableError, OSError, AttributeError) as exc:
                    _state["reason"] = str(exc)
        if _state["lib"] is None and not _state["warned"]:
            _state["warned"] = True
            warnings.warn(
                "hydroarm: native hydrodynamics callback unavailable, using the (slow) "
                f"Python one: {_state['reason']}",
                NativeFallbackWarning,
                stacklevel=2,
            )
        return _state["lib"]  # type: ignore[return-value]


def available() -> bool:
    """Whether the native callback can be used (builds and loads it on first call)."""
    return load() is not None


def unavailable_reason() -> str | None:
    """Why the native callback is unavailable, or None if it is (after :func:`load`)."""
    load()
    return _state["reason"]  # type: ignore[return-value]


def callback() -> ctypes._CFuncPtr:
    """The C passive callback, as a ctypes function pointer for ``mujoco.set_mjcb_passive``.

    Raises:
        NativeUnavailableError: the library cannot be built or loaded.
    """
    lib = load()
    if lib is None:
        raise NativeUnavailableError(
            f"native hydrodynamics callback unavailable: {_state['reason']}"
        )
    return lib.hydroarm_passive


def is_active(model: mujoco.MjModel) -> bool:
    """Whether the C callback acts on ``model`` (a valid ``hydroarm_hydro``, mode ≠ none).

    Raises:
        NativeUnavailableError: the library cannot be built or loaded.
    """
    callback()
    lib = _state["lib"]
    return lib.hydroarm_active(model._address) == 0  # type: ignore[union-attr]


def main() -> int:
    """Build the library and print its path; on failure print the reason, return 1.

    Where the cache folder is not the checkout's ``native/_build``, says on stderr which
    folder and why (an installed wheel, an unwritable package folder, the environment).
    """
    folder, why = _cache_choice()
    if why is not None:
        print(f"hydroarm.native: library cache {folder} ({why})", file=sys.stderr)
    try:
        path = build(force="--force" in sys.argv[1:])
    except NativeUnavailableError as exc:
        print(f"hydroarm.native: {exc}", file=sys.stderr)
        return 1
    print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
