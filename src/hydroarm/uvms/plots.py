"""Figures of UVMS runs: tool error, vehicle drift, thrust, the tool's path in the world.

Each function takes scheme → :class:`~hydroarm.uvms.episode.UVMSEpisode` and draws
every scheme on one figure in its colour (:data:`SCHEME_STYLE`); the figures are
written with :func:`hydroarm.plots.save` (Agg backend, atomic PNG), in the arm's
figures' style. A record without samples (a scheme that diverged at once) is named on
the figure (:func:`hydroarm.plots.note_empty`).
"""

from __future__ import annotations

import os

import matplotlib
import numpy as np

from hydroarm.plots import note_empty, path_3d_axes, plt, save
from hydroarm.uvms import plant as uplant

#: Scheme → (matplotlib colour, legend label).
SCHEME_STYLE = {
    "uncoordinated": ("tab:orange", "uncoordinated"),
    "arm_coordinated": ("tab:purple", "arm coordinated"),
    "coordinated": ("tab:blue", "coordinated"),
    "free_floating": ("tab:green", "free floating"),
}


def scheme_style(name: str) -> tuple[str, str]:
    """(colour, label) of scheme ``name``; an unknown one is grey under its own name."""
    return SCHEME_STYLE.get(name, ("tab:gray", name))


def scheme_label(name: str) -> str:
    """The legend label of scheme ``name``."""
    return scheme_style(name)[1]


def scheme_rgb(name: str) -> tuple[int, int, int]:
    """The figures' colour of scheme ``name`` as 8-bit RGB (for video panes)."""
    r, g, b = matplotlib.colors.to_rgb(scheme_style(name)[0])
    return (round(255 * r), round(255 * g), round(255 * b))


def _finish(axes: np.ndarray, fig: matplotlib.figure.Figure, title: str) -> None:
    for ax in np.ravel(axes):
        ax.axhline(0.0, color="k", lw=0.5)
        ax.grid(alpha=0.3)
    np.ravel(axes)[0].legend(fontsize=8)
    fig.suptitle(title)


def plot_tool_error(episodes: dict, path: str | os.PathLike[str], *, title: str) -> None:
    """The tool's world error: ‖p − p_des‖ and its x, y, z components against time [m]."""
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    for name, ep in episodes.items():
        colour, label = scheme_style(name)
        err = ep.p_des - ep.p
        axes[0].plot(ep.time, np.linalg.norm(err, axis=1), color=colour, label=label)
        for j in range(3):
            axes[j + 1].plot(ep.time, err[:, j], color=colour, label=label)
    axes[0].set_ylabel("‖p_des − p‖ [m]")
    for j, axis in enumerate("xyz"):
        axes[j + 1].set_ylabel(f"{axis} error [m]")
    axes[-1].set_xlabel("time [s]")
    _finish(axes, fig, f"{title}\ntool error in the world")
    note_empty(fig, episodes, scheme_style)
    save(fig, path)


def plot_vehicle(episodes: dict, path: str | os.PathLike[str], *, title: str) -> None:
    """The vehicle's drift: position error from the station [m] and roll, pitch, yaw [deg]."""
    fig, axes = plt.subplots(3, 2, figsize=(11, 8), sharex=True)
    for name, ep in episodes.items():
        colour, label = scheme_style(name)
        drift = ep.qpos[:, :3] - ep.station
        rpy = uplant.vehicle_attitude_deg(ep.qpos)
        for j in range(3):
            axes[j, 0].plot(ep.time, drift[:, j], color=colour, label=label)
            axes[j, 1].plot(ep.time, rpy[:, j], color=colour, label=label)
    for j, (axis, angle) in enumerate(zip("xyz", ("roll", "pitch", "yaw"), strict=True)):
        axes[j, 0].set_ylabel(f"{axis} − station [m]")
        axes[j, 1].set_ylabel(f"{angle} [deg]")
    axes[0, 0].set_title("vehicle position error (CO, world)")
    axes[0, 1].set_title("vehicle attitude (Z-Y-X Euler angles)")
    axes[2, 0].set_xlabel("time [s]")
    axes[2, 1].set_xlabel("time [s]")
    _finish(axes, fig, title)
    note_empty(fig, episodes, scheme_style)
    save(fig, path)


def plot_thrust(episodes: dict, path: str | os.PathLike[str], *, title: str) -> None:
    """Each thruster's delivered thrust per scheme [N], and the total Σ|f_i| [N]."""
    n = len(episodes)
    fig, axes = plt.subplots(n + 1, 1, figsize=(9, 2.6 * (n + 1)), sharex=True, squeeze=False)
    axes = axes[:, 0]
    cmap = plt.get_cmap("tab10")
    for ax, (name, ep) in zip(axes, episodes.items(), strict=False):
        for i in range(ep.thrust.shape[1]):
            ax.plot(ep.time, ep.thrust[:, i], color=cmap(i), lw=1.0, label=uplant.THRUSTER_NAMES[i])
        ax.set_ylabel(f"{scheme_label(name)}\nthrust [N]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=4, loc="upper right")
    total = axes[-1]
    for name, ep in episodes.items():
        colour, label = scheme_style(name)
        total.plot(ep.time, np.abs(ep.thrust).sum(axis=1), color=colour, label=label)
    total.set_ylabel("Σ|f_i| [N]")
    total.set_xlabel("time [s]")
    total.grid(alpha=0.3)
    total.legend(fontsize=8)
    fig.suptitle(f"{title}\nthrusters (delivered)")
    note_empty(fig, episodes, scheme_style)
    save(fig, path)


def plot_path_3d(episodes: dict, path: str | os.PathLike[str], *, title: str) -> None:
    """The tool's path and the desired path in the world, and the vehicle's CO (dotted) [m]."""
    fig, ax = path_3d_axes(episodes, scheme_style, tool_label="tool, {label}")
    first = next(iter(episodes.values()))
    for name, ep in episodes.items():
        colour, label = scheme_style(name)
        ax.plot(*ep.qpos[:, :3].T, ":", color=colour, lw=1.2, label=f"vehicle CO, {label}")
    ax.scatter(*first.station, color="k", marker="x", s=30, label="station")
    # equal scales on the three axes: the world's distances as they are
    pts = np.vstack(
        [first.p_des, first.station[None]]
        + [np.vstack([ep.p, ep.qpos[:, :3]]) for ep in episodes.values()]
    )
    ax.set_box_aspect(np.maximum(np.ptp(pts, axis=0), 0.05 * np.ptp(pts, axis=0).max() + 1e-9))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(fontsize=7)
    fig.suptitle(f"{title}\nworld frame")
    save(fig, path)
