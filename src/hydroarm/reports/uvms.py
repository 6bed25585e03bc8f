"""The UVMS report: the schemes compared on the station-keeping task, the free-floating run.

``python -m hydroarm.reports.uvms [--out docs/uvms_results.md] [--seeds 3]`` runs every
scheme of :data:`hydroarm.uvms.config.SCHEMES` on ``tasks/uvms_station_line.toml`` for
each seed (plant uncertainty and sensor noise drawn from it), and
``tasks/uvms_free_floating.toml`` once, and the schemes of
``tasks/uvms_alpha5_station_line.toml`` (the Alpha-class arm on the Hinsdale
configuration, issue 18) for each seed, and writes a markdown report of what it
measured: per scheme the tool's error in the world, the vehicle's drift from its
station and its attitude, the thrusters' effort; a scheme whose run diverged is
reported with the time and cause, its finite part measured. Every figure in the
report comes from this run; nothing is typed in.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

from hydroarm import outputs
from hydroarm.episode import DivergedError
from hydroarm.uvms import config, episode
from hydroarm.uvms.config import SCHEMES, UVMSExperiment
from hydroarm.uvms.experiment import episode_metrics, transient_cutoff

ROOT = Path(__file__).resolve().parents[3]
STATION_TASK = ROOT / "tasks" / "uvms_station_line.toml"
FREE_TASK = ROOT / "tasks" / "uvms_free_floating.toml"
ALPHA5_TASK = ROOT / "tasks" / "uvms_alpha5_station_line.toml"

#: A run whose tool error exceeds this [m] has lost the path (its state stays finite).
LOST = 0.25

#: The table's columns: metric, heading, format.
COLUMNS = (
    ("tool_rms_after_cut_m", "tool RMS after 2 s [cm]", 100.0),
    ("tool_max_m", "tool max [cm]", 100.0),
    ("tool_final_m", "tool final [cm]", 100.0),
    ("vehicle_pos_max_m", "drift max [cm]", 100.0),
    ("vehicle_pos_rms_m", "drift RMS [cm]", 100.0),
    ("roll_max_deg", "roll max [°]", 1.0),
    ("pitch_max_deg", "pitch max [°]", 1.0),
    ("yaw_max_deg", "yaw max [°]", 1.0),
    ("thrust_total_mean_N", "thrust sum, mean [N]", 1.0),
    ("thrust_saturated_fraction", "allocation saturated [%]", 100.0),
)


def with_seed(exp: UVMSExperiment, seed: int) -> UVMSExperiment:
    """``exp`` with the task's seed replaced."""
    env = dataclasses.replace(exp.arm.env, seed=seed)
    return dataclasses.replace(exp, arm=dataclasses.replace(exp.arm, env=env))


def measure(exp: UVMSExperiment, scheme: str) -> dict:
    """One episode's metrics, with ``status`` (ok / diverged at t: cause) and wall time."""
    start = time.perf_counter()
    try:
        ep, _ = episode.run_episode(exp, scheme)
        status = "ok"
    except DivergedError as exc:
        ep = exc.episode
        status = f"diverged at {exc.time:.1f} s ({exc.cause})"
    result = episode_metrics(ep, transient_cutoff(exp)) if ep is not None and len(ep.time) else {}
    # (free floating, the arm follows its base-frame path: the world error is the reaction)
    if status == "ok" and len(ep.time) and scheme != "free_floating":
        err = np.linalg.norm(ep.p - ep.p_des, axis=1)
        lost = np.flatnonzero(err > LOST)
        if lost.size:
            status = f"lost the path at {ep.time[lost[0]]:.1f} s (tool error > {LOST * 100:g} cm)"
    result["status"] = status
    result["wall_s"] = time.perf_counter() - start
    return result


def median_cell(values: list[float], scale: float) -> str:
    """A table cell: the median (worst) of the finite values times ``scale``, "–" if none."""
    finite = [v * scale for v in values if math.isfinite(v)]
    if not finite:
        return "–"
    if len(finite) == 1:
        return f"{finite[0]:.1f}"
    return f"{statistics.median(finite):.1f} ({max(finite):.1f})"


def station_table(runs: dict[str, list[dict]]) -> list[str]:
    """Markdown rows: per scheme, the median (worst) over seeds of each column."""
    head = "| scheme | runs | " + " | ".join(h for _, h, _ in COLUMNS) + " |"
    rows = [head, "| --- | --- |" + " ---: |" * len(COLUMNS)]
    for scheme, results in runs.items():
        ok = sum(r["status"] == "ok" for r in results)  # finite and on the path
        cells = [median_cell([r.get(k, math.nan) for r in results], s) for k, _, s in COLUMNS]
        rows.append(f"| {scheme} | {ok}/{len(results)} ok | " + " | ".join(cells) + " |")
    return rows


def run_schemes(
    exp: UVMSExperiment, schemes: tuple[str, ...], seeds: int, *, progress: bool
) -> dict[str, list[dict]]:
    """Each scheme's :func:`measure` for seeds 0 … seeds − 1."""
    runs: dict[str, list[dict]] = {s: [] for s in schemes}
    for scheme in runs:
        for seed in range(seeds):
            res = measure(with_seed(exp, seed), scheme)
            runs[scheme].append(res)
            if progress:
                print(
                    f"{Path(exp.source).stem} {scheme} seed {seed}: {res['status']}, "
                    f"{res['wall_s']:.0f} s",
                    file=sys.stderr,
                )
    return runs


def status_lines(runs: dict[str, list[dict]]) -> list[str]:
    """One bullet per scheme: what it is, and each run that was not ok."""
    lines = []
    for scheme, results in runs.items():
        bad = [f"seed {i}: {r['status']}" for i, r in enumerate(results) if r["status"] != "ok"]
        lines.append(f"- **{scheme}** ({SCHEMES[scheme]}): " + ("; ".join(bad) or "every run ok"))
    return lines


def task_name(exp: UVMSExperiment) -> str:
    """The task file's path, relative to the repository where it is in it."""
    path = Path(exp.source).resolve()
    return path.relative_to(ROOT).as_posix() if path.is_relative_to(ROOT) else str(path)


def with_thrusters(exp: UVMSExperiment, model: str) -> UVMSExperiment:
    """``exp`` with ``[vehicle] thruster_model`` replaced."""
    return dataclasses.replace(exp, vehicle=dataclasses.replace(exp.vehicle, thruster_model=model))


def thruster_section(
    tasks: list[tuple[UVMSExperiment, dict[str, list[dict]]]],
    seeds: int,
    *,
    progress: bool = True,
    model: str = "article",
) -> list[str]:
    """Each task's schemes run again with the article's thrusters, beside the shipped runs.

    Args:
        tasks: (the task as shipped, its runs by scheme) for each task compared.
        seeds: seeds 0 … seeds − 1, as the shipped runs.
        progress: print each run's status to stderr.
        model: the thruster model compared with the shipped one.

    Returns:
        Markdown lines: one table per task (each scheme with either thruster model) and
        a line per task saying what changed.
    """
    lines = [
        "## The thrusters: the T200 datasheet model (shipped) against "
        f'`thruster_model = "{model}"`',
        "",
        "The same tasks, seeds and gains (designed for the T200 model), the thrusters "
        f'replaced by `[vehicle] thruster_model = "{model}"` (von Benzon et al.\'s '
        "third-order response, ±30.6 N against the T200's 51.5 / −40.2 N: docs/uvms.md). "
        "Columns as above.",
        "",
    ]
    for exp, shipped in tasks:
        other = run_schemes(with_thrusters(exp, model), tuple(shipped), seeds, progress=progress)
        rows: dict[str, list[dict]] = {}
        for scheme in shipped:
            rows[f"{scheme}, {exp.vehicle.thruster_model}"] = shipped[scheme]
            rows[f"{scheme}, {model}"] = other[scheme]
        said = []
        for scheme in shipped:
            pair = (shipped[scheme], other[scheme])
            ok = [sum(r["status"] == "ok" for r in runs) for runs in pair]
            sat = [
                statistics.median(r.get("thrust_saturated_fraction", math.nan) for r in runs) * 100
                for runs in pair
            ]
            said.append(
                f"{scheme} {ok[0]}/{seeds} → {ok[1]}/{seeds} runs ok, allocation saturated "
                f"{sat[0]:.0f} → {sat[1]:.0f} % (medians)"
            )
        lines += [
            f"`{task_name(exp)}`:",
            "",
            *station_table(rows),
            "",
            f"- {exp.vehicle.thruster_model} → {model}: " + "; ".join(said) + ".",
            "",
        ]
    return lines


def alpha5_section(
    seeds: int, *, progress: bool = True, runs: dict[str, list[dict]] | None = None
) -> list[str]:
    """The Alpha-class arm on the Hinsdale configuration (issue 18 item 6): markdown lines.

    ``runs``: the task's runs by scheme if made already (else they are run here).
    """
    from hydroarm.uvms.stability import arm_inertia_ratios

    exp = config.load(ALPHA5_TASK)
    if runs is None:
        runs = run_schemes(exp, exp.vehicle.schemes, seeds, progress=progress)
    env, cur = exp.arm.env, exp.arm.env.current
    ratios = arm_inertia_ratios(exp)
    low, high = ratios["tolerated"]
    floating = ratios["floating"]
    stable = ratios["uncoordinated_stable"]

    def median(scheme: str, key: str) -> float:
        return statistics.median(r.get(key, math.nan) for r in runs.get(scheme, [{}]))

    pair = "uncoordinated" in runs and "coordinated" in runs
    return [
        "## The Alpha-class arm on the Hinsdale BlueROV2 Heavy",
        "",
        f"`tasks/uvms_alpha5_station_line.toml`: the `{exp.vehicle.name}` vehicle (the "
        "Hinsdale 2023 configuration's rigid body and its own trim, weights, DVL and "
        "foams, no added foam; [vB22]'s hull hydrodynamics) holds station while the "
        f"`{env.arm}` arm ({env.n} joints, at the study's mount) tracks "
        f"tasks/alpha5/line_disturbed.toml's line ({env.duration:g} s) with a "
        f"{env.payload:g} kg payload its model knows, in a {cur.speed:g} m/s current at "
        f"{cur.sideslip:g}° side slip; {env.uncertainty * 100:g} % uncertainty of the "
        f"arm's parameters, its sensor noise, {env.control_period * 1000:g} ms joint "
        f"control; the vehicle's navigation at {exp.vehicle.navigation_period:g} s with "
        f"noise; station gains designed for this system (the file); seeds 0–{seeds - 1}. "
        "Columns as above.",
        "",
        *station_table(runs),
        "",
        *status_lines(runs),
        "",
        "The floating-base inertia ratio (eigenvalues of M_model⁻¹ M_eff along the path: "
        "the fixed-base model against the joints' inertia with the vehicle free) is "
        f"{floating.min():.2f}–{floating.max():.2f}; the arm's working design tolerates "
        f"{low:.2f}–{high:.2f} at this loop's rates, so the uncoordinated arm loop is "
        + ("inside it and stays stable" if stable else "outside it and can fail")
        + " (for the paper's arm on its trimmed vehicle it is outside: docs/uvms.md).",
        "",
        *(
            [
                "Largest |roll| and |pitch| (medians): uncoordinated "
                f"{median('uncoordinated', 'roll_max_deg'):.1f}° and "
                f"{median('uncoordinated', 'pitch_max_deg'):.1f}°, coordinated "
                f"{median('coordinated', 'roll_max_deg'):.1f}° and "
                f"{median('coordinated', 'pitch_max_deg'):.1f}°; largest |yaw| "
                f"{median('uncoordinated', 'yaw_max_deg'):.1f}° against "
                f"{median('coordinated', 'yaw_max_deg'):.1f}°. The uncoordinated arm follows "
                "its path in its own frame: the vehicle's tilt under the arm's and the "
                "payload's moment, which its PID only integrates away, is what carries the "
                "tool off the world path (the tool max); the coordinated law feeds that "
                "moment forward and the arm re-targets from the measured pose.",
                "",
            ]
            if pair
            else []
        ),
        "Wall time per episode: "
        + ", ".join(
            f"{s} {statistics.median([r['wall_s'] for r in rs]):.0f} s" for s, rs in runs.items()
        )
        + ".",
        "",
    ]


def report(seeds: int, *, progress: bool = True, alpha5_only: bool = False) -> str:
    """Run everything and return the markdown text (``alpha5_only``: that section alone)."""
    alpha5 = config.load(ALPHA5_TASK)
    alpha5_runs = run_schemes(alpha5, alpha5.vehicle.schemes, seeds, progress=progress)
    if alpha5_only:
        return "\n".join(
            [
                *alpha5_section(seeds, runs=alpha5_runs),
                *thruster_section([(alpha5, alpha5_runs)], seeds, progress=progress),
            ]
        )
    station = config.load(STATION_TASK)
    schemes = tuple(s for s in SCHEMES if s != "free_floating")
    runs = run_schemes(station, schemes, seeds, progress=progress)
    free = config.load(FREE_TASK)
    free_res = measure(free, "free_floating")
    env = station.arm.env
    cur = env.current
    lines = [
        "# Vehicle–manipulator system: measured results",
        "",
        "Written by `python -m hydroarm.reports.uvms` (`make uvms-report`) from the runs "
        f"listed; mujoco {mujoco.__version__}. Design, models and findings: "
        "[uvms.md](uvms.md); stability analysis: [uvms_stability.md](uvms_stability.md).",
        "",
        "## Station keeping while the arm tracks the line",
        "",
        f"`tasks/uvms_station_line.toml`: the paper's line ({env.duration:g} s) with a "
        f"{env.payload:g} kg payload, {cur.speed:g} m/s current at {cur.sideslip:g}° "
        f"side slip, {env.uncertainty * 100:g} % uncertainty of the arm's parameters, "
        "the arm's sensor noise and latency, the vehicle's navigation at "
        f"{station.vehicle.navigation_period:g} s with noise; seeds 0–{seeds - 1}. "
        "Each cell: median over the seeds (worst in brackets); a diverged run is "
        "measured over its finite part. Tool error: ‖p − p_des‖ in the world, p_des "
        "the path seen from the station. Drift: the vehicle's distance from its station. "
        "Thrust sum: the eight thrusters' |force| summed, averaged over the run.",
        "",
        *station_table(runs),
        "",
    ]
    lines += status_lines(runs)
    lines += [
        "",
        "## Free floating: the arm's reaction moves the vehicle",
        "",
        "`tasks/uvms_free_floating.toml`: thrusters off, no current; the arm tracks the "
        "line in its base frame on its floating-base model. The vehicle's motion is the "
        "reaction to the arm's.",
        "",
        *station_table({"free_floating": [free_res]}),
        "",
        f"- status: {free_res['status']}",
        "",
        "Wall time per 10 s episode: "
        + ", ".join(
            f"{s} {statistics.median([r['wall_s'] for r in rs]):.0f} s" for s, rs in runs.items()
        )
        + f"; free floating {free_res['wall_s']:.0f} s.",
        "",
        *alpha5_section(seeds, runs=alpha5_runs),
        *thruster_section([(station, runs), (alpha5, alpha5_runs)], seeds, progress=progress),
    ]
    return "\n".join(lines).rstrip("\n") + "\n"


def main(argv: list[str] | None = None) -> int:
    """Write the report; 0 on success, 2 on a bad argument."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(ROOT / "docs" / "uvms_results.md"))
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument(
        "--alpha5-only",
        action="store_true",
        help="write only the section of the Alpha-class arm on the Hinsdale vehicle",
    )
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error("--seeds must be >= 1")
    try:
        outputs.check_file(args.out, "out", (".md",))
    except outputs.OutputError as exc:
        parser.error(str(exc))
    text = report(args.seeds, alpha5_only=args.alpha5_only)
    with outputs.atomic_path(args.out) as tmp:
        Path(tmp).write_text(text)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    raise SystemExit(main())
