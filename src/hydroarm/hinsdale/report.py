"""``hydroarm validate hinsdale``: every trial replayed, scored, plotted and tabulated.

:func:`validate` replays each trial with the model (:data:`BASELINES` beside it),
:func:`write_outputs` writes ``OUT/validation.json`` (:func:`to_json`: the issue's
schema, plus the IMU–mocap floor and the settings under their own keys), one figure
per trial (``OUT/<code>.png``: simulated and measured roll, pitch and depth) and
``OUT/table.md``, all staged and moved together (:class:`hydroarm.outputs.Staging`).
The documentation page, docs/validation.md, is written by
:mod:`hydroarm.reports.hinsdale` (``make validate``).
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import statistics
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hydroarm import outputs
from hydroarm.hinsdale import data, model, replay
from hydroarm.hinsdale.config import Params

#: The baselines: ``hold`` (initial attitude and position kept) and two plant variants.
BASELINES = ("hold", "dry_arm", "no_added_mass")
#: What ``validate`` writes besides the figures.
OUTPUT_FILES = frozenset({"validation.json", "table.md"})


@dataclasses.dataclass(frozen=True)
class TrialResult:
    """One trial's replays and scores.

    Attributes:
        code: the trial.
        replay: the model's replay (its ``sim``), with the measurements.
        metrics: :data:`~hydroarm.hinsdale.replay.METRICS` of the model.
        baselines: baseline → its metrics.
        floor: the IMU–mocap disagreement (roll and pitch RMSE, deg).
        variants: variant → its replay's simulated roll, pitch (n, 2) and position.
    """

    code: str
    replay: replay.Replay
    metrics: dict
    baselines: dict
    floor: dict
    variants: dict


def plants(params: Params) -> dict[str, model.Plant]:
    """The model and each variant baseline's plant."""
    return {v: model.build(params, v) for v in model.VARIANTS}


def validate_trial(trial: data.Trial, built: dict[str, model.Plant]) -> TrialResult:
    """Replay ``trial`` with the model and the baselines."""
    r = replay.replay(trial, built["full"])
    variants = {"full": (r.sim, r.sim_pos)}
    base = {"hold": replay.hold_scores(r)}
    for v in ("dry_arm", "no_added_mass"):
        rv = replay.replay(trial, built[v])
        variants[v] = (rv.sim, rv.sim_pos)
        base[v] = replay.scores(rv)
    return TrialResult(trial.code, r, replay.scores(r), base, replay.floor(r), variants)


def validate(
    folder: str | Path,
    codes: Sequence[str],
    params: Params,
    *,
    progress: Callable[[str], None] | None = None,
) -> list[TrialResult]:
    """Read and replay each trial of ``codes`` in ``folder`` (every file read first).

    Raises:
        DataError: a trial's file missing or garbled (before anything is simulated).
    """
    trials = [data.read_trial(folder, c) for c in codes]
    built = plants(params)
    results = []
    for t in trials:
        results.append(validate_trial(t, built))
        if progress is not None:
            progress(t.code)
    return results


def median(values: list[float]) -> float:
    """The median of the finite values (nan if there are none)."""
    finite = [v for v in values if math.isfinite(v)]
    return statistics.median(finite) if finite else math.nan


def _clean(d: dict) -> dict:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


def to_json(
    results: Sequence[TrialResult], params: Params, source: str, fit: dict | None = None
) -> dict:
    """The ``validation.json`` document (NaN written as null).

    ``fit`` is the parameters' ``[hinsdale_fit]`` table (the test trials' median roll,
    pitch and position RMSE, published → identified), written as ``identification``
    (null for the published configuration).
    """
    trials = {}
    for r in results:
        entry = _clean(r.metrics)
        entry["baselines"] = {b: _clean(r.baselines[b]) for b in BASELINES}
        if params.trim:  # the trial's own trim, vehicle frame [N·m]
            entry["trim_moment_Nm"] = [float(v) for v in r.replay.trim]
        trials[r.code] = entry
    medians = {k: median([r.metrics[k] for r in results]) for k in replay.METRICS}
    medians["baselines"] = {
        b: {k: median([r.baselines[b][k] for r in results]) for k in replay.METRICS}
        for b in BASELINES
    }
    floor = {r.code: _clean(r.floor) for r in results}
    return {
        "trials": trials,
        "median": medians,
        "imu_mocap_floor": floor,
        # the data set's authors' own judgement of these trials, where they give one
        "source_judgement": {
            r.code: words for r in results if (words := data.source_judgement(r.code))
        },
        "identification": _clean_fit(fit),
        "settings": {
            "data": source,
            "parameters": dataclasses.asdict(params),
            "timestep_s": model.TIMESTEP,
            "servo_omega_rad_s": model.SERVO_OMEGA,
            "compared": "roll, pitch against the IMU at its samples; position against "
            "motion capture (pool frame, z up) where it has a sample within 0.1 s",
        },
    }


def _clean_fit(fit: dict | None) -> dict | None:
    if not fit:
        return None

    def clean(v: object) -> object:
        if isinstance(v, list):
            return [clean(x) for x in v]
        return None if isinstance(v, float) and not math.isfinite(v) else v

    return {k: clean(v) for k, v in fit.items()}


def fmt(v: float, digits: int = 2) -> str:
    """``v`` with ``digits`` decimals, or a dash for a missing or non-finite value."""
    return "–" if v is None or not math.isfinite(v) else f"{v:.{digits}f}"


def table(results: Sequence[TrialResult]) -> str:
    """A Markdown table: per trial the model, the baselines and the floor (RMSE, deg / m)."""
    head = (
        "| trial | roll RMSE [°] | pitch RMSE [°] | roll max [°] | pitch max [°] | position "
        "RMSE [m] | hold roll / pitch [°] | dry arm roll / pitch [°] | no added mass roll / "
        "pitch [°] | IMU–mocap roll / pitch [°] |\n"
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n"
    )
    rows = []

    def pair(d: dict) -> str:
        return f"{fmt(d['roll_rmse_deg'])} / {fmt(d['pitch_rmse_deg'])}"

    for r in results:
        m = r.metrics
        rows.append(
            f"| {r.code} | {fmt(m['roll_rmse_deg'])} | {fmt(m['pitch_rmse_deg'])} | "
            f"{fmt(m['roll_max_err_deg'])} | {fmt(m['pitch_max_err_deg'])} | "
            f"{fmt(m['position_rmse_m'], 3)} | {pair(r.baselines['hold'])} | "
            f"{pair(r.baselines['dry_arm'])} | {pair(r.baselines['no_added_mass'])} | "
            f"{pair(r.floor)} |"
        )
    if len(results) > 1:
        med = {k: median([r.metrics[k] for r in results]) for k in replay.METRICS}
        bmed = {
            b: {k: median([r.baselines[b][k] for r in results]) for k in replay.METRICS}
            for b in BASELINES
        }
        fmed = {k: median([r.floor[k] for r in results]) for k in r.floor}
        rows.append(
            f"| **median** | **{fmt(med['roll_rmse_deg'])}** | **{fmt(med['pitch_rmse_deg'])}**"
            f" | {fmt(med['roll_max_err_deg'])} | {fmt(med['pitch_max_err_deg'])} | "
            f"{fmt(med['position_rmse_m'], 3)} | {pair(bmed['hold'])} | "
            f"{pair(bmed['dry_arm'])} | {pair(bmed['no_added_mass'])} | {pair(fmed)} |"
        )
    return head + "\n".join(rows) + "\n"


def replay_figure(path: Path, draw: Callable[[Any], str]) -> None:
    """A replay's figure, written to ``path``: roll, pitch and a third panel over time.

    ``draw(axes)`` plots on the three axes (roll and pitch in degrees), labels the
    third's y axis and returns the title; legends, grids and the time axis are added.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    title = draw(axes)
    for ax, name in zip(axes[:2], ("roll", "pitch"), strict=True):
        ax.set_ylabel(f"{name} [°]")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8, ncol=3)
    axes[2].legend(loc="best", fontsize=8)
    axes[2].set_xlabel("time from the replay's start [s]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def figure(result: TrialResult, path: Path) -> None:
    """Simulated vs measured roll, pitch and depth of one trial, written to ``path``."""
    r = result.replay
    t = r.time - r.time[0]

    def draw(axes: Any) -> str:
        for k, ax in enumerate(axes[:2]):
            ax.plot(t, np.degrees(r.imu[:, k]), color="k", lw=1.6, label="IMU")
            ax.plot(t, np.degrees(r.mocap[:, k]), color="0.55", lw=1.0, label="motion capture")
            ax.plot(t, np.degrees(result.variants["full"][0][:, k]), color="tab:blue", lw=1.4,
                    label="model")  # fmt: skip
            ax.plot(t, np.degrees(result.variants["dry_arm"][0][:, k]), color="tab:orange",
                    lw=0.9, ls="--", label="dry arm")  # fmt: skip
            ax.axhline(np.degrees(r.hold[k]), color="tab:red", lw=0.8, ls=":", label="hold")
        ax = axes[2]
        ax.plot(t, r.pos[:, 2], color="0.55", lw=1.0, label="motion capture z")
        ax.plot(t, result.variants["full"][1][:, 2], color="tab:blue", lw=1.4, label="model z")
        ax.set_ylabel("height in the pool [m]")
        m = result.metrics
        return (
            f"Hinsdale trial {result.code}: roll RMSE {fmt(m['roll_rmse_deg'])}°, pitch RMSE "
            f"{fmt(m['pitch_rmse_deg'])}° (IMU–mocap {fmt(result.floor['roll_rmse_deg'])}°, "
            f"{fmt(result.floor['pitch_rmse_deg'])}°)"
        )

    replay_figure(path, draw)


def write_outputs(
    results: Sequence[TrialResult],
    params: Params,
    out: str | Path,
    source: str,
    fit: dict | None = None,
) -> None:
    """``OUT/validation.json``, ``OUT/table.md`` and ``OUT/<code>.png``, all or none.

    ``fit``: see :func:`to_json`.
    """
    doc = to_json(results, params, source, fit)
    texts = {"validation.json": json.dumps(doc, indent=2, allow_nan=False) + "\n",
             "table.md": table(results)}  # fmt: skip
    write_staged(out, texts, {f"{r.code}.png": functools.partial(figure, r) for r in results})


def write_staged(
    out: str | Path, texts: dict[str, str], figures: dict[str, Callable[[Path], None]]
) -> None:
    """Write each text (name → content) and figure (name → writer of a path) into ``out``.

    All or none: everything is written into a staging folder first and moved together
    (:class:`hydroarm.outputs.Staging`), so a failure leaves ``out`` as it was.
    """
    out = Path(out)
    with outputs.Staging() as stage:
        tmp = stage.folder(out)
        for name, text in texts.items():
            (tmp / name).write_text(text, encoding="utf-8")
        for name, write in figures.items():
            write(tmp / name)
        for name in (*texts, *figures):
            stage.move(tmp / name, out / name)
        stage.commit()
