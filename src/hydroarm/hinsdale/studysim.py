"""The study's own simulation of its published configuration, replayed by hydroarm.

The Hinsdale study (``hkolano/UVMS-SysID-with-EAs`` @ 18d9b2f) simulated its trials with
its own model of the vehicle and arm, in RigidBodyDynamics.jl
(``src/julia-sim/MainPitchValidation.jl``, the configuration of
``MagicNumBlueROVHardware.jl`` and ``MagicNumAlpha.jl`` that
:mod:`hydroarm.hinsdale.config` reads), and saved thirteen of those simulations, the
``_alt_`` trials, as ``data/sim_trajs/<code>.csv``. Replaying such a simulated
trajectory with hydroarm's published configuration, the study's simulated joint angles
as the joint record and its simulated vehicle as the IMU and the motion capture,
compares two implementations of one model on the same inputs, with no measurement
involved: an independent check of hydroarm's reading of the configuration (its
statics, which axes the damping acts on (errata H1), its inertia (H4), the arm's
hydrodynamics) and of a different engine's dynamics.

The study's file, as ``MainPitchValidation.jl`` writes it (one row every 0.04 s):

- ``time_secs`` [s], the data set's clock (the simulation's own time less its 10 s of
  settling before the trajectory);
- ``qs1``, ``qs2``, ``qs3``: the vehicle's roll, pitch and yaw [rad], the Z-Y-X angles
  of its orientation (``RotZYX``'s ``theta3``, ``theta2``, ``theta1``);
- ``qs4`` … ``qs6``: the vehicle frame's origin in the world frame [m] (z up);
- ``qs7`` … ``qs10``: the joints base, shoulder, elbow and wrist [rad] in the URDF's
  convention (the record's axis e − 3.07, d, c, b − 2.879:
  :data:`hydroarm.hinsdale.config.JOINT_OFFSETS`);
- ``vs1`` … ``vs3``: the vehicle's angular velocity in its own frame [rad/s] (the
  first three of the floating joint's velocity, [ω; v]).

Read into a :class:`~hydroarm.hinsdale.data.Trial`: the joints as recorded axes, the
simulated attitude as both the IMU's and the motion capture's, the simulated body
rates as the IMU's, the simulated position as the motion capture's. The replay
(:func:`hydroarm.hinsdale.replay.replay`) then starts from the study's simulated state
and follows its joints. The study's mechanism enforces no joint limits (its controller
takes the wrist to −3.69 rad on ``_alt_001-2``, beyond the arm's ±2.88 rad), so the
plants here have theirs off (:func:`plants`); everything else is the published
configuration.
"""

from __future__ import annotations

import dataclasses
import functools
import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from hydroarm.hinsdale import config, data, model, replay, report
from hydroarm.hinsdale.config import Params

#: The study's columns read (besides ``time_secs``), in the order of the module docstring.
COLUMNS = (
    "qs1", "qs2", "qs3", "qs4", "qs5", "qs6", "qs7", "qs8", "qs9", "qs10", "vs1", "vs2", "vs3",
)  # fmt: skip
#: The configurations the check is also run with, to show what it resolves: the other
#: reading of the damping, and changes of the published configuration much smaller than
#: those the identification makes (rotational damping × 0.11, the centre of buoyancy
#: 4.7 mm higher).
SENSITIVITY = {
    "damping as named (errata H1)": Params(damping="as_named"),
    "rotational damping × 1.1": Params(rot_damping=1.1),
    "centre of buoyancy 1 mm higher": Params(cob_dz=0.001),
}


def shipped_folder() -> Path:
    """``data/hinsdale2023/study_sim`` (the study's thirteen simulations, shipped)."""
    return data.shipped_folder() / "study_sim"


def read_original(path: str | Path, code: str | None = None) -> data.Trial:
    """A trial from the study's simulation file ``<code>.csv`` (module docstring).

    Raises:
        DataError: the file missing or garbled (the message names it).
    """
    path = Path(path)
    code = data.check_code(path.stem if code is None else code)
    table = data.read_csv(path, COLUMNS)
    t = table[:, 0]
    rpy = table[:, 1:4]
    quat = Rotation.from_euler("ZYX", rpy[:, ::-1]).as_quat(scalar_first=True)
    joints = table[:, 7:11] + np.array(config.JOINT_OFFSETS)
    trial = data.Trial(
        code=code,
        start_time=float(t[0]),
        joint_time=t,
        joints=joints,
        imu_time=t,
        imu_quat=quat,
        imu_rate=table[:, 11:14],
        mocap_time=t,
        mocap_pos=table[:, 4:7],
        mocap_quat=quat,
        source=str(path),
    )
    if t[-1] - t[0] < 1.0:
        raise data.DataError(f"{path}: {t[-1] - t[0]:.2f} s of simulation, at least 1 s needed")
    return trial


def read(folder: str | Path, code: str) -> data.Trial:
    """Simulation ``code`` from ``folder``: the study's ``<code>.csv`` if there, else ``.npz``."""
    folder = Path(folder)
    data.check_code(code)
    if not folder.is_dir():
        raise data.DataError(f"{folder}: no such folder")
    if (folder / f"{code}.csv").is_file():
        return read_original(folder / f"{code}.csv", code)
    if data.shipped_path(folder, code).is_file():
        return data.read_shipped(data.shipped_path(folder, code), code)
    raise data.DataError(f"{folder}: no simulation {code} (neither {code}.csv nor {code}.npz)")


def available(folder: str | Path) -> list[str]:
    """The simulation codes in ``folder`` (either form), sorted."""
    folder = Path(folder)
    names = [p.stem for p in (*folder.glob("*.csv"), *folder.glob("*.npz"))]
    return sorted({n for n in names if data.CODE_RE.match(n)})


def plants(params: Params | None = None) -> dict[str, model.Plant]:
    """The published configuration's plant and its variants, the arm's joint limits off.

    The variants: :data:`~hydroarm.hinsdale.model.VARIANTS` and
    :data:`~hydroarm.hinsdale.model.STUDY_INERTIA` (the study's own inertias).

    Args:
        params: the configuration (default: the published one).
    """
    names = (*model.VARIANTS, model.STUDY_INERTIA)
    built = {v: model.build(params or Params(), v) for v in names}
    for p in built.values():
        p.model.jnt_limited[:] = 0
    return built


@dataclasses.dataclass(frozen=True)
class Check:
    """One simulation replayed by hydroarm.

    Attributes:
        code: the trial simulated.
        replay: hydroarm's replay; its ``imu`` is the study's simulated roll, pitch.
        metrics: :data:`~hydroarm.hinsdale.replay.METRICS` of hydroarm's published
            configuration against the study's simulation (deg, m).
        variants: ``dry_arm``, ``no_added_mass``, ``study_inertia`` (the study's own
            inertias) and each :data:`SENSITIVITY` entry → its metrics against the
            study's simulation.
        motion: how far the study's vehicle moves: the ``hold`` baseline's metrics
            (its initial attitude and position kept) against its simulation.
    """

    code: str
    replay: replay.Replay
    metrics: dict
    variants: dict
    motion: dict


def check(trial: data.Trial, built: dict[str, model.Plant],
          sensitivity: dict[str, model.Plant] | None = None) -> Check:  # fmt: skip
    """Replay one simulation with ``built`` (:func:`plants`) and ``sensitivity``'s plants."""
    r = replay.replay(trial, built["full"])
    names = ("dry_arm", "no_added_mass", model.STUDY_INERTIA)
    variants = {v: replay.scores(replay.replay(trial, built[v])) for v in names}
    for name, p in (sensitivity or {}).items():
        variants[name] = replay.scores(replay.replay(trial, p))
    return Check(trial.code, r, replay.scores(r), variants, replay.hold_scores(r))


def sensitivity_plants() -> dict[str, model.Plant]:
    """The :data:`SENSITIVITY` configurations' plants, joint limits off."""
    return {name: plants(p)["full"] for name, p in SENSITIVITY.items()}


def run(
    folder: str | Path,
    codes: Sequence[str],
    *,
    with_sensitivity: bool = True,
    progress: Callable[[str], None] | None = None,
) -> list[Check]:
    """Read every simulation of ``codes`` in ``folder`` first, then check each."""
    trials = [read(folder, c) for c in codes]
    built = plants()
    extra = sensitivity_plants() if with_sensitivity else None
    out = []
    for t in trials:
        out.append(check(t, built, extra))
        if progress is not None:
            progress(t.code)
    return out


def summary(checks: Sequence[Check]) -> dict:
    """Medians and maxima over ``checks`` of the roll and pitch RMSE (deg), each configuration."""
    keys = ("roll_rmse_deg", "pitch_rmse_deg")
    rows = {"published": [c.metrics for c in checks], "hold": [c.motion for c in checks]}
    for name in checks[0].variants if checks else ():
        rows[name] = [c.variants[name] for c in checks]
    return {
        name: {
            **{f"median_{k}": float(np.median([m[k] for m in ms])) for k in keys},
            **{f"max_{k}": float(np.max([m[k] for m in ms])) for k in keys},
        }
        for name, ms in rows.items()
    }


def to_json(checks: Sequence[Check], source: str) -> dict:
    """The ``crosscheck.json`` document: per simulation and in summary (NaN as null)."""

    def clean(d: dict) -> dict:
        return {k: (None if not np.isfinite(v) else float(v)) for k, v in d.items()}

    return {
        "trials": {
            c.code: {
                **clean(c.metrics),
                "variants": {name: clean(m) for name, m in c.variants.items()},
                "hold": clean(c.motion),
            }
            for c in checks
        },
        "summary": {name: clean(s) for name, s in summary(checks).items()},
        "settings": {
            "data": source,
            "compared": "hydroarm's published configuration (joint limits off) replaying the "
            "study's simulated trajectory, against the study's simulated roll, pitch and "
            "position at its samples",
            "timestep_s": model.TIMESTEP,
        },
    }


def table(checks: Sequence[Check]) -> str:
    """A Markdown table: per simulation, hydroarm against the study's simulation (deg, m)."""
    names = list(checks[0].variants) if checks else []
    head = (
        "| trial | roll RMSE [°] | pitch RMSE [°] | roll / pitch max [°] | position RMSE [m] | "
        + " | ".join(f"{n}: roll / pitch [°]" for n in names)
        + " | the vehicle's motion (`hold`): roll / pitch [°] |\n"
        + "| --- |"
        + " ---: |" * (5 + len(names))
        + "\n"
    )

    def pair(m: dict, kind: str = "rmse") -> str:
        return f"{m[f'roll_{kind}_deg']:.3f} / {m[f'pitch_{kind}_deg']:.3f}"

    rows = [
        f"| {c.code} | {c.metrics['roll_rmse_deg']:.3f} | {c.metrics['pitch_rmse_deg']:.3f} | "
        f"{pair(c.metrics, 'max_err')} | {c.metrics['position_rmse_m']:.3f} | "
        + " | ".join(pair(c.variants[n]) for n in names)
        + f" | {c.motion['roll_rmse_deg']:.2f} / {c.motion['pitch_rmse_deg']:.2f} |"
        for c in checks
    ]
    return head + "\n".join(rows) + "\n"


def figure(c: Check, path: Path) -> None:
    """The study's and hydroarm's roll and pitch of one simulation, and their difference."""
    r = c.replay
    t = r.time - r.time[0]

    def draw(axes: Any) -> str:
        for k, ax in enumerate(axes[:2]):
            ax.plot(t, np.degrees(r.imu[:, k]), color="k", lw=1.8, label="the study's simulation")
            ax.plot(t, np.degrees(r.sim[:, k]), color="tab:blue", lw=1.0, ls="--",
                    label="hydroarm")  # fmt: skip
        for k, name in enumerate(("roll", "pitch")):
            axes[2].plot(t, np.degrees(r.sim[:, k] - r.imu[:, k]), lw=1.0, label=name)
        axes[2].set_ylabel("hydroarm − study [°]")
        m = c.metrics
        return (
            f"The study's simulation {c.code} replayed by hydroarm: RMSE roll "
            f"{m['roll_rmse_deg']:.3f}°, pitch {m['pitch_rmse_deg']:.3f}°\n(the vehicle moves "
            f"{c.motion['roll_rmse_deg']:.1f}° in roll, {c.motion['pitch_rmse_deg']:.1f}° in "
            "pitch RMS from its start)"
        )

    report.replay_figure(path, draw)


def write_outputs(checks: Sequence[Check], out: str | Path, source: str) -> None:
    """``OUT/crosscheck.json``, ``OUT/table.md`` and ``OUT/<code>.png``, all or none."""
    doc = to_json(checks, source)
    texts = {"crosscheck.json": json.dumps(doc, indent=2, allow_nan=False) + "\n",
             "table.md": table(checks)}  # fmt: skip
    figures = {f"{c.code}.png": functools.partial(figure, c) for c in checks}
    report.write_staged(out, texts, figures)
