"""The Hinsdale 2023 pool trials: the data set's own files and the shipped compressed form.

Each trial of ``hkolano/UVMS-SysID-with-EAs`` ``data/hinsdale-data-2023/`` (MIT licence,
© 2023 Hannah Kolano) is four files in one folder:

``traj<code>_joint_states.csv``
    ``time_secs`` [s], ``axis_a_pos`` … ``axis_e_pos`` [rad] (Reach's axes: a the jaw,
    b wrist roll, c elbow, d shoulder, e base yaw) and their velocities.
``traj<code>_imu.csv``
    ``time_secs``, the orientation quaternion ``x_ori, y_ori, z_ori, w_ori``, the body
    rates ``x_angvel`` … [rad/s] and accelerations.
``traj<code>_mocap.csv``
    ``time_secs``, the motion-capture position ``x_pose, y_pose, z_pose`` [m] (z up),
    quaternion ``x_ori`` … ``w_ori`` and its roll, pitch, yaw.
``metadata_<code>.yml``
    ``start_time: <s>``: when the arm's commanded trajectory starts.

:func:`read_original` reads those files from any folder (``csv`` and a strict reader
of the one-key metadata: PyYAML is not a dependency); :func:`read_shipped` the
repository's compressed copy (``data/hinsdale2023/<code>.npz``, only the columns
used, written by :func:`write_shipped`; ``numpy.load`` with ``allow_pickle=False``);
:func:`read_trial` either, from what the folder holds. Every problem is a
:class:`DataError` whose one-line message names the file.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import re
import zipfile
import zlib
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hydroarm.outputs import atomic_path
from hydroarm.params import ParameterError

#: Trials fitted by ``hydroarm identify`` (the data set's earlier trials).
TRAINING = (
    "003-0", "003-1", "004-0", "004-1", "005-0", "005-1", "005-2", "005-3",
    "006-0", "006-1", "006-2", "006-3", "006-4", "007-0", "007-1", "009-0", "009-1",
)  # fmt: skip
#: Trials held out of every fit: the before/after numbers of identification.
TEST = ("012-0", "012-1", "012-2", "012-3", "014-0", "014-1", "014-2", "015-0", "015-1")
#: The 26 trials shipped in ``data/hinsdale2023/`` (003-0 … 015-1).
SHIPPED = TRAINING + TEST

#: The data set's authors' own judgement of its trials, from the comments of
#: ``src/hinsdale_post_processing/simvsrealplotting.jl`` @ 18d9b2f ("EXCLUDE list",
#: "Very good list", "Oddities"; the remarks below are paraphrased). Their exclude list
#: is also exactly the seven trials their ``iteratethroughtestdata.jl`` leaves out of
#: ``top_50_trajs`` (57 trials less 7). Facts to read the results by: nothing in
#: hydroarm selects, fits or weights a trial by them, and the split above is unchanged.
SOURCE_EXCLUDED = ("009-1", "012-3", "014-0", "014-1", "019-1", "020-0", "_alt_009-0")
#: The trials the same file calls very good.
SOURCE_VERY_GOOD = ("006-3", "014-2", "024-2", "_alt_008-0")
#: The same file's remarks on single trials (paraphrased).
SOURCE_REMARKS = {
    "003-1": "touches the pool floor before the arm starts",
    "004-1": "a joint reaches its limit; the vehicle wobbles",
    "005-1": "the arm follows its command poorly",
    "005-2": "a joint reaches its limit; the vehicle wobbles",
    "005-3": "wobbles before and after the motion (a joint at its limit)",
    "006-1": "the arm's own controller misses the end position",
    "006-2": "marked with question marks, no reason given",
    "006-4": "the arm's own controller ends at a wrong position",
    "007-0": "the arm's own controller ends at a wrong position",
    "012-0": "the arm speeds up midway; fits better than it should",
    "012-2": "two joints reach their limits",
    "015-0": "the arm speeds up midway",
    "015-1": "joints reach their limits",
    "016-0": "the arm speeds up midway and leaves its track",
    "016-1": "starts out of a wobble",
    "020-1": "a joint reaches its limit",
    "025-1": "starts out of a wobble; two joints reach their limits",
    "_alt_002-0": "the arm's own controller performs poorly",
}


def source_judgement(code: str) -> str:
    """The data set's authors' judgement of trial ``code`` in words ("" if none).

    Example: ``source_judgement("014-0") == "excluded"``.
    """
    words = []
    if code in SOURCE_EXCLUDED:
        words.append("excluded")
    if code in SOURCE_VERY_GOOD:
        words.append("very good")
    if code in SOURCE_REMARKS:
        words.append(SOURCE_REMARKS[code])
    return "; ".join(words)


#: A trial code: the data set's ``NNN-N`` (``_alt_NNN-N`` for its alternative set).
CODE_RE = re.compile(r"^(_alt_)?[0-9]{3}-[0-9]$")
#: Larger files are refused before they are read [bytes].
MAX_FILE_BYTES = 64 * 2**20
#: Fewer samples in a stream are refused.
MIN_SAMPLES = 10

JOINT_COLUMNS = ("axis_e_pos", "axis_d_pos", "axis_c_pos", "axis_b_pos")
IMU_QUAT_COLUMNS = ("w_ori", "x_ori", "y_ori", "z_ori")
IMU_RATE_COLUMNS = ("x_angvel", "y_angvel", "z_angvel")
MOCAP_POS_COLUMNS = ("x_pose", "y_pose", "z_pose")

#: The shipped file's arrays: name → (columns, dtype).
SHIPPED_ARRAYS = {
    "start_time": (0, np.float64),
    "joint_time": (1, np.float32),
    "joints": (4, np.float32),
    "imu_time": (1, np.float32),
    "imu_quat": (4, np.float32),
    "imu_rate": (3, np.float32),
    "mocap_time": (1, np.float32),
    "mocap_pos": (3, np.float32),
    "mocap_quat": (4, np.float32),
}


class DataError(ParameterError):
    """A trial's file is missing, garbled or inconsistent; the message names it."""


@dataclasses.dataclass(frozen=True)
class Trial:
    """One trial's measurements (the data set's time axis, seconds from its start).

    Attributes:
        code: the trial's code, e.g. ``"003-0"``.
        start_time: when the arm's commanded trajectory starts [s] (metadata).
        joint_time: (n,) joint-state times [s], increasing.
        joints: (n, 4) Reach axes e, d, c, b [rad] as recorded (base yaw, shoulder,
            elbow, wrist roll; :func:`hydroarm.hinsdale.config.joint_angles` maps them).
        imu_time: (m,) IMU times [s].
        imu_quat: (m, 4) the IMU's orientation (w, x, y, z), unit.
        imu_rate: (m, 3) the IMU's body rates [rad/s].
        mocap_time: (k,) motion-capture times [s].
        mocap_pos: (k, 3) position of the tracked body in the pool frame [m], z up.
        mocap_quat: (k, 4) its orientation (w, x, y, z), unit.
        source: where it was read from.
    """

    code: str
    start_time: float
    joint_time: np.ndarray
    joints: np.ndarray
    imu_time: np.ndarray
    imu_quat: np.ndarray
    imu_rate: np.ndarray
    mocap_time: np.ndarray
    mocap_pos: np.ndarray
    mocap_quat: np.ndarray
    source: str = ""

    @property
    def window(self) -> tuple[float, float]:
        """The span [s] every stream covers: from the latest first sample to the earliest last."""
        t0 = max(self.joint_time[0], self.imu_time[0], self.mocap_time[0])
        t1 = min(self.joint_time[-1], self.imu_time[-1], self.mocap_time[-1])
        return float(t0), float(t1)


def check_code(code: str) -> str:
    """``code`` if it is a trial code (``NNN-N``), else a DataError naming it."""
    if not isinstance(code, str) or not CODE_RE.match(code):
        raise DataError(f"trial code {code!r}: expected NNN-N, e.g. 003-0")
    return code


def original_files(folder: Path, code: str) -> dict[str, Path]:
    """The four files of trial ``code`` in the data set's own layout under ``folder``."""
    return {
        "joint_states": folder / f"traj{code}_joint_states.csv",
        "imu": folder / f"traj{code}_imu.csv",
        "mocap": folder / f"traj{code}_mocap.csv",
        "metadata": folder / f"metadata_{code}.yml",
    }


def _text(path: Path) -> str:
    if not path.is_file():
        raise DataError(f"{path}: no such file")
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise DataError(f"{path}: {size} bytes, more than the {MAX_FILE_BYTES} accepted")
    try:
        return path.read_text(encoding="utf-8")
    except (UnicodeDecodeError, OSError) as exc:
        raise DataError(f"{path}: not readable UTF-8 text ({exc.__class__.__name__})") from None


def read_csv(path: Path, columns: Sequence[str]) -> np.ndarray:
    """The columns ``time_secs`` and ``columns`` of a data-set CSV as an (n, 1 + len) array.

    Every row must have as many fields as the header and each used field must be a
    finite number; times must increase.
    """
    rows = csv.reader(_text(path).splitlines())
    header = next(rows, None)
    if not header:
        raise DataError(f"{path}: empty file, expected a header with time_secs")
    header = [h.strip() for h in header]
    wanted = ("time_secs", *columns)
    missing = [c for c in wanted if c not in header]
    if missing:
        raise DataError(f"{path}: no column {missing[0]!r} in the header")
    index = [header.index(c) for c in wanted]
    values = []
    for line, row in enumerate(rows, start=2):
        if not row:
            continue
        if len(row) != len(header):
            raise DataError(f"{path}: line {line} has {len(row)} fields, the header {len(header)}")
        try:
            values.append([float(row[i]) for i in index])
        except ValueError:
            bad = next(i for i in index if not _is_float(row[i]))
            raise DataError(
                f"{path}: line {line}, {header[bad]}: not a number: {row[bad]!r}"
            ) from None
    out = np.array(values, dtype=np.float64).reshape(-1, len(wanted))
    _check_stream(path, out[:, 0], out[:, 1:])
    return out


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _check_stream(path: Path | str, time: np.ndarray, values: np.ndarray) -> None:
    if time.shape[0] < MIN_SAMPLES:
        raise DataError(f"{path}: {time.shape[0]} samples, at least {MIN_SAMPLES} needed")
    if not (np.all(np.isfinite(time)) and np.all(np.isfinite(values))):
        raise DataError(f"{path}: a value is not finite (nan or inf)")
    if np.any(np.diff(time) <= 0.0):
        line = int(np.argmax(np.diff(time) <= 0.0)) + 3
        raise DataError(f"{path}: time_secs does not increase (line {line})")


def read_metadata(path: Path) -> float:
    """``start_time`` [s] from a trial's ``metadata_<code>.yml``.

    The files are one-line YAML mappings; this reads ``key: number`` lines (blank lines
    and ``#`` comments allowed) and refuses anything else, without a YAML library.
    """
    found: dict[str, float] = {}
    for line, text in enumerate(_text(path).splitlines(), start=1):
        text = text.split("#", 1)[0].strip()
        if not text or text == "---":
            continue
        match = re.fullmatch(r"([A-Za-z_][A-Za-z0-9_]*)\s*:\s*(\S+)", text)
        if match is None:
            raise DataError(f"{path}: line {line}: expected 'key: number', got {text!r}")
        key, value = match.groups()
        try:
            number = float(value)
        except ValueError:
            raise DataError(f"{path}: line {line}: {key} is not a number: {value!r}") from None
        if not math.isfinite(number):
            raise DataError(f"{path}: line {line}: {key} is not finite")
        if key in found:
            raise DataError(f"{path}: line {line}: {key} given twice")
        found[key] = number
    if "start_time" not in found:
        raise DataError(f"{path}: no start_time")
    return found["start_time"]


def _unit_quat(path: Path | str, quat: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(quat, axis=1)
    if np.any(np.abs(norm - 1.0) > 1e-3):
        line = int(np.argmax(np.abs(norm - 1.0) > 1e-3))
        raise DataError(f"{path}: quaternion of sample {line} has norm {norm[line]:.4g}, not 1")
    return quat / norm[:, None]


def read_original(folder: str | Path, code: str) -> Trial:
    """Trial ``code`` from the data set's own files in ``folder``.

    Raises:
        DataError: a file missing or garbled (the message names it).
    """
    check_code(code)
    files = original_files(Path(folder), code)
    js = read_csv(files["joint_states"], JOINT_COLUMNS)
    imu = read_csv(files["imu"], IMU_QUAT_COLUMNS + IMU_RATE_COLUMNS)
    mocap = read_csv(files["mocap"], MOCAP_POS_COLUMNS + ("w_ori", "x_ori", "y_ori", "z_ori"))
    trial = Trial(
        code=code,
        start_time=read_metadata(files["metadata"]),
        joint_time=js[:, 0],
        joints=js[:, 1:5],
        imu_time=imu[:, 0],
        imu_quat=_unit_quat(files["imu"], imu[:, 1:5]),
        imu_rate=imu[:, 5:8],
        mocap_time=mocap[:, 0],
        mocap_pos=mocap[:, 1:4],
        mocap_quat=_unit_quat(files["mocap"], mocap[:, 4:8]),
        source=str(files["joint_states"].parent),
    )
    _check_overlap(files["joint_states"].parent, trial)
    return trial


def _check_overlap(where: Path | str, trial: Trial) -> None:
    t0, t1 = trial.window
    if t1 - t0 < 1.0:
        raise DataError(
            f"{where}: trial {trial.code}: its joint, IMU and motion-capture records overlap "
            f"for {max(t1 - t0, 0.0):.2f} s, at least 1 s needed"
        )


def shipped_path(folder: str | Path, code: str) -> Path:
    """The shipped file of trial ``code`` in ``folder``."""
    return Path(folder) / f"{check_code(code)}.npz"


def write_shipped(trial: Trial, folder: str | Path) -> Path:
    """Write ``trial`` as ``folder/<code>.npz`` (compressed; float32: 4e-6 s at 36 s)."""
    path = shipped_path(folder, trial.code)
    arrays = {
        name: np.asarray(getattr(trial, name), dtype=dtype)
        for name, (_, dtype) in SHIPPED_ARRAYS.items()
    }
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez_compressed(fh, **arrays)
    return path


def read_shipped(path: str | Path, code: str | None = None) -> Trial:
    """A trial from its shipped ``.npz`` (no pickles; every array's shape and type checked)."""
    path = Path(path)
    code = check_code(path.stem if code is None else code)
    if not path.is_file():
        raise DataError(f"{path}: no such file")
    if path.stat().st_size > MAX_FILE_BYTES:
        raise DataError(f"{path}: larger than the {MAX_FILE_BYTES} bytes accepted")
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        raise DataError(f"{path}: not a readable .npz ({exc.__class__.__name__})") from None
    missing = [k for k in SHIPPED_ARRAYS if k not in arrays]
    if missing:
        raise DataError(f"{path}: no array {missing[0]!r}")
    values = {}
    for name, (cols, _) in SHIPPED_ARRAYS.items():
        a = arrays[name]
        if a.dtype.kind != "f":
            raise DataError(f"{path}: {name} has type {a.dtype}, expected floating point")
        shape_ok = a.ndim == 0 if cols == 0 else (a.ndim == 1 if cols == 1 else a.ndim == 2)
        if not shape_ok or (cols > 1 and a.shape[1] != cols):
            raise DataError(f"{path}: {name} has shape {a.shape}")
        values[name] = a.astype(np.float64)
    for stream, parts in (
        ("joint", ("joints",)),
        ("imu", ("imu_quat", "imu_rate")),
        ("mocap", ("mocap_pos", "mocap_quat")),
    ):
        time = values[f"{stream}_time"]
        for part in parts:
            if values[part].shape[0] != time.shape[0]:
                raise DataError(f"{path}: {part}: {values[part].shape[0]} rows, not {time.size}")
            _check_stream(f"{path}: {part}", time, values[part])
    if not math.isfinite(float(values["start_time"])):
        raise DataError(f"{path}: start_time is not finite")
    trial = Trial(
        code=code,
        start_time=float(values["start_time"]),
        joint_time=values["joint_time"],
        joints=values["joints"],
        imu_time=values["imu_time"],
        imu_quat=_unit_quat(path, values["imu_quat"]),
        imu_rate=values["imu_rate"],
        mocap_time=values["mocap_time"],
        mocap_pos=values["mocap_pos"],
        mocap_quat=_unit_quat(path, values["mocap_quat"]),
        source=str(path),
    )
    _check_overlap(path, trial)
    return trial


def read_trial(folder: str | Path, code: str) -> Trial:
    """Trial ``code`` from ``folder``: its original files if there, else its shipped ``.npz``."""
    folder = Path(folder)
    check_code(code)
    if not folder.is_dir():
        raise DataError(f"{folder}: no such folder")
    if original_files(folder, code)["joint_states"].exists():
        return read_original(folder, code)
    if shipped_path(folder, code).exists():
        return read_shipped(shipped_path(folder, code), code)
    raise DataError(
        f"{folder}: no trial {code} (neither traj{code}_joint_states.csv nor {code}.npz)"
    )


def available(folder: str | Path) -> list[str]:
    """The trial codes in ``folder`` (either form), sorted."""
    folder = Path(folder)
    codes = {p.stem for p in folder.glob("*.npz") if CODE_RE.match(p.stem)}
    for p in folder.glob("traj*_joint_states.csv"):
        code = p.name[len("traj") : -len("_joint_states.csv")]
        if CODE_RE.match(code):
            codes.add(code)
    return sorted(codes)


def shipped_folder() -> Path:
    """``data/hinsdale2023`` of the source tree (where the shipped trials are)."""
    return Path(__file__).resolve().parents[3] / "data" / "hinsdale2023"
