"""Run a UVMS task file's experiment: the schemes on the UVMS environment → files in a folder.

The vehicle's :class:`VehicleBase` for the one experiment run of any base,
:func:`hydroarm.experiment.run_base`.
``run(exp, schemes=..., out=DIR)`` writes

* ``metrics.json``: per scheme, the metrics of :func:`episode_metrics` (units in
  the names, and in :data:`UNITS`), with the task's settings as a task file;
* ``trajectory.npz``: per scheme (key prefix ``<scheme>_``, e.g. ``coordinated_``),
  every array of its :class:`~hydroarm.uvms.episode.UVMSEpisode`;
* ``tool_error.png``, ``vehicle.png``, ``thrust.png``, ``path_3d.png``
  (:mod:`hydroarm.uvms.plots`);
* optionally an MP4 video with the schemes side by side.

Outputs are checked before any episode runs and staged, then moved into place only
when all of them exist (:class:`hydroarm.outputs.Staging`). A diverged scheme is a
result: its finite part is measured and written, ``metrics.json`` says
``"status": "diverged"`` with the time and cause, and :func:`run` raises
:class:`hydroarm.experiment.RunDiverged` after writing.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from hydroarm import controllers
from hydroarm.episode import DivergedError
from hydroarm.experiment import TRANSIENT_CUTOFF, RunDiverged, run_base
from hydroarm.params import ParameterError
from hydroarm.taskfile import dumps
from hydroarm.uvms import plant as uplant
from hydroarm.uvms.config import SCHEMES, StationGains, UVMSExperiment, VehicleConfig
from hydroarm.uvms.episode import UVMSEpisode, run_episode
from hydroarm.uvms.params import Mount

__all__ = [
    "OUTPUT_FILES",
    "UNITS",
    "RunDiverged",
    "VehicleBase",
    "episode_metrics",
    "run",
    "transient_cutoff",
    "vehicle_toml",
]

#: The files :func:`run` writes into ``out``.
OUTPUT_FILES = ("metrics.json", "trajectory.npz", "tool_error.png", "vehicle.png")
OUTPUT_FILES += ("thrust.png", "path_3d.png")
#: Camera of the video: the world-fixed ``front`` view keeps the vehicle, the arm and
#: the desired path in the frame and shows the vehicle's drift from its station (the
#: ``chase`` camera follows the vehicle, hiding the drift, and crops the arm).
VIDEO_CAMERA = "front"
#: Video frames per simulated second (as the arm's runs: :func:`hydroarm.video.render_frames`).
VIDEO_FPS = 20.0

#: Metric name → what it is and its unit (the per-thruster RMS thrusts are
#: ``thrust_rms_<thruster>_N``, one per name of :data:`hydroarm.uvms.plant.THRUSTER_NAMES`).
UNITS = {
    "duration_s": "length of the measured record [s]",
    "tool_rms_m": "RMS of the tool's world error ‖p − p_des‖ over the run [m]",
    "tool_rms_after_cut_m": "the same after the transient cut-off (transient_cutoff_s) [m]",
    "tool_max_m": "largest tool error [m]",
    "tool_final_m": "tool error at the last sample [m]",
    "vehicle_pos_max_m": "largest distance of the vehicle's CO from its station [m]",
    "vehicle_pos_rms_m": "RMS of that distance [m]",
    "roll_max_deg": "largest |roll| of the vehicle [deg] (station: level, heading 0)",
    "pitch_max_deg": "largest |pitch| [deg]",
    "yaw_max_deg": "largest |yaw| [deg]",
    "thrust_total_mean_N": "mean over the run of Σ_i |f_i|, the delivered thrusts [N]",
    "thrust_rms_<thruster>_N": "RMS of each thruster's delivered thrust [N]",
    "thrust_saturated_fraction": "fraction of control periods whose allocation saturated [-]",
    "arm_torque_max_Nm": "largest |joint torque| applied to the arm [N·m]",
}


def transient_cutoff(exp: UVMSExperiment) -> float:
    """The cut-off [s] of the "after cut" metrics: 2 s, or half an episode shorter than 4 s."""
    return min(TRANSIENT_CUTOFF, 0.5 * exp.arm.env.duration)


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if len(x) else math.nan


def episode_metrics(ep: UVMSEpisode, t_cut: float) -> dict[str, float]:
    """The metrics of one episode (see :data:`UNITS`).

    Args:
        ep: the record (at least one sample).
        t_cut: start of the "after cut" window [s]; a record that ends before it has
            that metric over its second half.

    Returns:
        metric name → value, in the units of its name.
    """
    t = ep.time
    tool = np.linalg.norm(ep.p - ep.p_des, axis=1)
    if t[-1] < t_cut:
        t_cut = 0.5 * (t[0] + t[-1])
    drift = np.linalg.norm(ep.qpos[:, :3] - ep.station, axis=1)
    rpy = uplant.vehicle_attitude_deg(ep.qpos)
    res = {
        "duration_s": float(t[-1] - t[0]),
        "tool_rms_m": _rms(tool),
        "tool_rms_after_cut_m": _rms(tool[t >= t_cut]),
        "tool_max_m": float(tool.max()),
        "tool_final_m": float(tool[-1]),
        "vehicle_pos_max_m": float(drift.max()),
        "vehicle_pos_rms_m": _rms(drift),
        "roll_max_deg": float(np.abs(rpy[:, 0]).max()),
        "pitch_max_deg": float(np.abs(rpy[:, 1]).max()),
        "yaw_max_deg": float(np.abs(rpy[:, 2]).max()),
        "thrust_total_mean_N": float(np.abs(ep.thrust).sum(axis=1).mean()),
    }
    for i, name in enumerate(uplant.THRUSTER_NAMES[: ep.thrust.shape[1]]):
        res[f"thrust_rms_{name}_N"] = _rms(ep.thrust[:, i])
    sat = ep.thrust_saturated
    res["thrust_saturated_fraction"] = float(np.mean(sat)) if len(sat) else math.nan
    res["arm_torque_max_Nm"] = float(np.abs(ep.torque).max())
    return res


def vehicle_toml(vehicle: VehicleConfig) -> str:
    """The ``[vehicle]`` tables of a task file with every key of ``vehicle`` written out.

    Values are written as JSON, which for these (finite numbers, booleans, strings
    and lists of them) is TOML too.
    """
    lines = ["[vehicle]"]
    gains = []
    for key, value in vars(vehicle).items():
        if isinstance(value, StationGains | Mount):  # a table of its own
            gains += ["", f"[vehicle.{key}]"]
            gains += [f"{k} = {json.dumps(v)}" for k, v in vars(value).items()]
        elif value is not None:  # None: the default (the vehicle's mount for the arm)
            lines.append(f"{key} = {json.dumps(value)}")
    return "\n".join(lines + gains) + "\n"


def _check_schemes(exp: UVMSExperiment, schemes: Sequence[str] | None) -> tuple[str, ...]:
    chosen = exp.vehicle.schemes if schemes is None else tuple(schemes)
    unknown = [s for s in chosen if s not in SCHEMES]
    if not chosen or unknown:
        raise ParameterError(f"schemes must be some of {list(SCHEMES)}, got {list(chosen)}")
    return tuple(dict.fromkeys(chosen))


class VehicleBase:
    """The arm on a vehicle: each scheme's episode with one arm controller.

    The base of :func:`run` for :func:`hydroarm.experiment.run_base`.

    Args:
        exp: the parsed UVMS task file.
        controller: the arm's registered controller.
        schemes: which of :data:`hydroarm.uvms.config.SCHEMES` to run (default: the
            task file's ``[vehicle] schemes``), in this order.

    Raises:
        ParameterError: an unknown scheme or controller.
    """

    def __init__(
        self,
        exp: UVMSExperiment,
        controller: str = controllers.MRC,
        schemes: Sequence[str] | None = None,
    ) -> None:
        self.names = _check_schemes(exp, schemes)
        controllers.get(controller)
        self.exp = exp
        self.controller = controller
        self.env = exp.arm.env
        self.video_fps = VIDEO_FPS

    def path_points(self) -> np.ndarray:
        """The video's markers: the desired path in the world frame."""
        return _world_path(self.exp, self.names[0])

    def episode(
        self, name: str, progress: Callable[[int], None] | None, extra_spec_edits: tuple
    ) -> tuple[UVMSEpisode, object]:
        """Run episode ``name`` (see :meth:`hydroarm.experiment.Base.episode`)."""
        return run_episode(
            self.exp,
            name,
            controller=self.controller,
            progress=progress,
            extra_spec_edits=extra_spec_edits,
        )

    def metrics(self, episodes: dict[str, UVMSEpisode]) -> dict[str, dict[str, float]]:
        """Each episode's metrics (see :meth:`hydroarm.experiment.Base.metrics`)."""
        t_cut = transient_cutoff(self.exp)
        return {s: episode_metrics(ep, t_cut) if len(ep.time) else {} for s, ep in episodes.items()}

    def write(
        self,
        episodes: dict[str, UVMSEpisode],
        results: dict[str, dict[str, float]],
        diverged: dict[str, DivergedError],
        folder: Path,
    ) -> tuple[str, ...]:
        """Write the outputs into ``folder`` (see :meth:`hydroarm.experiment.Base.write`)."""
        _write_outputs(self.exp, self.controller, episodes, results, diverged, folder)
        return OUTPUT_FILES

    def video(
        self,
        episodes: dict[str, UVMSEpisode],
        models: dict,
        path: Path,
        progress: Callable[[int], None] | None,
    ) -> None:
        """Write the video (see :meth:`hydroarm.experiment.Base.video`)."""
        _write_video(episodes, models, self.controller, path, progress=progress)


def run(
    exp: UVMSExperiment,
    *,
    controller: str = controllers.MRC,
    schemes: Sequence[str] | None = None,
    out: str | os.PathLike[str] | None = None,
    video: str | os.PathLike[str] | None = None,
    progress: Callable[[int], None] | None = None,
) -> dict[str, dict[str, float]]:
    """Run each scheme on the UVMS task with the arm's ``controller``.

    The arm's run (:func:`hydroarm.experiment.run_base`) with a :class:`VehicleBase`.

    Args:
        exp: the parsed UVMS task file.
        controller: the arm's registered controller (default the MRC).
        schemes: which of :data:`hydroarm.uvms.config.SCHEMES` to run (default: the
            task file's ``[vehicle] schemes``), in this order.
        out: folder for metrics, trajectories and figures (None: write nothing); the
            run replaces the files of :data:`hydroarm.outputs.RUN_OUTPUTS` there as a
            set (an earlier run's figure this one does not draw is removed).
        video: MP4 path for a headless video (None: no video).
        progress: called with 1 per control period (and per video frame).

    Returns:
        scheme → metrics (:data:`UNITS`).

    Raises:
        ParameterError: an unknown scheme or controller (before any episode).
        WorkspaceError: the path or the initial point is out of the arm's reach
            (before any episode).
        OutputError: ``out`` or ``video`` cannot be written (before any episode).
        RunDiverged: an episode diverged (after the outputs, with the finite part
            of the diverged one, were written).
    """
    base = VehicleBase(exp, controller, schemes)
    return run_base(base, out=out, video=video, progress=progress)


def _world_path(exp: UVMSExperiment, scheme: str, n: int = 120) -> np.ndarray:
    """(n, 3) points of the tool's desired path in the world [m], for the video's markers.

    The markers go into the model before the episodes run, so the path is sampled
    from the task itself (:meth:`hydroarm.uvms.task.UVMSTask.world_reference`, the
    same function as the episodes' ``p_des``) at n instants over the duration.
    """
    from hydroarm.uvms.task import build_environment

    env, task = build_environment(exp, thrusters_on=scheme != "free_floating")
    try:
        times = np.linspace(0.0, exp.arm.env.duration, n)
        return np.array([task.world_reference(float(t))[0] for t in times])
    finally:
        env.close()


def _write_outputs(
    exp: UVMSExperiment,
    controller: str,
    episodes: dict[str, UVMSEpisode],
    results: dict[str, dict[str, float]],
    diverged: dict[str, DivergedError],
    staging: Path,
) -> None:
    from hydroarm.uvms import plots

    doc = {
        "task": exp.source,
        "status": "diverged" if diverged else "ok",
        "controller": controller,
        "transient_cutoff_s": transient_cutoff(exp),
        "units": UNITS,
        # a diverged scheme's metrics are those of its finite part (NaN → null)
        "schemes": {
            s: {k: v if math.isfinite(v) else None for k, v in res.items()}
            for s, res in results.items()
        },
        "diverged": {s: {"time_s": exc.time, "cause": exc.cause} for s, exc in diverged.items()},
        "settings": dumps(exp.arm) + "\n" + vehicle_toml(exp.vehicle),
    }
    (staging / "metrics.json").write_text(json.dumps(doc, indent=2) + "\n")
    arrays = {f"{s}_{k}": v for s, ep in episodes.items() for k, v in ep.arrays().items()}
    np.savez_compressed(staging / "trajectory.npz", **arrays)
    names = " vs ".join(plots.scheme_label(s) for s in episodes)
    title = f"{Path(exp.source).stem or 'uvms'}: {names} (arm: {controller})"
    plots.plot_tool_error(episodes, staging / "tool_error.png", title=title)
    plots.plot_vehicle(episodes, staging / "vehicle.png", title=title)
    plots.plot_thrust(episodes, staging / "thrust.png", title=title)
    plots.plot_path_3d(episodes, staging / "path_3d.png", title=title)


def _write_video(
    episodes: dict[str, UVMSEpisode],
    models: dict,
    controller: str,
    path: Path,
    *,
    progress: Callable[[int], None] | None,
) -> None:
    """Render each scheme into a pane (:data:`VIDEO_CAMERA`) and write them side by side.

    A pane shows the scene, the desired path (markers), the tool's trail, the
    current's arrow (of each frame's control period: the record's ``current``,
    constant or fluctuating) and an overlay of scheme, time and tool error; a
    diverged scheme's pane holds its last frame to the end.
    """
    from hydroarm import video
    from hydroarm.uvms import plots

    panes = [
        video.Pane(
            models[scheme],
            ep.time,
            ep.qpos,
            label=f"{plots.scheme_label(scheme)} ({controller})",
            colour=plots.scheme_rgb(scheme),
            tool=ep.p,
            desired=ep.p_des,
            current=ep.current if np.any(ep.current) else None,
            current_time=ep.control_time,
        )
        for scheme, ep in episodes.items()
    ]
    video.write_panes(path, panes, fps=VIDEO_FPS, camera=VIDEO_CAMERA, progress=progress)
