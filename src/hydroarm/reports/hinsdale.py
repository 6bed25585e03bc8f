"""docs/validation.md: the Hinsdale 2023 replays, published and identified (``make validate``).

``python -m hydroarm.reports.hinsdale --out docs/validation.md`` replays the shipped
trials with :mod:`hydroarm.hinsdale.report` and writes the page; a generator, apart
from the library (nothing but the CLI and ``make validate`` runs it).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence

import numpy as np
from tqdm import tqdm

from hydroarm import outputs
from hydroarm.hinsdale import config, data, identify, model, replay, studysim
from hydroarm.hinsdale.config import Params
from hydroarm.hinsdale.report import (
    BASELINES,
    TrialResult,
    fmt,
    median,
    table,
    validate,
    write_outputs,
)

# --- docs/validation.md -----------------------------------------------------------------


def _params_table(params: Params, confidence: dict | None = None) -> str:
    rows = [
        "| parameter | set | value | ± 1σ | unit | bounds | meaning |",
        "| --- | --- | ---: | ---: | --- | --- | --- |",
    ]
    for f in config.PARAMETERS:
        sd = confidence.get(f) if confidence else None
        sd = "–" if sd is None or not math.isfinite(sd) else f"{sd:.3g}"
        low, high = config.BOUNDS[f]
        kind = "attitude" if f in config.FITTED else "heave"
        rows.append(
            f"| `{f}` | {kind} | {getattr(params, f):.4g} | {sd} | {config.UNITS[f] or '–'} | "
            f"[{low:g}, {high:g}] | {config.MEANINGS[f]} |"
        )
    return "\n".join(rows) + "\n"


def beats_hold(r: TrialResult) -> bool:
    """Whether the model's roll and pitch RMSE are both below the ``hold`` baseline's."""
    h = r.baselines["hold"]
    return all(r.metrics[k] < h[k] for k in ("roll_rmse_deg", "pitch_rmse_deg"))


def medians(results: Sequence[TrialResult], codes: Sequence[str]) -> dict:
    """Medians over the trials of ``codes`` (metrics, baselines, floor; counts).

    The metrics', each baseline's and the floor's roll and pitch RMSE medians, with
    ``beats_hold`` (on how many trials the model beats it) and ``n`` (how many trials).
    """
    sel = [r for r in results if r.code in codes]
    med = {k: median([r.metrics[k] for r in sel]) for k in replay.METRICS}
    for b in BASELINES:
        for k in ("roll_rmse_deg", "pitch_rmse_deg"):
            med[f"{b}_{k}"] = median([r.baselines[b][k] for r in sel])
    med["floor_roll"] = median([r.floor["roll_rmse_deg"] for r in sel])
    med["floor_pitch"] = median([r.floor["pitch_rmse_deg"] for r in sel])
    med["beats_hold"] = sum(1 for r in sel if beats_hold(r))
    med["n"] = len(sel)
    return med


def config_table() -> str:
    """The configuration as the model uses it, each number with its source (Markdown)."""
    src = "`MagicNumBlueROVHardware.jl`"
    rows = [
        "| quantity | value | source (`hkolano/UVMS-SysID-with-EAs` @ 18d9b2f) |",
        "| --- | --- | --- |",
    ]
    for f in config.FORCES:
        kind = "buoyancy" if f.force > 0 else "weight in water"
        rows.append(
            f"| {f.name}: {kind} at (x, y, z) | {abs(f.force):.4g} N at "
            f"({', '.join(f'{c:g}' for c in f.point)}) m | {src} {f.source.split(' ', 1)[1]} |"
        )
    base = config.DENSITY * config.ARMBASE_VOLUME * config.GRAVITY
    damping = config.DAMPING_AS_RUN
    rows += [
        f"| arm base: buoyancy at mount + (−0.075, −0.006, −0.003) m | {base:.4g} N "
        "(0.202 L) | `MagicNumAlpha.jl` `link_volumes`, `com_vec_dict['armbase']` |",
        f"| arm mount (base link origin, axes parallel) | ({', '.join(map(str, config.MOUNT))})"
        " m | URDF joint `arm_to_vehicle` |",
        f"| rigid mass; its centre | {config.RIGID_MASS} kg; (0, 0, −0.02) m | URDF comment "
        "'measured hardware mass minus alpha mass'; `vehicle_frame` inertial origin |",
        "| rigid inertia (box of the rigid mass) | "
        + ", ".join(f"{v:.4f}" for v in config.rigid_inertia())
        + " kg·m² | URDF/MNH comment's box xd, yd, zd = 0.4571, 0.3381, 0.127 m (errata H4) |",
        "| added mass x, y, z; added inertia | 5.5, 12.7, 14.57 kg; "
        + ", ".join(f"{v:.4f}" for v in config.added_inertia())
        + " kg·m² | URDF comment; URDF inertia 0.228, 0.381, 0.4185 less the rigid box (H4) |",
        f"| damping, translation: linear; quadratic | {damping['linear'][0]} N·s/m; "
        f"{damping['quadratic'][0]} N·s²/m² (each axis) | {src} `d_lin_coeffs[4:6]`, "
        "`d_nonlin_coeffs[4:6]` on v (errata H1) |",
        "| damping, rotation: linear; quadratic | 4.03, 6.22, 5.18 N·m·s; 18.18, 21.66, "
        f"36.99 N·m·s² | {src} `d_lin_coeffs[1:3]`, `d_nonlin_coeffs[1:3]` on ω (H1) |",
        "| joints from the record | base = axis e − 3.07, shoulder = d, elbow = c, wrist = "
        "b − 2.879 rad; jaw fixed | `MainPitchValidation.jl` `set_configuration!` |",
        "| the arm | `alpha5` (masses, centres, volumes, drag from `MagicNumAlpha.jl`) | "
        "models/README.md |",
        f"| water density; gravity | {config.DENSITY:g} kg/m³; {config.GRAVITY} m/s² | "
        "`ConstMagicNums.jl` `rho`; the files' `× 9.81` |",
    ]
    return "\n".join(rows) + "\n"


def markdown(published: Sequence[TrialResult], identified: Sequence[TrialResult] | None,
             params: Params, confidence: dict | None, fit_text: str,
             as_named: tuple[float, float] | None = None, *,
             attitude_only: Sequence[TrialResult] | None = None, heave: str = "",
             hold: str = "", forced_test: Sequence[str] = (), study: str = "") -> str:  # fmt: skip
    """The text of docs/validation.md from the published and identified replays.

    ``identified``: the replays with the whole identified table (attitude and heave
    sets, ``validate --heave``); ``attitude_only``: with its attitude set alone
    (:func:`~hydroarm.hinsdale.config.attitude_set_only`, ``validate``'s default);
    ``heave``: :func:`heave_text`; ``hold``: :func:`hold_mechanism`; ``study``:
    :func:`study_note`.
    """
    test, train = data.TEST, data.TRAINING
    pub_test = medians(published, test)
    worst = [float(np.degrees(np.nanmax(r.replay.joint_rmse))) for r in published]
    track = (max(worst), median(worst))
    lines = [
        "# The Alpha-class arm on a BlueROV2 Heavy against the Hinsdale 2023 pool trials",
        "",
        "Generated by `make validate` (`python -m hydroarm.reports.hinsdale --out "
        "docs/validation.md`) from the 26 shipped trials (`data/hinsdale2023/`); do not "
        "edit by hand. The model, its sources and its conventions: "
        "`src/hydroarm/hinsdale/` and the tables below; the source's disagreements: "
        "[errata.md](errata.md) H1–H7.",
        "",
        "```sh",
        "hydroarm validate hinsdale --out out/hinsdale                 # identified attitude set",
        "hydroarm validate hinsdale --heave --out out/heave            # and the heave set",
        "hydroarm validate hinsdale --published --trials 012-0 --out out/pub",
        "hydroarm validate hinsdale --data ~/UVMS-SysID-with-EAs/data/hinsdale-data-2023 \\",
        "    --trials 016-0 --out out/016        # a trial not shipped, from its original files",
        "hydroarm validate hinsdale --trim --out out/trim             # each trial's own trim",
        "hydroarm identify --out tasks/hinsdale_identified.toml        # refit (training trials)",
        "hydroarm identify --trim --out tasks/hinsdale_trimmed.toml    # refit with the trim",
        "```",
        "",
        "## What is compared",
        "",
        "Each trial is replayed from its measured initial state: roll and pitch from the "
        "IMU, heading and position from motion capture, the velocity from a line fit of "
        "the mocap positions over ±0.1 s, the body rates from the IMU. The arm's four "
        "joints follow the recorded angles through a stiff computed-torque servo (a "
        f"critically damped PD of {model.SERVO_OMEGA:g} rad/s on each joint's effective "
        "inertia, the recorded velocity and acceleration fed forward, and the loads the "
        "joints carry, gravity, buoyancy and the water's forces, as MuJoCo computes them: "
        f"each joint within {track[0]:.2f}° RMS of the record on every trial, median "
        f"{track[1]:.2f}° over the trials' worst joints, where a PD alone sags 1–2° RMS "
        "under the arm's weight in water), so the arm's dynamics and hydrodynamics act on "
        "the vehicle; the "
        "vehicle is free, thrusters off. Simulated roll and pitch (Z-Y-X Euler angles, "
        "as the source's `calc_rpy`) are compared with the IMU's at its samples (20 Hz), "
        "the position with motion capture (the pool's frame, z up; the mocap body's "
        "origin taken as the vehicle's; samples in mocap drop-outs left out). The "
        "IMU–motion-capture disagreement on the same samples is the measurement's own "
        "floor: no model can be told apart from the truth below it. Baselines: `hold` "
        "(the vehicle keeps its initial attitude and position), `dry_arm` (the arm's "
        "added mass and drag off, its buoyancy kept), `no_added_mass` (none on the "
        "vehicle or the links).",
        "",
        f"Split: training {train[0]} … {train[-1]} ({len(train)} trials), test "
        f"{test[0]} … {test[-1]} ({len(test)} trials); nothing is fitted to the test trials "
        "or to the data set's later trials (016-0 on and the `_alt_` trials, not shipped). "
        "Those later trials, replayed from the data set's own files with the same "
        "parameters as an independent check: [validation_later.md](validation_later.md) "
        "(`make validate-later DATA=DIR`, where the data set is at hand).",
        "",
        "## The configuration (published)",
        "",
        "The BlueROV2 Heavy as tested (`hydroarm.hinsdale.config`); the fixed forces' sum "
        "and first moment are carried by the rigid mass's weight and one buoyancy "
        "(`hydroarm.hinsdale.model.buoyancy`), exactly.",
        "",
        config_table(),
    ]
    if identified is not None:
        idt = medians(identified, test)
        default = list(attitude_only) if attitude_only else list(identified)
        att = {r.code: r.metrics for r in attitude_only} if attitude_only else {}
        forced = forced_test or []
        att_med = medians(default, test)
        tr_default, tr_heave = medians(default, train), medians(identified, train)
        hold_pos = median([r.baselines["hold"]["position_rmse_m"] for r in published
                           if r.code in test])  # fmt: skip
        lines += [
            "## Results against the done-when targets (test trials, median RMSE)",
            "",
            "Roll and pitch against the IMU, position against motion capture (pool frame).",
            "",
            "| configuration | roll [°] | pitch [°] | target | beats `hold` on | position [m] |",
            "| --- | ---: | ---: | ---: | ---: | ---: |",
            f"| published | {fmt(pub_test['roll_rmse_deg'])} | "
            f"{fmt(pub_test['pitch_rmse_deg'])} | ≤ 1.0 | {pub_test['beats_hold']} of "
            f"{pub_test['n']} | {fmt(pub_test['position_rmse_m'], 3)} |",
            *(
                [
                    "| identified: the attitude set (`validate`'s default) | "
                    f"{fmt(att_med['roll_rmse_deg'])} | {fmt(att_med['pitch_rmse_deg'])} | "
                    f"≤ 0.5 | {att_med['beats_hold']} of {att_med['n']} | "
                    f"{fmt(att_med['position_rmse_m'], 3)} |"
                ]
                if att
                else []
            ),
            f"| identified{' with the heave set (`validate --heave`)' if att else ''} | "
            f"{fmt(idt['roll_rmse_deg'])} | {fmt(idt['pitch_rmse_deg'])} | "
            f"{'' if att else '≤ 0.5'} | {idt['beats_hold']} of {idt['n']} | "
            f"{fmt(idt['position_rmse_m'], 3)} |",
            *(
                [
                    f"| published, damping as named (errata H1) | {fmt(as_named[0])} | "
                    f"{fmt(as_named[1])} | | | |"
                ]
                if as_named
                else []
            ),
            f"| `hold` | {fmt(pub_test['hold_roll_rmse_deg'])} | "
            f"{fmt(pub_test['hold_pitch_rmse_deg'])} | | | {fmt(hold_pos, 3)} |",
            f"| IMU vs motion capture (floor) | {fmt(pub_test['floor_roll'])} | "
            f"{fmt(pub_test['floor_pitch'])} | | | |",
            "",
            *([note, ""] if (note := excluded_note(test)) else []),
            *([study, ""] if study else []),
            offset_and_motion(published, default, test),
            "",
            "## Identified parameters",
            "",
            "`hydroarm identify` fits in two stages on the training trials only "
            "(`hydroarm.hinsdale.identify`): the attitude set on the roll and pitch errors "
            "against the IMU, then the heave set, the attitude set held, on the position "
            "errors against motion capture (x, y, z in the pool frame, z up; 5°/m) "
            "together with the same roll and pitch errors. Two stages rather than one "
            "fit: the attitude set stays what the attitude alone gives, so that the "
            "position's larger, slower errors cannot pull it, and the heave set, which "
            "turns the vehicle a little (its damping and current act at the vehicle's "
            "origin while the arm hangs forward of it), keeps the attitude in its cost.",
            "",
            fit_text,
            "",
            *(
                [
                    "`validate` runs the attitude set alone by default (the heave at its "
                    "published values) and the whole table with `--heave`. On the training "
                    "trials the heave set moves the attitude errors, the ones the "
                    "validation is judged on and the attitude set was fitted to "
                    f"(median roll {fmt(tr_default['roll_rmse_deg'])} → "
                    f"{fmt(tr_heave['roll_rmse_deg'])}°, pitch "
                    f"{fmt(tr_default['pitch_rmse_deg'])} → "
                    f"{fmt(tr_heave['pitch_rmse_deg'])}°), and their "
                    "position error "
                    f"(median {fmt(tr_default['position_rmse_m'], 3)} → "
                    f"{fmt(tr_heave['position_rmse_m'], 3)} m).",
                    "",
                ]
                if att
                else []
            ),
            _params_table(params, confidence),
            "What the attitude set says: the vehicle's rotational damping as run (errata "
            f"H1) is {1 / params.rot_damping:.0f} times too large for these trials (the "
            "published model lags the measured attitude by a second or more: `validate`'s "
            "figure of 003-0); the "
            f"joint record lags the IMU's clock by {params.joint_lead * 1000:.0f} ms; the "
            f"IMU reads {math.degrees(params.imu_roll):.2f}° more roll and "
            f"{math.degrees(params.imu_pitch):.2f}° more pitch than the vehicle's axes; "
            f"the centre of buoyancy moves by ({params.cob_dx * 1000:.1f}, "
            f"{params.cob_dy * 1000:.1f}, {params.cob_dz * 1000:.1f}) mm (a larger righting "
            f"arm); the links' drag scale {params.link_drag:.2f} is the least determined. "
            "The 1σ are from the Jacobian and too small (the samples' errors are "
            "correlated in time).",
            "",
            *([heave, ""] if heave else []),
            *([_position_table(published, identified, att, test), ""] if att else []),
            *([_heave_effect(identified, att, test, forced), ""] if att else []),
            "## Where `hold` beats the identified model",
            "",
            _not_beaten(default, test),
            "",
            *([hold, ""] if hold else []),
        ]
    chosen = list(attitude_only) if attitude_only else identified
    shown = ("identified parameters: the attitude set (`validate`'s default)"
             if attitude_only else "identified parameters")  # fmt: skip
    for title, results in (("published configuration", published), (shown, chosen)):
        if results is None:
            continue
        tr, te = medians(results, train), medians(results, test)
        lines += [
            f"## Trial by trial, {title}",
            "",
            f"Median over the training trials: roll {fmt(tr['roll_rmse_deg'])}°, pitch "
            f"{fmt(tr['pitch_rmse_deg'])}°; over the test trials: roll "
            f"{fmt(te['roll_rmse_deg'])}°, pitch {fmt(te['pitch_rmse_deg'])}°.",
            "",
            table(results),
        ]
    lines += [_arm_matters(chosen or published), ""]
    if chosen is not None:
        lines += [judgement_text(published, chosen, train, test), ""]
    return "\n".join(lines)


def split_error(err: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """An error series (n, 2) [deg] split into its mean and its RMS about the mean.

    The two add in squares to its RMSE: ``rmse² = mean² + spread²`` (NaN samples left
    out; NaN where no sample is finite).
    """
    err = np.asarray(err, dtype=float)
    if not np.any(np.isfinite(err)):
        return np.full(2, np.nan), np.full(2, np.nan)
    return np.nanmean(err, axis=0), np.nanstd(err, axis=0)


def offset_and_motion(published: Sequence[TrialResult], default: Sequence[TrialResult],
                      test: Sequence[str], which: str = "the test trials") -> str:  # fmt: skip
    """The test trials' errors split into a constant offset and the motion's (Markdown).

    Per trial the error against the IMU splits into its mean over the trial (an offset:
    a mounting, a trim) and its RMS about that mean (the motion's error); the table
    gives their medians over ``test`` for each configuration and for the IMU–motion-
    capture disagreement.
    """

    def of(results: Sequence[TrialResult], floor: bool = False) -> np.ndarray:
        """Medians [|offset| roll, |offset| pitch, motion roll, motion pitch] [deg]."""
        parts = [
            split_error(np.degrees((r.replay.mocap if floor else r.replay.sim) - r.replay.imu))
            for r in results
            if r.code in test
        ]
        rows = np.array([np.concatenate([np.abs(m), sd]) for m, sd in parts])
        return np.nanmedian(rows, axis=0)

    pub, idt, flo = of(published), of(default), of(published, floor=True)

    def row(v: np.ndarray) -> str:
        return " | ".join(fmt(float(x)) for x in v)

    def motion(v: np.ndarray) -> str:
        return f"{fmt(float(v[2]))}° / {fmt(float(v[3]))}°"

    larger = [bool(flo[k] > flo[k + 2]) for k in (0, 1)]
    if all(larger):
        mostly = "mostly by a constant offset, in roll and in pitch."
    elif not any(larger):
        mostly = "mostly in the motion, in roll and in pitch."
    else:
        a, b = ("roll", "pitch") if larger[0] else ("pitch", "roll")
        mostly = f"mostly by a constant offset in {a}, in the motion in {b}."
    return "\n".join(
        [
            f"Where the error is, on {which}: each trial's error against the IMU "
            "split into its mean over the trial (a constant offset: a mounting, a trim) and "
            "its RMS about that mean (the error of the motion; the two add in squares to "
            f"the RMSE), medians over {which}:",
            "",
            "| | offset roll [°] | offset pitch [°] | motion roll [°] | motion pitch [°] |",
            "| --- | ---: | ---: | ---: | ---: |",
            f"| published | {row(pub)} |",
            f"| identified: the attitude set (`validate`'s default) | {row(idt)} |",
            f"| motion capture (the floor) | {row(flo)} |",
            "",
            f"The IMU and motion capture disagree {mostly} The motion's error (roll / pitch): "
            f"published {motion(pub)}, identified {motion(idt)}, motion capture {motion(flo)}.",
        ]
    )


def excluded_note(test: Sequence[str]) -> str:
    """A sentence naming the test trials the data set's authors exclude ("" if none)."""
    out = [c for c in test if c in data.SOURCE_EXCLUDED]
    if not out:
        return ""
    return (
        f"{len(out)} of the {len(test)} test trials ({', '.join(out)}) are on the data "
        "set's authors' own exclude list; the medians above keep them (\"The data set's "
        'own judgement of its trials" below).'
    )


def judgement_text(published: Sequence[TrialResult], chosen: Sequence[TrialResult],
                   train: Sequence[str], test: Sequence[str]) -> str:  # fmt: skip
    """The section on the data set's authors' judgement of its trials (Markdown).

    ``chosen`` are the results of the parameters ``validate`` uses by default. The
    judgement is reported beside the results; every median elsewhere keeps every trial.
    """
    by_code = {r.code: r for r in chosen}
    kept = [c for c in test if c not in data.SOURCE_EXCLUDED]
    pub, idt = medians(published, kept), medians(chosen, kept)
    losses = [r.code for r in chosen if r.code in test and not beats_hold(r)]
    rows = [
        "| trial | set | the authors' judgement | roll / pitch RMSE [°] | beats `hold` |",
        "| --- | --- | --- | ---: | --- |",
    ]
    for code in (*train, *test):
        words = data.source_judgement(code)
        if not words or code not in by_code:
            continue
        m, beats = by_code[code].metrics, beats_hold(by_code[code])
        rows.append(
            f"| {code} | {'test' if code in test else 'training'} | {words} | "
            f"{fmt(m['roll_rmse_deg'])} / {fmt(m['pitch_rmse_deg'])} | "
            f"{'yes' if beats else 'no'} |"
        )
    excluded_losses = [c for c in losses if c in data.SOURCE_EXCLUDED]
    return "\n".join(
        [
            "## The data set's own judgement of its trials",
            "",
            "The data set's authors judged its trials in the comments of their "
            "`src/hinsdale_post_processing/simvsrealplotting.jl` (@ 18d9b2f): an exclude "
            "list (the same seven trials their `iteratethroughtestdata.jl` leaves out), a "
            "list of very good trials and remarks on single trials (paraphrased below; "
            "`hydroarm.hinsdale.data.SOURCE_EXCLUDED`, `SOURCE_REMARKS`). hydroarm fits, "
            "selects and weights no trial by them: the split and every median above keep "
            "every shipped trial. They are reported because they say which trials the "
            "authors themselves would not compare a model with. The shipped trials they "
            "judge, with `validate`'s default results:",
            "",
            "\n".join(rows),
            "",
            f"On the {len(kept)} test trials the authors keep ({', '.join(kept)}): median "
            f"RMSE roll / pitch {fmt(pub['roll_rmse_deg'])} / {fmt(pub['pitch_rmse_deg'])}° "
            f"with the published configuration, {fmt(idt['roll_rmse_deg'])} / "
            f"{fmt(idt['pitch_rmse_deg'])}° with `validate`'s default; the default beats "
            f"`hold` on {idt['beats_hold']} of {idt['n']}, the published configuration on "
            f"{pub['beats_hold']} of {pub['n']}."
            + (
                f" `hold` is as good as the default on {', '.join(losses)}, of which the "
                f"authors exclude {', '.join(excluded_losses) or 'none'}."
                if losses
                else ""
            ),
        ]
    )


def hold_losses(results: Sequence[TrialResult], codes: Sequence[str]) -> list[str]:
    """Where ``hold`` is as good as the model on the trials of ``codes``: "code (axis a° vs b°)"."""
    worse = []
    for r in results:
        if r.code not in codes:
            continue
        for axis in ("roll", "pitch"):
            k = f"{axis}_rmse_deg"
            if r.metrics[k] >= r.baselines["hold"][k]:
                worse.append(
                    f"{r.code} ({axis} {fmt(r.metrics[k])}° vs {fmt(r.baselines['hold'][k])}°)"
                )
    return worse


def _not_beaten(results: Sequence[TrialResult], codes: Sequence[str]) -> str:
    """A sentence naming the trials of ``codes`` where ``hold`` is as good as the model."""
    worse = hold_losses(results, codes)
    if not worse:
        return "The identified model beats `hold` in roll and pitch on every test trial."
    return (
        "`hold` is as good as or better than the identified model on "
        + ", ".join(worse)
        + ": trials whose attitude barely moves. Why, from the model's rest attitude "
        "(`hydroarm.hinsdale.model.equilibrium`, the joints held, as the IMU reads it) "
        "and the IMU's first and last second:"
    )


def _heave_effect(identified: Sequence[TrialResult], att: dict[str, dict],
                  codes: Sequence[str], forced: Sequence[str]) -> str:  # fmt: skip
    """What the heave set changes on the test trials, the free and the forced starts apart."""
    rows = {r.code: r.metrics for r in identified if r.code in codes}

    def delta(key: str, sel: Sequence[str]) -> list[float]:
        return [rows[c][key] - att[c][key] for c in sel if c in rows and c in att]

    free = [c for c in rows if c not in forced]
    better = sum(1 for c in rows if rows[c]["position_rmse_m"] < att[c]["position_rmse_m"])
    mean = {k: float(np.mean([d[c]["position_rmse_m"] for c in rows]))
            for k, d in (("before", att), ("after", rows))}  # fmt: skip
    dp_free, dp_forced = delta("pitch_rmse_deg", free), delta("pitch_rmse_deg", forced)
    dr = delta("roll_rmse_deg", list(rows))
    text = (
        f"The heave set lowers the position RMSE on {better} of {len(rows)} test trials "
        f"(mean {mean['before']:.3f} → {mean['after']:.3f} m; the median is the trial in "
        "the middle, which it does not help). It changes the test trials' roll RMSE by "
        f"{min(dr):+.2f} to {max(dr):+.2f}° and the pitch RMSE of those that start freely "
        f"by {min(dp_free):+.2f} to {max(dp_free):+.2f}°"
    )
    if dp_forced:
        text += (
            f", of those that start forced ({', '.join(forced)}) by "
            + ", ".join(f"{d:+.2f}" for d in dp_forced)
            + "°: its damping brakes their start's excess speed at the vehicle's origin "
            "while the arm's inertia hangs forward of it, which pitches the model, and "
            "the IMU shows no such pitch (the force that slowed the real vehicle acted "
            "elsewhere)"
        )
    pitch = {c: rows[c]["pitch_rmse_deg"] for c in rows}
    middle = sorted(pitch, key=pitch.get)[len(pitch) // 2]
    return text + (
        f". The test trials' median pitch is {middle}'s "
        f"({att[middle]['pitch_rmse_deg']:.2f} → {pitch[middle]:.2f}°)."
    )


def _position_table(published: Sequence[TrialResult], identified: Sequence[TrialResult],
                    att: dict[str, dict], codes: Sequence[str]) -> str:  # fmt: skip
    """Per test trial: position RMSE published → attitude set → both; the attitude's too."""
    pub = {r.code: r.metrics for r in published}
    rows = [
        "Test trials, published → attitude set alone → both sets (the heave set's effect on "
        "the attitude is the last two):",
        "",
        "| trial | position RMSE [m] | roll RMSE [°] | pitch RMSE [°] |",
        "| --- | --- | --- | --- |",
    ]
    for r in identified:
        if r.code not in codes:
            continue
        p, a, m = pub[r.code], att[r.code], r.metrics
        rows.append(
            f"| {r.code} | {fmt(p['position_rmse_m'], 3)} → {fmt(a['position_rmse_m'], 3)} → "
            f"{fmt(m['position_rmse_m'], 3)} | {fmt(p['roll_rmse_deg'])} → "
            f"{fmt(a['roll_rmse_deg'])} → {fmt(m['roll_rmse_deg'])} | "
            f"{fmt(p['pitch_rmse_deg'])} → {fmt(a['pitch_rmse_deg'])} → "
            f"{fmt(m['pitch_rmse_deg'])} |"
        )
    return "\n".join(rows) + "\n"


def _arm_matters(results: Sequence[TrialResult]) -> str:
    codes = [r.code for r in results]
    m = medians(results, codes)
    diffs = [
        max(
            abs(r.metrics["roll_rmse_deg"] - r.baselines["dry_arm"]["roll_rmse_deg"]),
            abs(r.metrics["pitch_rmse_deg"] - r.baselines["dry_arm"]["pitch_rmse_deg"]),
        )
        for r in results
    ]
    gap = [
        float(np.nanmax(np.abs(np.degrees(r.variants["full"][0] - r.variants["dry_arm"][0]))))
        for r in results
    ]
    gap_am = [
        float(np.nanmax(np.abs(np.degrees(r.variants["full"][0] - r.variants["no_added_mass"][0]))))
        for r in results
    ]
    better = sum(
        1
        for r in results
        if r.metrics["roll_rmse_deg"] + r.metrics["pitch_rmse_deg"]
        < r.baselines["dry_arm"]["roll_rmse_deg"] + r.baselines["dry_arm"]["pitch_rmse_deg"]
    )
    return (
        "## How much the arm's hydrodynamics matter for the vehicle\n\n"
        f"With them the model is closer to the IMU (roll + pitch RMSE) than `dry_arm` on "
        f"{better} of {len(results)} trials. "
        f"Over all {len(results)} trials (the model as in the last table): median RMSE "
        f"roll / pitch {fmt(m['roll_rmse_deg'])} / {fmt(m['pitch_rmse_deg'])}° with the "
        f"arm's hydrodynamics, {fmt(m['dry_arm_roll_rmse_deg'])} / "
        f"{fmt(m['dry_arm_pitch_rmse_deg'])}° without them (`dry_arm`), "
        f"{fmt(m['no_added_mass_roll_rmse_deg'])} / "
        f"{fmt(m['no_added_mass_pitch_rmse_deg'])}° without any added mass, against "
        f"{fmt(m['hold_roll_rmse_deg'])} / {fmt(m['hold_pitch_rmse_deg'])}° for `hold`. "
        f"The arm's drag and added mass change a trial's RMSE by at most "
        f"{fmt(max(diffs), 3)}° and the simulated attitude itself by at most "
        f"{fmt(max(gap), 3)}° (median {fmt(median(gap), 3)}°); removing every added "
        f"mass moves it by at most {fmt(max(gap_am), 3)}°. "
        + (
            f"Against the {fmt(m['floor_roll'])} / {fmt(m['floor_pitch'])}° by which the "
            "IMU and motion capture disagree, the arm's hydrodynamics are a small, "
            "consistent correction (a few hundredths of a degree of median RMSE), below "
            "the sensors' own disagreement: the vehicle's attitude is set by the arm's "
            "weight in water and "
            "reaction moments and the vehicle's own restoring moment and damping — "
            "Fossen's 'minor in practice' holds for this slow (≤ 0.5 rad/s) arm of "
            "0.7 kg in water.\n"
            if max(gap) < min(m["floor_roll"], m["floor_pitch"])
            else f"That is comparable with the {fmt(m['floor_roll'])} / "
            f"{fmt(m['floor_pitch'])}° by which the IMU and motion capture disagree: the "
            "arm's hydrodynamics are at the edge of what these trials resolve.\n"
        )
    )


# --- the heave set's physics and the trials `hold` wins -----------------------------------


def drift_speeds(trials: Sequence[data.Trial]) -> np.ndarray:
    """Each trial's mean velocity in the pool frame (n, 3) [m/s]: a line fit of its mocap."""
    out = []
    for t in trials:
        t0, t1 = t.window
        sel = (t.mocap_time >= t0 + replay.MARGIN) & (t.mocap_time <= t1)
        out.append([np.polyfit(t.mocap_time[sel], t.mocap_pos[sel, k], 1)[0] for k in range(3)])
    return np.array(out)


def heave_facts(
    params: Params,
    training: Sequence[data.Trial],
    test: Sequence[data.Trial] = (),
    published: Sequence[TrialResult] = (),
) -> dict:
    """What the heave set means: net buoyancy [N], heave damping, terminal rise [m/s].

    Also the forced starts (:data:`~hydroarm.hinsdale.identify.FORCED_START`) of
    ``training`` and ``test``, and their share of the training trials' position MSE in
    the ``published`` replays.
    """
    damping = config.DAMPING_AS_RUN if params.damping == "as_run" else config.DAMPING_AS_NAMED
    lin = params.trans_linear * damping["linear"][2]
    quad = params.trans_quadratic * damping["quadratic"][2]
    net = model.net_buoyancy(model.build(params))
    # d_l v + d_q v² = F: the steady rise of the net buoyancy against the heave damping
    terminal = (-lin + math.sqrt(lin * lin + 4.0 * quad * max(net, 0.0))) / (2.0 * quad)
    drift = drift_speeds(training)
    published_plant = model.build(Params())
    speeds = [(t.code, identify.start_speed(t, published_plant)) for t in training]
    forced = [(c, v) for c, v in speeds if v > identify.FORCED_START]
    mse = {r.code: r.metrics["position_rmse_m"] ** 2 for r in published}
    names = {t.code for t in training}
    total = sum(v for c, v in mse.items() if c in names)
    return {
        "forced": forced,
        "forced_test": [
            t.code for t in test if identify.start_speed(t, published_plant) > identify.FORCED_START
        ],
        "forced_share": sum(mse.get(c, 0.0) for c, _ in forced) / total if total else math.nan,
        "free_max": max(v for _, v in speeds if v <= identify.FORCED_START),
        "net": net,
        "published_net": model.net_buoyancy(model.build(Params())),
        "linear": lin,
        "quadratic": quad,
        "terminal": terminal,
        "rise": float(np.median(drift[:, 2])),
        "rise_range": (float(drift[:, 2].min()), float(drift[:, 2].max())),
        "drift_xy": (float(np.median(drift[:, 0])), float(np.median(drift[:, 1]))),
        "named": (config.DAMPING_AS_NAMED["linear"][2], config.DAMPING_AS_NAMED["quadratic"][2]),
    }


def heave_text(params: Params, facts: dict) -> str:
    """The paragraph on what the heave set says physically."""
    speed = math.hypot(params.current_x, params.current_y)
    return (
        "What the heave set says: the vehicle with the arm is "
        f"{facts['net']:+.3f} N buoyant in the pool (the configuration's fixed forces and "
        f"the arm: {facts['published_net']:+.3f} N, errata H6; `buoyancy_offset` "
        f"{params.buoyancy_offset:+.3f} N); its heave damping is "
        f"{facts['linear']:.3g} N·s/m and {facts['quadratic']:.3g} N·s²/m² "
        f"(`trans_linear` {params.trans_linear:.3g} × the 0.07 and `trans_quadratic` "
        f"{params.trans_quadratic:.3g} × the 1.55 as run; the "
        f"translational numbers as named, errata H1, are {facts['named'][0]:g} and "
        f"{facts['named'][1]:g}). Together they rise at {facts['terminal'] * 100:.1f} cm/s "
        f"once steady, against the training trials' measured mean rise of "
        f"{facts['rise'] * 100:.1f} cm/s (median of each trial's mean; "
        f"{facts['rise_range'][0] * 100:.1f} to {facts['rise_range'][1] * 100:.1f} cm/s; "
        "the rise grows through a trial, the vehicle still accelerating). The current, "
        f"({params.current_x * 100:+.2f}, {params.current_y * 100:+.2f}) cm/s in the pool "
        f"frame ({speed * 100:.2f} cm/s), is what carries the damped vehicle along its "
        "measured sideways drift (training median "
        f"({facts['drift_xy'][0] * 100:+.2f}, {facts['drift_xy'][1] * 100:+.2f}) cm/s, the "
        "same direction on nearly every trial): a pool circulation or the tether's pull; "
        "the data do not tell which. The heave set is fitted on the training trials "
        f"that start at most {identify.FORCED_START * 100:g} cm/s fast (the others "
        f"{facts['free_max'] * 100:.1f} cm/s at most); "
        + ", ".join(f"{c} ({v * 100:.1f} cm/s)" for c, v in facts["forced"])
        + " start faster and lose much of that speed within a second or two (009-1: "
        "from 15 cm/s up to 4 cm/s), a force of newtons that the free, unactuated "
        "model does not have (the thrusters running down, or the vehicle let go); "
        f"fitted, those few would set the damping alone ({facts['forced_share'] * 100:.0f}% "
        "of the training trials' position MSE with the published configuration). They "
        + (
            f"and the test trials that start so ({', '.join(facts['forced_test'])}) "
            if facts["forced_test"]
            else ""
        )
        + "keep a position error that the model cannot remove."
    )


def _imu_mean(trial: data.Trial, t0: float, t1: float) -> np.ndarray:
    sel = (trial.imu_time >= t0) & (trial.imu_time <= t1)
    return np.degrees(np.array([replay.roll_pitch_yaw(q)[:2] for q in trial.imu_quat[sel]]).mean(0))


def _pose(trial: data.Trial, t: float) -> np.ndarray:
    q = model.joint_angles(trial.joints)
    return np.array([np.interp(t, trial.joint_time, q[:, k]) for k in range(4)])


def hold_mechanism(
    results: Sequence[TrialResult],
    params: Params,
    trials: dict[str, data.Trial],
    codes: Sequence[str],
    settle: float = 40.0,
) -> str:
    """Why ``hold`` beats the model on the trials of ``codes`` where it does (Markdown).

    For each such trial and axis: the model's rest attitude (:func:`model.equilibrium`,
    as the IMU reads it) at the arm's first and last pose against the IMU's first and
    last second, and the IMU's reading on any other trial starting or ending in the
    same pose (every joint within 2°).
    """
    p = model.build(params)
    offset = np.degrees([params.imu_roll, params.imu_pitch])
    rest: dict[bytes, np.ndarray] = {}

    def rest_at(q: np.ndarray) -> np.ndarray:
        key = np.round(q, 6).tobytes()
        if key not in rest:
            rest[key] = np.degrees(model.equilibrium(p, q, settle)) + offset
        return rest[key]

    ends = {}
    for code, t in trials.items():
        a, b = t.window[0] + replay.MARGIN, t.window[1]
        ends[code] = {"start": (_pose(t, a), _imu_mean(t, a, a + 1.0)),
                      "end": (_pose(t, b), _imu_mean(t, b - 1.0, b))}  # fmt: skip
    lines = []
    offsets, spreads, rates = [], [], []
    for r in results:
        if r.code not in codes:
            continue
        t = trials[r.code]
        near = np.abs(t.imu_time - (t.window[0] + replay.MARGIN)) <= replay.MARGIN
        rates.append(float(np.degrees(np.abs(t.imu_rate[near, :2]).mean(axis=0)).max()))
        for k, axis in enumerate(("roll", "pitch")):
            key = f"{axis}_rmse_deg"
            if r.metrics[key] < r.baselines["hold"][key]:
                continue
            (q0, m0), (q1, m1) = ends[r.code]["start"], ends[r.code]["end"]
            e0, e1 = rest_at(q0)[k], rest_at(q1)[k]
            sim_end = float(np.degrees(np.nanmean(r.replay.sim[-20:, k])))
            same = [
                (f"the {which} of {c}", m[k])
                for c, sides in ends.items()
                for which, (q, m) in sides.items()
                if (c, which) != (r.code, "start") and np.max(np.abs(np.degrees(q - q0))) < 2.0
            ]
            text = (
                f"- **{r.code}, {axis}** (model {fmt(r.metrics[key])}°, "
                f"`hold` {fmt(r.baselines['hold'][key])}°): the model's rest {axis} at "
                f"the arm's first pose is {e0:.2f}°, the IMU reads {m0[k]:.2f}° over the "
                f"first second ({e0 - m0[k]:+.2f}°); at its last pose {e1:.2f}° against "
                f"{m1[k]:.2f}° ({e1 - m1[k]:+.2f}°; the simulated vehicle ends at "
                f"{sim_end:.2f}°). From first to last pose the model's rest moves "
                f"{e1 - e0:+.2f}°, the IMU's reading {m1[k] - m0[k]:+.2f}°."
            )
            lead = r.metrics[key] - r.baselines["hold"][key]
            if lead < r.floor[key]:
                text += (
                    f" `hold`'s lead, {lead:.2f}°, is below this trial's own IMU–motion-capture "
                    f"disagreement in {axis}, {fmt(r.floor[key])}°."
                )
            if r.code in data.SOURCE_EXCLUDED:
                text += (
                    f" The data set's authors exclude {r.code} from their own comparisons "
                    '("The data set\'s own judgement of its trials" below).'
                )
            offsets += [abs(e0 - m0[k]), abs(e1 - m1[k])]
            if same:
                spread = max(abs(m0[k] - v) for _, v in same)
                spreads.append(spread)
                text += (
                    " The same first pose (every joint within 2°) is also "
                    + ", ".join(f"{label} ({v:.2f}°)" for label, v in same)
                    + f": in one pose the IMU's {axis} differs between trials by up to "
                    f"{spread:.2f}°."
                )
            lines.append(text)
    if not lines:
        return "The identified model beats `hold` in roll and pitch on every test trial."
    scatter = np.array([rest_at(ends[c]["start"][0]) - ends[c]["start"][1] for c in trials])
    lines.append(
        f"- Over all {len(trials)} trials the model's rest at the first pose less the "
        "IMU's first second: roll "
        f"{scatter[:, 0].min():+.2f} to {scatter[:, 0].max():+.2f}° (median |·| "
        f"{np.median(np.abs(scatter[:, 0])):.2f}°), pitch {scatter[:, 1].min():+.2f} to "
        f"{scatter[:, 1].max():+.2f}° (median |·| {np.median(np.abs(scatter[:, 1])):.2f}°)."
    )
    lines += [
        "",
        "So the replay starts from the measured attitude and rates (at most "
        f"{max(rates):.2f}°/s in roll or pitch on these trials: not the cause), the "
        "simulated vehicle moves within its first seconds to the model's rest attitude for "
        "the arm's pose, and its error on these still trials is the model's rest offset "
        f"in the arm's poses: up to {max(offsets):.2f}° here"
        + (
            f", of the size by which the IMU reads one pose on two trials ({max(spreads):.2f}°)"
            if spreads
            else ""
        )
        + ". That is a trim that differs from trial to trial (or the IMU's own drift), "
        "which fixed parameters can only average; `hold` wins where the vehicle barely "
        "moves and its start is the best estimate of its trim. No wrong initial state "
        "shows (the start is the measured one on every trial). "
        "A trim taken per trial from its own start removes an offset present at "
        "the start, not one that appears as the arm moves: measured in \"Each trial's own "
        'trim" below.',
    ]
    return "\n".join(lines)


def trim_text(
    default: Sequence[TrialResult],
    trimmed: Sequence[TrialResult],
    published_trim: Sequence[TrialResult],
    params: Params,
    confidence: dict,
    fit_text: str,
) -> str:
    """The section on each trial's own trim (Markdown).

    ``default``: ``validate``'s default replays (the identified attitude set);
    ``trimmed``: ``validate --trim`` (the attitude set identified with the trim,
    ``params``); ``published_trim``: the published configuration with the trim.
    """
    test, train = data.TEST, data.TRAINING
    rows = {"published, each trial trimmed (`--published --trim`)": published_trim,
            "identified with the trim (`validate --trim`)": trimmed,
            "identified, untrimmed (`validate`'s default)": default}  # fmt: skip
    lift, _ = config.buoyancy(params)
    lines = [
        "## Each trial's own trim (`validate --trim`)",
        "",
        "The vehicle's trim differs from trial to trial by tenths of a degree (the IMU "
        "reads one arm pose differently on two trials, above), which fixed parameters can "
        "only average. With `--trim` each replay carries a constant moment on the vehicle "
        "(`hydroarm.hinsdale.replay.trim_moment`, vehicle frame) that makes the trial's "
        "measured initial state a rest with the arm at its first pose: it assumes what "
        "`hold` assumes, that the vehicle is at rest at its start, and uses nothing of the "
        "trial but the samples its initial state is made of (its first 0.2 s). With it "
        "the static offsets (the centre of "
        "buoyancy's horizontal shift, the IMU's mounting) no longer set the attitude at "
        "rest, so `hydroarm identify --trim` fits what shapes the response to the arm's "
        f"motion ({', '.join(f'`{n}`' for n in config.TRIMMED)}) on the same training "
        "trials, the static offsets left at their published zero "
        "(`tasks/hinsdale_trimmed.toml`; its heave set fitted as in the untrimmed fit).",
        "",
        fit_text,
        "",
        "| parameter | value | ± 1σ | unit | meaning |",
        "| --- | ---: | ---: | --- | --- |",
        *(
            f"| `{n}` | {getattr(params, n):.4g} | {confidence.get(n, math.nan):.3g} | "
            f"{config.UNITS[n] or '–'} | "
            f"{config.MEANINGS[n].replace('… ', 'the vehicle’s own centre of buoyancy ')} |"
            for n in config.TRIMMED
        ),
        "",
        "Test trials (median RMSE against the IMU; training trials beside them):",
        "",
        "| configuration | roll [°] | pitch [°] | beats `hold` on | position [m] | "
        "training roll / pitch [°] |",
        "| --- | ---: | ---: | ---: | ---: | ---: |",
    ]
    for name, results in rows.items():
        te, tr = medians(results, test), medians(results, train)
        lines.append(
            f"| {name} | {fmt(te['roll_rmse_deg'])} | {fmt(te['pitch_rmse_deg'])} | "
            f"{te['beats_hold']} of {te['n']} | {fmt(te['position_rmse_m'], 3)} | "
            f"{fmt(tr['roll_rmse_deg'])} / {fmt(tr['pitch_rmse_deg'])} |"
        )
    lines += [
        "",
        "| trial | roll RMSE [°]: default → trimmed | pitch RMSE [°] | `hold` roll / pitch "
        "[°] | trim roll, pitch [N·m] | as a shift of the buoyancy [mm] |",
        "| --- | --- | --- | ---: | ---: | ---: |",
    ]
    by_code = {r.code: r for r in default}
    for r in trimmed:
        if r.code not in test:
            continue
        d, m, h = by_code[r.code].metrics, r.metrics, r.baselines["hold"]
        tau = r.replay.trim
        lines.append(
            f"| {r.code} | {fmt(d['roll_rmse_deg'])} → {fmt(m['roll_rmse_deg'])} | "
            f"{fmt(d['pitch_rmse_deg'])} → {fmt(m['pitch_rmse_deg'])} | "
            f"{fmt(h['roll_rmse_deg'])} / {fmt(h['pitch_rmse_deg'])} | "
            f"{tau[0]:+.3f}, {tau[1]:+.3f} | {np.hypot(tau[0], tau[1]) / lift * 1000:.2f} |"
        )
    shifts = [np.hypot(*r.replay.trim[:2]) / lift * 1000 for r in trimmed]
    moments = np.array([r.replay.trim[:2] for r in trimmed])
    mean, spread = moments.mean(axis=0), moments.std(axis=0)
    lines += [
        "",
        f"Over all {len(trimmed)} trials the trim is the buoyancy's line of action moved by "
        f"{min(shifts):.2f}–{max(shifts):.2f} mm (median {median(shifts):.2f} mm). Its mean, "
        f"{mean[0]:+.3f} N·m in roll and {mean[1]:+.3f} N·m in pitch, is the configuration's "
        "own static offset, which the untrimmed fit gives to the centre of buoyancy's shift "
        "and the IMU's mounting; its spread from trial to trial, "
        f"{spread[0]:.3f} and {spread[1]:.3f} N·m (one standard deviation), is what fixed "
        "parameters cannot follow: a weight, a foam or the tether a little off from one "
        "trial to the next, or the IMU's drift. With the trim the links' drag scale is "
        f"{params.link_drag:.2f} ± {confidence.get('link_drag', math.nan):.2f}: the "
        "attitude alone hardly tells it. "
        + (
            "`hold` is as good as or better than the trimmed model on " + ", ".join(losses) + "."
            if (losses := hold_losses(trimmed, test))
            else "The trimmed model beats `hold` in roll and pitch on every test trial."
        ),
    ]
    return "\n".join(lines)


def study_note(checks: Sequence[studysim.Check]) -> str:
    """A sentence under the targets: how closely hydroarm reproduces the study's simulation."""
    pub = studysim.summary(checks)["published"]
    worst = max(pub["max_roll_rmse_deg"], pub["max_pitch_rmse_deg"])
    return (
        "The published configuration's errors are the configuration's own, not hydroarm's "
        "reading of it: on the same input hydroarm follows the study's own simulation of "
        f'it within {worst:.2f}° RMS on each of its {len(checks)} saved simulations ("The '
        "published configuration against the study's own simulation\" below)."
    )


def studysim_text(checks: Sequence[studysim.Check]) -> str:
    """The section comparing hydroarm with the study's own simulations of the configuration."""
    s = studysim.summary(checks)
    pub, hold = s["published"], s["hold"]

    def pair(d: dict, kind: str = "median", digits: int = 3) -> str:
        roll, pitch = d[f"{kind}_roll_rmse_deg"], d[f"{kind}_pitch_rmse_deg"]
        return f"{roll:.{digits}f} / {pitch:.{digits}f}"

    lines = [
        "## The published configuration against the study's own simulation",
        "",
        f"The study simulated {len(checks)} of its trials (the `_alt_` trials: not shipped as "
        "measurements and used in no fit) with its own implementation of this configuration "
        "in RigidBodyDynamics.jl (`src/julia-sim/MainPitchValidation.jl`) and saved them "
        "(`data/sim_trajs/`, shipped as `data/hinsdale2023/study_sim/`). "
        "`hydroarm validate hinsdale-sim` replays each with hydroarm's published "
        "configuration: the study's simulated joints as the joint record, its simulated "
        "state as the start, its simulated attitude as the IMU (`hydroarm.hinsdale.studysim`; "
        "the arm's joint limits off, as the study's mechanism has none). Two implementations "
        "of one model on the same input, two engines, no measurement:",
        "",
        studysim.table(checks).rstrip("\n"),
        "",
        "Medians (and worst) over the simulations, RMSE against the study's simulation:",
        "",
        "| configuration | roll / pitch, median [°] | roll / pitch, worst [°] |",
        "| --- | ---: | ---: |",
    ]
    for name, d in s.items():
        label = {
            "published": "hydroarm, published configuration",
            "hold": "`hold`: the study's vehicle's own motion from its start",
            "dry_arm": "the same without the arm's hydrodynamics (`dry_arm`)",
            "no_added_mass": "the same without any added mass (`no_added_mass`)",
            model.STUDY_INERTIA: "the same with the study's own inertias (`study_inertia`)",
        }.get(name, name)
        digits = 2 if name == "hold" else 3
        lines.append(f"| {label} | {pair(d, digits=digits)} | {pair(d, 'max', digits)} |")
    named = s[next(n for n in studysim.SENSITIVITY if "H1" in n)]
    others = [n for n in studysim.SENSITIVITY if "H1" not in n]
    lines += [
        "",
        f"hydroarm follows the study's simulated attitude within a median {pair(pub)}° "
        f"(roll / pitch; worst {pair(pub, 'max')}°), while the simulated vehicle moves "
        f"{pair(hold, digits=2)}° RMS from its start (median). With the damping as named instead "
        f"(errata H1) the two part by {pair(named)}°"
        + (
            ": the study's simulation runs the damping as run, as H1 reads its code. "
            if named["median_roll_rmse_deg"] + named["median_pitch_rmse_deg"]
            > 5 * (pub["median_roll_rmse_deg"] + pub["median_pitch_rmse_deg"])
            else ". "
        )
        + "Changes much smaller than the identification's (which scales the rotational "
        "damping by about a tenth and raises the centre of buoyancy by millimetres) are "
        "resolved: "
        + ", ".join(
            f"with the {n[0].lower() + n[1:]} the two part by {pair(s[n])}°" for n in others
        )
        + ". "
        + (
            "The arm's hydrodynamics bring the two closer"
            if sum(s["dry_arm"][f"median_{k}_rmse_deg"] for k in ("roll", "pitch"))
            > sum(pub[f"median_{k}_rmse_deg"] for k in ("roll", "pitch"))
            else "The arm's hydrodynamics do not bring the two closer"
        )
        + f" (`dry_arm` {pair(s['dry_arm'])}°); without any added mass the two part by "
        f"{pair(s['no_added_mass'])}°. The study's dynamics take each body's mass and "
        "inertia from its URDF, which lumps added mass into the bodies (errata H4: 25.14 "
        "kg for the vehicle's 14.24), where hydroarm keeps the rigid bodies of the "
        "configuration's files and adds its own added masses; given the study's inertias "
        "instead (`hydroarm.hinsdale.urdf`, the weights unchanged, no added mass), "
        f"hydroarm follows the study within {pair(s[model.STUDY_INERTIA], digits=4)}° "
        f"(worst {pair(s[model.STUDY_INERTIA], 'max', 4)}°)"
        + (
            ": what is left with the published configuration is that difference in the added mass."
            if max(s[model.STUDY_INERTIA][f"max_{k}_rmse_deg"] for k in ("roll", "pitch"))
            < 0.5 * max(pub[f"max_{k}_rmse_deg"] for k in ("roll", "pitch"))
            else "."
        ),
        "",
        "So the published configuration's errors against the IMU above are the "
        "configuration's, not hydroarm's reading of it: on the same input the study's own "
        "implementation gives the same attitude within "
        f"{max(pub['max_roll_rmse_deg'], pub['max_pitch_rmse_deg']):.2f}° RMS on every "
        "simulation.",
    ]
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """Write docs/validation.md from the shipped trials (``make validate``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/validation.md")
    parser.add_argument("--figures", default=None, help="also write the outputs here")
    args = parser.parse_args(argv)
    folder = data.shipped_folder()

    def replays(what: str, params: Params) -> list[TrialResult]:
        with tqdm(total=len(data.SHIPPED), desc=what, unit="trial") as bar:
            return validate(folder, data.SHIPPED, params, progress=lambda _: bar.update())

    published = replays("published", Params())
    identified = None
    params, confidence, fit_text = Params(), None, ""
    path = config.identified_path()
    if path.is_file():
        params = config.read_params(path)
        confidence = identify.read_confidence(path)
        fit_text = identify.read_summary(path)
        identified = replays("identified, both sets", params)
    fit = identify.read_fit(path) if identified is not None else None
    if args.figures:
        write_outputs(identified or published, params, args.figures, str(folder), fit)
    trials = {c: data.read_trial(folder, c) for c in data.SHIPPED}
    as_named = identify.median_rmse([trials[c] for c in data.TEST], Params(damping="as_named"))
    extra = {}
    if identified is not None:
        att_results = replays("identified, attitude set", config.attitude_set_only(params))
        extra["attitude_only"] = att_results
        if any(getattr(params, n) != getattr(Params(), n) for n in config.HEAVE):
            facts = heave_facts(params, [trials[c] for c in data.TRAINING],
                                [trials[c] for c in data.TEST], published)  # fmt: skip
            extra["heave"] = heave_text(params, facts)
        # the default's (validate's, the attitude set) rest attitude and scores
        extra["hold"] = hold_mechanism(
            att_results, config.attitude_set_only(params), trials, data.TEST
        )
        p_pub = model.build(Params())
        fast = identify.FORCED_START
        extra["forced_test"] = [
            c for c in data.TEST if identify.start_speed(trials[c], p_pub) > fast
        ]
    sims = studysim.shipped_folder()
    codes = studysim.available(sims)
    with tqdm(total=len(codes), desc="the study's simulations", unit="trial") as bar:
        checks = studysim.run(sims, codes, progress=lambda _: bar.update())
    extra["study"] = study_note(checks)
    text = markdown(published, identified, params, confidence, fit_text, as_named, **extra)
    trimmed_path = config.trimmed_path()
    if identified is not None and trimmed_path.is_file():
        trim_params = config.attitude_set_only(config.read_params(trimmed_path))
        text += (
            "\n"
            + trim_text(
                extra["attitude_only"],
                replays("identified with the trim", trim_params),
                replays("published with the trim", Params(trim=True)),
                trim_params,
                identify.read_confidence(trimmed_path),
                identify.read_summary(trimmed_path),
            )
            + "\n"
        )
    text += "\n" + studysim_text(checks)
    with outputs.atomic_path(args.out) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
