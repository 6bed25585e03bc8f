"""The UVMS stability report (docs/uvms_stability.md): the tables of :mod:`hydroarm.uvms.stability`.

``python -m hydroarm.reports.uvms_stability`` prints them as markdown, about a minute.
The analysis is the library's (:mod:`hydroarm.uvms.stability`); this module only
gathers its numbers for the station-line task and formats them.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np
import scipy

from hydroarm.uvms.config import UVMSExperiment
from hydroarm.uvms.stability import (
    DOFS,
    StationPlant,
    arm_inertia_ratios,
    coupled_loop,
    design,
    linearise_station,
    load_task,
    max_wrench,
    station_table,
)


def summary(exp: UVMSExperiment | None = None) -> dict[str, Any]:
    """Every number of the report, raw (see :func:`report_rows`, :func:`markdown`).

    Args:
        exp: the UVMS task (default :func:`load_task`).

    Returns:
        ``plant`` (:class:`StationPlant`), ``authority`` (:func:`max_wrench`),
        ``gains`` {law: the task's gains}, ``defaults`` {law: :func:`station_table`
        rows of the task's gains}, ``designs`` {law: (gains,
        rows)}, ``coupled`` {(label, law, delay): ρ of :func:`coupled_loop`}, ``arm``
        (:func:`arm_inertia_ratios`).
    """
    exp = load_task() if exp is None else exp
    plant = linearise_station(exp)
    task_gains = {"pid": exp.vehicle.pid, "model": exp.vehicle.model}
    out: dict[str, Any] = {"plant": plant, "authority": max_wrench(plant.allocator)}
    out["gains"] = task_gains
    out["defaults"] = {
        law: station_table(plant, task_gains[law], law=law) for law in ("pid", "model")
    }
    out["designs"] = {law: design(plant, law=law) for law in ("pid", "model")}
    coupled = {}
    for law in ("pid", "model"):
        for label, gains in (("task", task_gains[law]), ("design", out["designs"][law][0])):
            for delay in (0, 1):
                coupled[(label, law, delay)] = coupled_loop(
                    plant, gains, law=law, delay=delay
                ).radius
    out["coupled"] = coupled
    out["arm"] = arm_inertia_ratios(exp)
    return out


def _poles(poles: np.ndarray) -> str:
    def one(z: complex) -> str:
        if abs(z.imag) < 1e-9:
            return f"{z.real:.3f}"
        return f"{z.real:.3f}{'+' if z.imag > 0 else '−'}{abs(z.imag):.3f}j"

    return ", ".join(one(complex(z)) for z in poles if complex(z).imag >= -1e-9)


def _gains(g: Sequence[float]) -> str:
    return ", ".join(f"{x:.4g}" for x in g)


def _analysis_row(r: dict[str, Any]) -> list[str]:
    low = r["gain_margin_low"]
    gm = f"{low:.2f} … {r['gain_margin']:.2f}" if low > 0 else f"{r['gain_margin']:.2f}"
    return [
        r["dof"],
        _gains(r["gains"]),
        _poles(np.array(r["poles"])),
        f"{r['radius']:.4f}",
        gm,
        f"{r['phase_margin_deg']:.1f}° at {r['gain_crossover']:.2f}",
        f"{r['delay_margin']:.3f}",
        f"{r['bandwidth']:.2f}",
        f"{r['peak']:.1f} / {r['authority']:.1f} {'fits' if r['fits'] else 'NO'}",
        f"{r['radius_free']:.4f}",
        f"{r['radius_delayed']:.4f}",
    ]


ANALYSIS_HEADER = [
    "dof",
    "K_P, K_I, K_D",
    "closed-loop poles z (one of each pair)",
    "ρ",
    "gain margin",
    "phase margin [rad/s]",
    "delay margin [s]",
    "bandwidth [rad/s]",
    "step command / authority [N, N·m]",
    "ρ joints free",
    "ρ nav. 1 late",
]


def plant_table(plant: StationPlant, authority: np.ndarray) -> list[list[str]]:
    """Rows of the plant table: per dof m (held, free), d (full, vehicle), k and its parts."""
    rows = []
    for i, name in enumerate(DOFS):
        rot = i - 3
        rows.append(
            [
                name,
                f"{plant.mass[i, i]:.2f} / {plant.mass_free[i, i]:.2f}",
                f"{plant.damping[i, i]:.2f} / {plant.vehicle_damping[i]:.2f}",
                f"{plant.stiffness[i, i]:.2f}",
                f"{plant.restoring[rot, rot]:.2f}" if rot >= 0 else "0",
                f"{plant.munk[rot, rot]:.3f}" if rot >= 0 else "0",
                f"{plant.model_damping[i, i]:.2f} / {plant.model_stiffness[i, i]:.2f}",
                f"{plant.hold[i]:.2f}",
                f"+{authority[i, 0]:.1f} / −{authority[i, 1]:.1f}",
            ]
        )
    return rows


PLANT_HEADER = [
    "dof",
    "m held / free [kg, kg·m²]",
    "d full / vehicle [N·s/m, N·m·s/rad]",
    "k full [N/m, N·m/rad]",
    "restoring (Hessian)",
    "vehicle Munk (hand)",
    "model d̂ / k̂",
    "hold wrench [N, N·m]",
    "pure-dof authority",
]


def report_rows(data: dict[str, Any] | None = None) -> list[tuple[str, str]]:
    """(quantity, value) rows of the headline numbers, formatted (as :mod:`hydroarm.stability`).

    Args:
        data: the output of :func:`summary` (computed if None).
    """
    d = summary() if data is None else data
    rows: list[tuple[str, str]] = []
    p = d["plant"]
    rows.append(("W·BG at the trim pose [N·m/rad]", f"{p.weight_bg:.2f}"))
    rows.append(("current in the body frame [m/s]", ", ".join(f"{x:.3f}" for x in p.current)))
    for law in ("pid", "model"):
        for r in d["defaults"][law]:
            rows.append(
                (
                    f"task's gains, {law}, {r['dof']}",
                    f"ρ {r['radius']:.4f}, PM {r['phase_margin_deg']:.1f}°, "
                    f"GM {r['gain_margin']:.2f}",
                )
            )
    for law in ("pid", "model"):
        gains, drows = d["designs"][law]
        rows.append((f"recommended {law} K_P", _gains(gains.K_P)))
        rows.append((f"recommended {law} K_I", _gains(gains.K_I)))
        rows.append((f"recommended {law} K_D", _gains(gains.K_D)))
        for _, a in drows:
            rows.append(
                (
                    f"design, {law}, {a.dof}",
                    f"ρ {a.radius:.4f}, PM {a.margins.phase_margin_deg:.1f}°, "
                    f"GM {a.margins.gain_margin:.2f}, bandwidth {a.bandwidth:.2f} rad/s",
                )
            )
    for (label, law, delay), rho in d["coupled"].items():
        rows.append((f"coupled 6-dof ρ, {label}, {law}, navigation {delay} late", f"{rho:.4f}"))
    arm = d["arm"]
    lo, hi = arm["tolerated"]
    rows.append(("arm: tolerated plant/model inertia ratio", f"{lo:.2f} … {hi:.2f}"))
    rows.append(
        (
            "arm: eig(M_model⁻¹ M_eff) along the path, vehicle free",
            f"{arm['floating'].min():.2f} … {arm['floating'].max():.2f}",
        )
    )
    rows.append(("arm: the same at the trim pose", ", ".join(f"{x:.2f}" for x in arm["trim"])))
    rows.append(
        (
            "arm: eig(M_model⁻¹ M_aa) along the path, vehicle held",
            f"{arm['held'].min():.3f} … {arm['held'].max():.3f}",
        )
    )
    rows.append(
        (
            "arm: uncoordinated loop predicted",
            "stable" if arm["uncoordinated_stable"] else "unstable",
        )
    )
    rows.append(
        ("arm: coordinated loop predicted", "stable" if arm["coordinated_stable"] else "unstable")
    )
    return rows


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def markdown(data: dict[str, Any] | None = None) -> str:
    """The report's tables as markdown (``python -m hydroarm.reports.uvms_stability``)."""
    d = summary() if data is None else data
    p, out = d["plant"], []
    out.append(
        "Generated by `python -m hydroarm.reports.uvms_stability` with mujoco "
        f"{mujoco.__version__}, numpy {np.__version__}, scipy {scipy.__version__}.\n"
    )
    out.append(
        f"Station level at heading 0, arm at the trim pose q = "
        f"({', '.join(f'{x:.3f}' for x in p.pose)}) rad, current "
        f"({', '.join(f'{x:.3f}' for x in p.current)}) m/s (body frame), "
        f"T = {p.period} s, thruster lag {p.lag} s, W·BG = {p.weight_bg:.2f} N·m/rad.\n"
    )
    out.append("### The plant per dof\n")
    out.append(_table(PLANT_HEADER, plant_table(p, d["authority"])))
    labels = {"pid": "PID", "model": "model-based"}
    for law in ("pid", "model"):
        out.append(f"\n### {labels[law]} law, the task's gains (`[vehicle.{law}]`, the defaults)\n")
        out.append(_table(ANALYSIS_HEADER, [_analysis_row(r) for r in d["defaults"][law]]))
    for law in ("pid", "model"):
        gains, rows = d["designs"][law]
        out.append(f"\n### {labels[law]} law, the recommended gains\n")
        header = ["targets ω, r [rad/s], ζ", *ANALYSIS_HEADER]
        body = [
            [f"{w:.1f}, {r:.1f}, {z:.2f}", *_analysis_row(a.as_dict())] for (w, r, z), a in rows
        ]
        out.append(_table(header, body))
        out.append(
            f"\n`StationGains(K_P=({_gains(gains.K_P)}), K_I=({_gains(gains.K_I)}), "
            f"K_D=({_gains(gains.K_D)}))`"
        )
    out.append("\n### The coupled 6-dof loop (full M_vv, D, K)\n")
    body = [
        [label, labels[law], str(delay), f"{rho:.4f}"]
        for (label, law, delay), rho in d["coupled"].items()
    ]
    out.append(_table(["gains", "law", "navigation latency [samples]", "ρ"], body))
    out.append("\n### The arm's loop on the floating base\n")
    out.append(_table(["quantity", "value"], [list(r) for r in report_rows(d)[-6:]]))
    return "\n".join(out) + "\n"


def main(argv: Sequence[str] | None = None) -> None:
    """Print the report as markdown (``--help``: its usage; it takes no other argument)."""
    parser = argparse.ArgumentParser(
        prog="python -m hydroarm.reports.uvms_stability",
        description="Print the UVMS stability tables (docs/uvms_stability.md) as markdown.",
    )
    parser.parse_args(argv)
    print(markdown())


if __name__ == "__main__":
    main()
