"""Figures: matplotlib with the Agg backend, written atomically as PNG."""

from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hydroarm.compare import Comparison  # noqa: E402
from hydroarm.outputs import atomic_path  # noqa: E402


def save(fig: matplotlib.figure.Figure, path: str | os.PathLike[str]) -> None:
    """Save ``fig`` to ``path`` atomically and close it."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, bbox_inches="tight")
    plt.close(fig)


def plot_comparison(comp: Comparison, path: str | os.PathLike[str]) -> None:
    """Joint angles of the analytic model and each plant mode, and their divergence."""
    modes = list(comp.plant)
    fig, axes = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    colours = {"paper": "tab:blue", "mujoco": "tab:orange", "none": "tab:green"}
    for j in range(3):
        ax = axes[j]
        ax.plot(comp.time, comp.analytic[:, j], "k-", lw=2.5, alpha=0.4, label="analytic (RK4)")
        for mode in modes:
            ax.plot(
                comp.time,
                comp.plant[mode][:, j],
                "--",
                color=colours.get(mode),
                lw=1.2,
                label=f"plant, {mode}",
            )
        ax.set_ylabel(f"θ{j + 1} [rad]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8, ncol=2)
    ax = axes[3]
    for mode in modes:
        div = np.maximum(comp.divergence(mode), 1e-17)
        ax.semilogy(comp.time, div, color=colours.get(mode), label=mode)
    ax.set_ylabel("max |q_plant − q_analytic| [rad]")
    ax.set_xlabel("time [s]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.suptitle("Open-loop: analytic model vs MuJoCo plant, same torque profile")
    save(fig, path)
