"""Bad input refused by name: one row per case of issue 9, nothing written.

Each row of :data:`CASES` is a command line (with ``{task}``, ``{spec}``, ``{out}``
... filled in from files the row writes), the exit status it must end with, and the
words its message must contain. Every row runs in-process (``hydroarm.cli.main``)
inside a fresh folder, which must be byte for byte the same afterwards: no output,
no staging folder, a corrupt store left as it was. A new case is one row.

:data:`API_CASES` does the same for the Python API: a call, the exception it must
raise and the words of its message.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.util
import os
import sqlite3
import sys
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import hydroarm
from hydroarm import cli, compare, controllers, outputs, registry, stability, taskfile, validation
from hydroarm._checks import StateError
from hydroarm.dynamics import AnalyticModel
from hydroarm.observer import ObserverGains
from hydroarm.params import ParameterError
from hydroarm.uvms import config as uvms_config

ROOT = Path(__file__).resolve().parents[1]
LINE_IDEAL = ROOT / "tasks" / "line_ideal.toml"
SPEC_HEAD = f'[sweep]\nbase = "{LINE_IDEAL}"\n'
#: issue 16 (uvms): a short UVMS task file with its station (``%`` a TOML 3-list).
UVMS_TASK = "[task]\nduration = 0.5\n[vehicle]\nstation = %s\n"
UVMS_STATION = ROOT / "tasks" / "uvms_station_line.toml"
ALPHA_LINE = ROOT / "tasks" / "alpha5" / "line_ideal.toml"  # issue 17 (anyview)


@dataclasses.dataclass(frozen=True)
class Case:
    """One bad input.

    Attributes:
        argv: the command line; ``{task}``, ``{spec}``, ``{out}``, ``{ro}`` (a folder
            that cannot be written), ``{file}`` (an existing file) and ``{clip}`` (a
            folder named clip.mp4) are filled in.
        status: the exit status it must give.
        words: what the message (stderr) must contain.
        task: text of ``task.toml`` (a task file; a tuning spec in ``tune`` rows; bytes for
            a file that is not UTF-8).
        spec: the rest of ``spec.toml`` after :data:`SPEC_HEAD` (more [sweep] keys first).
        store: makes a bad ``{out}/sweep.sqlite``.
        plugin: text of ``plugin.py`` (``{plugin}``); what it registers is removed again.
    """

    argv: tuple[str, ...]
    status: int
    words: tuple[str, ...]
    task: str | bytes = "[task]\nduration = 0.5\n"
    spec: str = ""
    store: Callable[[Path], None] | None = None
    plugin: str = ""


def _garbage(path: Path) -> None:
    path.write_bytes(b"this is not an SQLite file\n" * 200)


def _truncated(path: Path) -> None:
    from hydroarm.sweeps.store import Store

    store = Store(path)
    with store.conn:
        store.conn.executemany(
            "INSERT INTO meta VALUES (?, ?)", [(f"k{i}", "x" * 500) for i in range(200)]
        )
    store.close()
    with open(path, "r+b") as fh:
        fh.truncate(path.stat().st_size // 2)


def _foreign(path: Path) -> None:
    conn = sqlite3.connect(path)
    conn.execute("CREATE TABLE users (id INTEGER, name TEXT)")
    conn.commit()
    conn.close()


def _folder(path: Path) -> None:
    path.mkdir()


def _healthy(path: Path) -> None:
    """A store of one stored episode (as a finished sweep leaves it)."""
    from hydroarm.sweeps.store import Store

    store = Store(path)
    with store.conn:
        store.conn.executemany(
            "INSERT INTO meta VALUES (?, ?)",
            [("name", "s"), ("axes", "[]"), ("metrics", '["task_rms"]'), ("episodes", "1")],
        )
        store.conn.execute(
            "INSERT INTO episodes VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            ('{"controller": "mrc"}', 0, "mrc", 0, 1, "{}", "ok", "", '{"task_rms": 0.1}')
            + (0.1, "host:1", "2026-01-01T00:00:00"),
        )
    store.close()


def _empty(path: Path) -> None:
    path.write_bytes(b"")  # what a sweep on a full disk used to leave


def _compare(*args: str, words: tuple[str, ...]) -> Case:
    """A ``compare`` row (its plot in the work folder unless ``args`` name one)."""
    out = () if "--out" in args else ("--out", "{out}.png")
    return Case(("compare", *args, *out), 2, words)


def _tune(
    tune: str = "", scenario: str = "", gains: str = "K_P = [0.5, 50.0]\nK_D = [0.1, 20.0]"
) -> str:
    """A tuning spec (written as ``{task}``) of the MRC on the ideal line."""
    return (
        f'[tune]\ncontrollers = ["mrc"]\n{tune}\n'
        f'[[scenario]]\ntask = "{LINE_IDEAL}"\n{scenario}\n[gains.mrc]\n{gains}\n'
    )


RUN = ("run", "{task}", "--controller", "mrc", "--out", "{out}", "--quiet")
TUNE = ("tune", "{task}", "--out", "{out}", "--workers", "1", "--quiet")
SWEEP = ("sweep", "{spec}", "--out", "{out}", "--workers", "1", "--quiet")
REPORT = ("sweep-report", "{out}")

# issue 16 (plugins): a controller plugin of the wrong kind, refused naming the plugin
_PLUGIN = """
from dataclasses import dataclass
import numpy as np
from hydroarm import controllers
from hydroarm.observer import GainsMixin

@dataclass(frozen=True)
class Gains(GainsMixin):
    K: tuple = (1.0, 1.0, 1.0)

    {paper}

class Policy:
    estimate = (np.zeros(3), np.zeros(3))

    def reset(self, obs):
        pass

    def __call__(self, obs):
        return {torque}

@controllers.register("bad", gains=Gains, label={label}, colour={colour})
def build(exp):
    return Policy()
"""


def _plugin(
    torque: str = "np.zeros(3)",
    label: str = "'bad'",
    colour: str = "'tab:red'",
    paper: str = "@classmethod\n    def paper(cls):\n        return cls()",
) -> str:
    return _PLUGIN.format(torque=torque, label=label, colour=colour, paper=paper)


def _tampered(path: Path) -> None:
    """A sweep store whose one episode's params are not JSON (edited by hand)."""
    from hydroarm.sweeps.store import Store

    Store(path).close()
    conn = sqlite3.connect(path)
    with conn:
        conn.execute(
            "INSERT INTO episodes VALUES ('k', 0, 'mrc', 0, 1, 'oops', 'ok', '', '{}', 0.1, "
            "'w', 't')"
        )
    conn.close()


_UVMS_TASK = (ROOT / "tasks" / "uvms_station_line.toml").read_text()
_UVMS_TASK = _UVMS_TASK.replace("duration = 10.0 ", "duration = 0.5 ", 1)
assert "duration = 0.5" in _UVMS_TASK
_WITH_PLUGIN = ("--plugin", "{plugin}")
_RUN_BAD = (*_WITH_PLUGIN, "run", "{task}", "--controller", "bad", "--out", "{out}", "--quiet")

CASES: dict[str, Case] = {
    # 5. task files
    "nan in a 3-vector": Case(
        RUN,
        2,
        ("task.toml", "[task] initial_error", "finite"),
        "[task]\ninitial_error = [0.1, nan, 0.25]\n",
    ),
    "negative seed": Case(RUN, 2, ("[task] seed", "2**32"), "[task]\nseed = -1\n"),
    "seed of 2**32": Case(RUN, 2, ("[task] seed", "2**32"), "[task]\nseed = 4294967296\n"),
    "uncertainty 1": Case(
        RUN, 2, ("[plant] uncertainty", "[0, 1)"), "[plant]\nuncertainty = 1.0\n"
    ),
    "negative uncertainty": Case(
        RUN, 2, ("[plant] uncertainty", "[0, 1)"), "[plant]\nuncertainty = -0.1\n"
    ),
    "not UTF-8": Case(RUN, 2, ("task.toml", "UTF-8"), b"[task]\nduration = 0.5 # \xff\xfe\n"),
    "current not a table": Case(RUN, 2, ("[plant.current]", "table"), "[plant]\ncurrent = 5\n"),
    "K_P and k_p": Case(
        RUN,
        2,
        ("[controller.pid]", "K_P", "k_p"),
        "[controller.pid]\nK_P = [1.0, 1.0, 1.0]\nk_p = [2.0, 2.0, 2.0]\n",
    ),
    "actuator delay (renamed)": Case(
        RUN,
        2,
        ("task.toml", "[actuator] delay", "time_constant = 0.2", "dead_time = 0.2"),
        "[actuator]\ndelay = 0.2\n",
    ),
    "actuator delay_model (renamed)": Case(
        RUN,
        2,
        ("[actuator] delay_model", "time_constant", "dead_time"),
        '[actuator]\ndelay_model = "transport"\n',
    ),
    "duration not whole periods": Case(
        RUN, 2, ("[task] duration", "20.5 control periods", "2.1"), "[task]\nduration = 2.05\n"
    ),
    # 3. outputs, checked before any simulation
    "--out an existing file": Case(
        ("run", "{task}", "--out", "{file}", "--quiet"), 2, ("--out", "not a folder")
    ),
    "--out empty": Case(("run", "{task}", "--out", "", "--quiet"), 2, ("--out", "empty")),
    "--out read-only": Case(
        ("run", "{task}", "--out", "{ro}/out", "--quiet"), 2, ("--out", "cannot write")
    ),
    "--out below a file": Case(
        ("run", "{task}", "--out", "{file}/out", "--quiet"), 2, ("--out", "is a file")
    ),
    "--video read-only": Case(
        ("run", "{task}", "--out", "{out}", "--video", "{ro}/v.mp4", "--quiet"),
        2,
        ("--video", "cannot write"),
    ),
    "--video a folder": Case(
        ("run", "{task}", "--out", "{out}", "--video", "{clip}", "--quiet"),
        2,
        ("--video", "is a folder"),
    ),
    # 4. stores that cannot be opened
    "store garbage (sweep)": Case(
        SWEEP, 2, ("sweep.sqlite", "not a database", "--fresh"), store=_garbage
    ),
    "store garbage (report)": Case(
        REPORT, 2, ("sweep.sqlite", "not a database", "--fresh"), store=_garbage
    ),
    "store truncated": Case(SWEEP, 2, ("sweep.sqlite", "malformed", "--fresh"), store=_truncated),
    "store truncated (report)": Case(REPORT, 2, ("sweep.sqlite", "malformed"), store=_truncated),
    "store of another program": Case(
        SWEEP, 2, ("sweep.sqlite", "another program's database", "users"), store=_foreign
    ),
    "store a folder": Case(SWEEP, 2, ("sweep.sqlite", "not a file", "--fresh"), store=_folder),
    "store a folder (report)": Case(REPORT, 2, ("sweep.sqlite", "not a file"), store=_folder),
    # 6. sweep axes
    "task.seed axis": Case(
        SWEEP, 2, ("[axes] task.seed", "[sweep] seed"), spec='[axes]\n"task.seed" = [1, 2]\n'
    ),
    "delay axis (renamed)": Case(
        SWEEP,
        2,
        ("[axes] delay", "actuator_time_constant", "actuator_dead_time"),
        spec="[axes]\ndelay = [0.1, 0.2]\n",
    ),
    "task.seed in [set]": Case(
        ("sweep", "{spec}", "--out", "{out}", "--quiet"),
        2,
        ("[set] task.seed", "[sweep] seed"),
        spec='[set]\n"task.seed" = 3\n',
    ),
    "normal payload draws": Case(
        SWEEP,
        2,
        ("[axes] payload", "(mean - 4 std)", "payload must be >= 0", "not clipped"),
        spec='replicates = 4\n[axes]\npayload = { distribution = "normal", mean = 0.0, '
        "std = 5.0 }\n",
    ),
    "uniform below the range": Case(
        SWEEP,
        2,
        ("[axes] payload", "(low)", "not clipped"),
        spec='[axes]\npayload = { distribution = "uniform", low = -1.0, high = 5.0 }\n',
    ),
    "uncertainty axis 1": Case(
        SWEEP,
        2,
        ("[axes] uncertainty = 1.0", "[plant] uncertainty"),
        spec="[axes]\nuncertainty = [0.0, 1.0]\n",
    ),
    "uncertainty axis negative": Case(
        SWEEP,
        2,
        ("[axes] uncertainty = -0.1", "[plant] uncertainty"),
        spec="[axes]\nuncertainty = [-0.1]\n",
    ),
    "sweep --out an existing file": Case(
        ("sweep", "{spec}", "--out", "{file}", "--workers", "1"), 2, ("--out", "not a folder")
    ),
    "sweep --out read-only": Case(
        ("sweep", "{spec}", "--out", "{ro}/out", "--workers", "1"), 2, ("--out", "cannot write")
    ),
    "reproduce --out a folder": Case(("reproduce", "--out", "{clip}"), 2, ("--out", "is a folder")),
    "tune --out an existing file": Case(
        ("tune", str(ROOT / "tasks" / "tune_paper.toml"), "--out", "{file}", "--workers", "1"),
        2,
        ("--out", "not a folder"),
    ),
    "--workers 0": Case(
        ("sweep", "{spec}", "--out", "{out}", "--workers", "0"), 2, ("--workers", ">= 1")
    ),
    # issue 16 (validation): every point of a sweep and every scenario of a tuning spec
    # checked as `run` checks a task before it simulates; metrics; overlapping axes
    "run negative current speed": Case(
        RUN,
        2,
        ("task.toml", "[plant.current]", "speed", ">= 0"),
        "[task]\nduration = 0.5\n[plant.current]\nspeed = -0.5\n",
    ),
    "run circle out of reach": Case(
        RUN,
        2,
        ("task.toml", "[task.circle]", "out of reach"),
        '[task]\ntrajectory = "circle"\nduration = 0.5\n[task.circle]\nradius = 2.0\n',
    ),
    "sweep circle out of reach": Case(
        SWEEP,
        2,
        ("spec.toml", "[axes] task.circle.radius = 2.0", "[task.circle]", "out of reach"),
        spec='[set]\n"task.trajectory" = "circle"\n[axes]\n"task.circle.radius" = [0.1, 2.0]\n',
    ),
    "sweep negative current speed": Case(
        SWEEP,
        2,
        ("spec.toml", "[axes] current_speed = -0.5", "[plant.current]", "speed", ">= 0"),
        spec="[axes]\ncurrent_speed = [0.0, -0.5]\n",
    ),
    "sweep payload_known x payload_adaptation": Case(
        SWEEP,
        2,
        (
            "[axes] controller.payload_adaptation = true, controller.payload_known = true",
            "[controller]",
            "exclude each other",
        ),
        spec='[set]\n"controller.payload_adaptation" = false\n[axes]\n'
        '"controller.payload_adaptation" = [false, true]\n'
        '"controller.payload_known" = [false, true]\n',
    ),
    "sweep noise and noise_std": Case(
        SWEEP,
        2,
        ("[axes] noise and noise_std", "sensor.noise_std"),
        spec="[axes]\nnoise = [0.0, 0.01]\nnoise_std = [0.0, 0.02]\n",
    ),
    "sweep current_speed and plant.current.speed": Case(
        SWEEP,
        2,
        ("[axes] current_speed and plant.current.speed", "plant.current.speed"),
        spec='[axes]\ncurrent_speed = [0.0, 0.5]\n"plant.current.speed" = [0.1]\n',
    ),
    "uniform above the range": Case(
        SWEEP,
        2,
        ("[axes] uncertainty = 1.5 (high)", "[plant] uncertainty", "not clipped"),
        spec='[axes]\nuncertainty = { distribution = "uniform", low = 0.0, high = 1.5 }\n',
    ),
    "sweep unknown metric": Case(
        SWEEP,
        2,
        ("spec.toml", "[sweep] metrics", "'task_rsm'", "task_rms_after_cut"),
        spec='metrics = ["task_ise", "task_rsm"]\n',
    ),
    "tune unknown metric": Case(
        TUNE,
        2,
        ("task.toml", "[tune] metric", "'task_rsm'", "task_ise"),
        _tune('metric = "task_rsm"'),
    ),
    "tune unreachable scenario": Case(
        TUNE,
        2,
        ("[[scenario]] 1", "line_ideal.toml with set", "[task] initial_error", "out of reach"),
        _tune(scenario='set = { "task.initial_error" = [5.0, 5.0, 5.0] }'),
    ),
    "tune gains not a range": Case(
        TUNE, 2, ("[gains.mrc] K_P", "[low, high]"), _tune(gains="K_P = 5.0\nK_D = [0.1, 20.0]")
    ),
    # issue 16 (store): every check before --fresh moves a store; sweep-report's outputs
    # checked before anything is written, and its store only read
    "sweep --fresh --address without ray": Case(
        (*SWEEP, "--fresh", "--address", "127.0.0.1:6379"),
        2,
        ("--address", "--executor ray"),
        store=_garbage,
    ),
    **(
        {
            "sweep --fresh --executor ray without Ray": Case(
                (*SWEEP, "--fresh", "--executor", "ray"),
                2,
                ("--executor ray", "needs Ray"),
                store=_garbage,
            )
        }
        if importlib.util.find_spec("ray") is None
        else {}
    ),
    "sweep-report --plots a file": Case(
        (*REPORT, "--plots", "{file}"), 2, ("--plots", "not a folder"), store=_healthy
    ),
    "sweep-report --plots read-only": Case(
        (*REPORT, "--plots", "{ro}/plots"), 2, ("--plots", "cannot write"), store=_healthy
    ),
    "sweep-report --report a folder": Case(
        (*REPORT, "--report", "{clip}"), 2, ("--report", "is a folder"), store=_healthy
    ),
    "sweep-report an empty store": Case(
        REPORT, 2, ("sweep.sqlite", "no sweep results"), store=_empty
    ),
    # 7. compare
    "compare --duration 0": _compare("--duration", "0", words=("--duration", "> 0")),
    "compare --duration -1": _compare("--duration", "-1", words=("--duration", "> 0")),
    "compare --duration nan": _compare("--duration", "nan", words=("--duration", "finite")),
    "compare --duration too short": _compare(
        "--duration", "0.005", words=("--duration", "10 timesteps")
    ),
    "compare --duration not whole steps": _compare(
        "--duration", "1.0005", words=("--duration", "whole number")
    ),
    "compare --timestep 0": _compare("--timestep", "0", words=("--timestep", "> 0")),
    "compare --timestep nan": _compare("--timestep", "nan", words=("--timestep", "finite")),
    "compare --timestep 0.3": _compare("--timestep", "0.3", words=("--timestep", "<= 0.01")),
    "compare --out x.txt": _compare("--out", "{out}.txt", words=("--out", ".txt", ".png")),
    "compare --out read-only": _compare("--out", "{ro}/c.png", words=("--out", "cannot write")),
    # 8. check
    "check --samples 0": Case(("check", "--samples", "0"), 2, ("--samples", ">= 1")),
    "check --samples -3": Case(("check", "--samples", "-3"), 2, ("--samples", ">= 1")),
    "check --seed -1": Case(("check", "--seed", "-1"), 2, ("--seed", ">= 0")),
    # issue 17 (check): a bad --arm is one line naming it
    "check --arm missing file": Case(
        ("check", "--arm", "{out}/arm.xml"), 2, ("--arm", "arm.xml", "no such arm model file")
    ),
    "check --arm unknown name": Case(("check", "--arm", "alpha9"), 2, ("--arm", "alpha9")),
    "check --arm not MJCF": Case(
        ("check", "--arm", "{task}"), 2, ("--arm", "task.toml", "not a loadable MJCF"), "<mujoco>"
    ),
    # issue 18 (hinsdale): validate/identify refuse bad trials, folders and parameter tables
    "validate hinsdale bad trial code": Case(
        ("validate", "hinsdale", "--trials", "3-0", "--out", "{out}", "--quiet"),
        2,
        ("trial code '3-0'", "NNN-N"),
    ),
    "validate hinsdale no such folder": Case(
        ("validate", "hinsdale", "--data", "{out}/none", "--trials", "003-0", "--out", "{out}"),
        2,
        ("none", "no such folder"),
    ),
    "validate hinsdale trial not there": Case(
        ("validate", "hinsdale", "--trials", "099-9", "--out", "{out}", "--quiet"),
        2,
        ("no trial 099-9", "traj099-9_joint_states.csv", "099-9.npz"),
    ),
    "validate hinsdale parameter out of bounds": Case(
        ("validate", "hinsdale", "--params", "{task}", "--out", "{out}", "--quiet"),
        2,
        ("task.toml", "[hinsdale]", "cob_dx", "not in"),
        "[hinsdale]\ncob_dx = 1.0\n",
    ),
    "validate hinsdale unknown parameter": Case(
        ("validate", "hinsdale", "--params", "{task}", "--out", "{out}", "--quiet"),
        2,
        ("task.toml", "[hinsdale]", "no key 'cob_z'"),
        "[hinsdale]\ncob_z = 0.0\n",
    ),
    "validate hinsdale no table": Case(
        ("validate", "hinsdale", "--params", "{task}", "--out", "{out}", "--quiet"),
        2,
        ("task.toml", "no [hinsdale] table"),
    ),
    # issue 18 (heave): the heave set's keys and bounds are refused by name like the others
    "validate hinsdale unknown heave key": Case(
        ("validate", "hinsdale", "--params", "{task}", "--out", "{out}", "--quiet"),
        2,
        ("task.toml", "[hinsdale]", "no key 'heave_damping'", "trans_quadratic"),
        "[hinsdale]\nheave_damping = 2.0\n",
    ),
    "validate hinsdale heave damping out of bounds": Case(
        ("validate", "hinsdale", "--params", "{task}", "--out", "{out}", "--quiet"),
        2,
        ("task.toml", "[hinsdale]", "trans_quadratic", "not in"),
        "[hinsdale]\ntrans_quadratic = 0.0\n",
    ),
    "validate hinsdale current not a number": Case(
        ("validate", "hinsdale", "--params", "{task}", "--out", "{out}", "--quiet"),
        2,
        ("task.toml", "[hinsdale]", "current_x", "must be a number"),
        '[hinsdale]\ncurrent_x = "fast"\n',
    ),
    # issue 18 (trim): the per-trial trim switch is a boolean
    "validate hinsdale trim not a boolean": Case(
        ("validate", "hinsdale", "--params", "{task}", "--out", "{out}", "--quiet"),
        2,
        ("task.toml", "[hinsdale]", "trim", "true or false"),
        '[hinsdale]\ntrim = "yes"\n',
    ),
    "validate hinsdale --heave --published": Case(
        ("validate", "hinsdale", "--published", "--heave", "--out", "{out}", "--quiet"),
        2,
        ("--heave goes with identified parameters, not --published",),
    ),
    "identify --heave-iterations -1": Case(
        ("identify", "--heave-iterations", "-1", "--out", "{out}.toml", "--quiet"),
        2,
        ("--heave-iterations", ">= 0"),
    ),
    "identify --max-iterations 1": Case(
        ("identify", "--max-iterations", "1", "--out", "{out}.toml", "--quiet"),
        2,
        ("--max-iterations", ">= 2"),
    ),
    "identify --heave-iterations 1": Case(
        ("identify", "--heave-iterations", "1", "--out", "{out}.toml", "--quiet"),
        2,
        ("--heave-iterations 1 takes no step", "give 0"),
    ),
    "identify a test trial in training": Case(
        ("identify", "--trials", "003-0", "012-0", "--out", "{out}.toml", "--quiet"),
        2,
        ("--trials and --test share 012-0",),
    ),
    # issue 16 (uvms): absurd stations refused at load; UVMS task files where arm ones go
    "station 1e17 m": Case(
        RUN, 2, ("task.toml", "[vehicle]", "station", "10 km"), UVMS_TASK % "[1e17, 0.0, 1.0]"
    ),
    "station 20 km deep": Case(
        RUN, 2, ("[vehicle]", "station", "10 km"), UVMS_TASK % "[0.0, 0.0, -2e4]"
    ),
    "station inf": Case(RUN, 2, ("[vehicle] station", "finite"), UVMS_TASK % "[inf, 0.0, 1.0]"),
    "station nan": Case(RUN, 2, ("[vehicle] station", "finite"), UVMS_TASK % "[0.0, nan, 1.0]"),
    "view of a UVMS task": Case(
        ("view", "{task}"),
        2,
        ("task.toml", "UVMS task", "[vehicle]", "view"),
        UVMS_TASK % "[0, 0, 1]",
    ),
    "tune of a UVMS task": Case(
        ("tune", "{task}", "--out", "{out}", "--quiet"),
        2,
        ("task.toml", "[[scenario]] 1", "UVMS task", "[vehicle]", "tune"),
        f'[tune]\ncontrollers = ["pid"]\n[[scenario]]\ntask = "{UVMS_STATION}"\n'
        "[gains.pid]\nK_P = [1.0, 2.0]\nK_I = [1.0, 2.0]\nK_D = [1.0, 2.0]\n",
    ),
    # issue 16 (narm): any arm's task files: gains sized by its joints, the vehicle's arm
    "gains of the wrong length for the arm": Case(
        RUN,
        2,
        ("task.toml", "[controller.mrc] K_P", "list of 4"),
        '[arm]\nmodel = "alpha5"\n[controller.mrc]\nK_P = [1.0, 2.0, 3.0]\n',
    ),
    # issue 17 (uvmsarm): any arm rides a vehicle that has a mount for it; others refused
    "a UVMS task with an arm the vehicle has no mount for": Case(
        RUN,
        2,
        ("task.toml", "[arm] model = 'generic6'", "no mount", "'alpha5'"),
        '[arm]\nmodel = "generic6"\n[vehicle]\n',
    ),
    "a UVMS task with the paper arm on the Hinsdale vehicle": Case(
        RUN,
        2,
        ("task.toml", "[arm] model = 'paper'", "bluerov2_heavy_hinsdale", "no mount"),
        '[vehicle]\nname = "bluerov2_heavy_hinsdale"\n',
    ),
    # issue 17 (anyview): tuning specs of any arm: ranges per joint, one arm for all scenarios
    "tune ranges of the wrong number for the arm": Case(
        TUNE,
        2,
        ("task.toml", "[gains.mrc] K_D", "4 of them"),
        f'[tune]\ncontrollers = ["mrc"]\n[[scenario]]\ntask = "{ALPHA_LINE}"\n'
        "[gains.mrc]\nK_P = [1.0, 2.0]\nK_D = [[1.0, 2.0], [1.0, 2.0], [1.0, 2.0]]\n",
    ),
    "tune scenarios of two arms": Case(
        TUNE,
        2,
        ("task.toml", "[[scenario]] 2", "4 joints", "have 3"),
        _tune(scenario=f'[[scenario]]\ntask = "{ALPHA_LINE}"'),
    ),
    # issue 16 (plugins): plugins refused at registration (even for --controller mrc) and
    # torques of the wrong kind at the first step, on arm and UVMS tasks
    "plugin calls sys.exit(7)": Case(
        (*_WITH_PLUGIN, *RUN),
        2,
        ("--plugin", "plugin.py", "sys.exit(7)"),
        plugin="import sys\nsys.exit(7)\n",
    ),
    "plugin raises on import": Case(
        (*_WITH_PLUGIN, *RUN), 2, ("plugin.py", "ZeroDivisionError"), plugin="1 / 0\n"
    ),
    "plugin gains without paper()": Case(
        (*_WITH_PLUGIN, *RUN), 2, ("plugin.py", "'bad'", "no paper"), plugin=_plugin(paper="")
    ),
    "plugin gains not a dataclass": Case(
        (*_WITH_PLUGIN, *RUN),
        2,
        ("plugin.py", "'bad'", "gains must be a dataclass"),
        plugin=_plugin().replace("@dataclass(frozen=True)\n", ""),
    ),
    "plugin bad colour": Case(
        (*_WITH_PLUGIN, *RUN),
        2,
        ("plugin.py", "'bad'", "'no-such-colour'", "matplotlib colour"),
        plugin=_plugin(colour="'no-such-colour'"),
    ),
    "plugin label not a string": Case(
        (*_WITH_PLUGIN, *RUN), 2, ("plugin.py", "label", "string"), plugin=_plugin(label="3")
    ),
    "plugin torque None": Case(
        _RUN_BAD, 2, ("controller 'bad'", "plugin.py", "None", "shape (3,)"), plugin=_plugin("None")
    ),
    "plugin torque a string": Case(
        _RUN_BAD, 2, ("controller 'bad'", "'abc'", "shape (3,)"), plugin=_plugin("'abc'")
    ),
    "plugin torque of shape (2,)": Case(
        _RUN_BAD, 2, ("controller 'bad'", "shape (2,)", "shape (3,)"), plugin=_plugin("[1.0, 2.0]")
    ),
    "plugin estimate wrong": Case(
        _RUN_BAD,
        2,
        ("controller 'bad'", "estimate", "shape (3,)"),
        plugin=_plugin().replace("estimate = (np.zeros(3), np.zeros(3))", "estimate = None"),
    ),
    "plugin torque None (UVMS)": Case(
        _RUN_BAD, 2, ("controller 'bad'", "plugin.py", "None"), _UVMS_TASK, plugin=_plugin("None")
    ),
    "plugin torque a string (UVMS)": Case(
        _RUN_BAD, 2, ("controller 'bad'", "'abc'"), _UVMS_TASK, plugin=_plugin("'abc'")
    ),
    "task file of 2 MB": Case(RUN, 2, ("task.toml", "too large"), "[task]\n" + "#\n" * 2**20),
    "store row not JSON (report)": Case(
        REPORT, 2, ("sweep.sqlite", "episode 0 params", "JSON object"), store=_tampered
    ),
    "plugin torque of shape (4,) (UVMS)": Case(
        _RUN_BAD, 2, ("controller 'bad'", "shape (4,)"), _UVMS_TASK, plugin=_plugin("np.ones(4)")
    ),
    # issue 19 (kalman): the Kalman observer design needs a noise to weigh and process noise
    "kalman without sensor noise": Case(
        RUN,
        2,
        ("task.toml", "[sensor] noise_std", "observer_gains", "kalman"),
        "[task]\nduration = 0.5\n[sensor]\nnoise_std = 0.0\n"
        '[controller]\nobserver_gains = "kalman"\n',
    ),
    "kalman negative process noise": Case(
        RUN,
        2,
        ("task.toml", "[controller]", "kalman_disturbance_noise", ">= 0"),
        "[task]\nduration = 0.5\n[controller]\nkalman_disturbance_noise = -1.0\n",
    ),
    "kalman without disturbance process noise": Case(
        RUN,
        2,
        ("task.toml", "[controller]", "kalman_disturbance_noise", "> 0"),
        '[task]\nduration = 0.5\n[controller]\nobserver_gains = "kalman"\n'
        "kalman_disturbance_noise = 0.0\n",
    ),
    # issue 18 (vehfix): the vehicle's thruster model is one of the named ones
    "unknown thruster model": Case(
        RUN,
        2,
        ("task.toml", "[vehicle]", "thruster_model", "'t200'", "'article'"),
        '[task]\nduration = 0.5\n[vehicle]\nthruster_model = "t100"\n',
    ),
    "thruster model not a string": Case(
        RUN,
        2,
        ("task.toml", "[vehicle]", "thruster_model"),
        "[task]\nduration = 0.5\n[vehicle]\nthruster_model = 200\n",
    ),
    # issue 17 (mount): the [vehicle.mount] table places the arm; its position is needed
    "vehicle mount without a position": Case(
        RUN,
        2,
        ("task.toml", "[vehicle.mount]", "position is required"),
        "[task]\nduration = 0.5\n[vehicle.mount]\nquat = [1.0, 0.0, 0.0, 0.0]\n",
    ),
    "vehicle mount zero quaternion": Case(
        RUN,
        2,
        ("task.toml", "[vehicle.mount]", "non-zero quaternion"),
        "[task]\nduration = 0.5\n[vehicle.mount]\nposition = [-0.25, 0.0, -0.35]\n"
        "quat = [0.0, 0.0, 0.0, 0.0]\n",
    ),
    "vehicle mount unknown key": Case(
        RUN,
        2,
        ("task.toml", "[vehicle.mount]", "heading"),
        "[task]\nduration = 0.5\n[vehicle.mount]\nposition = [-0.25, 0.0, -0.35]\nheading = 10.0\n",
    ),
    "vehicle mount position of two numbers": Case(
        RUN,
        2,
        ("task.toml", "[vehicle.mount] position", "3 numbers"),
        "[task]\nduration = 0.5\n[vehicle.mount]\nposition = [-0.25, 0.0]\n",
    ),
    # issue 19 (cmdfilter): the command filter's cutoff, order and observer
    "command filter negative cutoff": Case(
        RUN,
        2,
        ("task.toml", "[controller]", "command_filter", ">= 0"),
        "[task]\nduration = 0.5\n[controller]\ncommand_filter = -1.0\n",
    ),
    "command filter order 0": Case(
        RUN,
        2,
        ("task.toml", "[controller]", "command_filter_order", ">= 1"),
        "[task]\nduration = 0.5\n[controller]\ncommand_filter = 1.0\ncommand_filter_order = 0\n",
    ),
    "command filter on the pd observer": Case(
        RUN,
        2,
        ("task.toml", "[controller]", "command_filter", "predictor"),
        '[task]\nduration = 0.5\n[controller]\nobserver = "pd"\npayload_adaptation = false\n'
        "command_filter = 1.0\n",
    ),
}


def _snapshot(root: Path) -> dict[str, str]:
    """Every path below ``root`` → a hash of its bytes ("dir" for a folder)."""
    out = {}
    for p in sorted(root.rglob("*")):
        key = str(p.relative_to(root))
        out[key] = "dir" if p.is_dir() else hashlib.sha256(p.read_bytes()).hexdigest()
    return out


@pytest.fixture
def read_only(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A folder nothing can be written in (as root: writes in it fail as on a ro mount)."""
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    if os.geteuid() == 0:  # root ignores permissions: refuse like a read-only mount
        real = tempfile.mkdtemp

        def mkdtemp(*args: object, dir: object = None, **kwargs: object) -> str:
            if dir is not None and Path(str(dir)).resolve().is_relative_to(folder.resolve()):
                raise OSError(30, "Read-only file system")
            return real(*args, dir=dir, **kwargs)  # type: ignore[arg-type]

        monkeypatch.setattr(outputs.tempfile, "mkdtemp", mkdtemp)
    yield folder
    folder.chmod(0o755)


def _main(argv: list[str]) -> int:
    """``cli.main``; argparse's own errors (SystemExit) give their status too."""
    try:
        return cli.main(argv)
    except SystemExit as exc:
        return int(exc.code)


@pytest.mark.parametrize("name", list(CASES))
def test_bad_input_is_refused_by_name_and_writes_nothing(
    name: str,
    tmp_path: Path,
    read_only: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    case = CASES[name]
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)  # `--out ''` would write here
    task = work / "task.toml"
    if isinstance(case.task, bytes):
        task.write_bytes(case.task)
    else:
        task.write_text(case.task)
    spec = work / "spec.toml"
    spec.write_text(SPEC_HEAD + case.spec)
    out = work / "out"
    if case.store is not None:
        out.mkdir()
        case.store(out / "sweep.sqlite")
    existing = work / "existing.txt"
    existing.write_text("not a folder\n")
    (work / "clip.mp4").mkdir()
    plugin = work / "plugin.py"
    if case.plugin:
        plugin.write_text(case.plugin)
        monkeypatch.setattr(sys, "dont_write_bytecode", True)  # no __pycache__ beside it
        monkeypatch.delenv(registry.PLUGINS_VARIABLE, raising=False)
        registered = set(controllers.names())
    values = {
        "plugin": str(plugin),
        "task": str(task),
        "spec": str(spec),
        "out": str(out),
        "ro": str(read_only),
        "file": str(existing),
        "clip": str(work / "clip.mp4"),
    }
    argv = [a.format(**values) for a in case.argv]
    before = _snapshot(tmp_path)

    try:
        status = _main(argv)
    finally:
        if case.plugin:  # this process forgets the plugin again
            sys.modules.pop(f"hydroarm_plugin_{plugin.stem}", None)
            for name in set(controllers.names()) - registered:
                controllers.unregister(name)

    err = capsys.readouterr().err
    assert status == case.status, err
    assert "Traceback" not in err
    for word in case.words:
        assert word in err, f"{word!r} not in {err!r}"
    assert _snapshot(tmp_path) == before  # nothing written, nothing changed


# --- the Python API ------------------------------------------------------------------------

_MODEL = AnalyticModel(hydroarm.ArmParams.paper())
_Z = np.zeros(3)


def _make_env(task: object) -> object:
    """issue 16 (uvms): ``hydroarm.gym.make_env(task)`` (gymnasium imported only here)."""
    from hydroarm import gym

    return gym.make_env(task)  # type: ignore[arg-type]


API_CASES: dict[str, tuple[Callable[[], object], type[Exception], tuple[str, ...]]] = {
    "step_rk4 dt < 0": (lambda: _MODEL.step_rk4(_Z, _Z, _Z, -0.01), ParameterError, ("dt", "> 0")),
    "step_rk4 dt nan": (
        lambda: _MODEL.step_rk4(_Z, _Z, _Z, float("nan")),
        ParameterError,
        ("dt", "finite"),
    ),
    "step_rk4 dt 0": (lambda: _MODEL.step_rk4(_Z, _Z, _Z, 0.0), ParameterError, ("dt",)),
    "step_rk4 overflow": (
        lambda: _MODEL.step_rk4(_Z, np.full(3, 1e200), _Z, 0.01),
        StateError,
        ("step_rk4", "overflow", "qd"),
    ),
    "forward_dynamics overflow": (
        lambda: _MODEL.forward_dynamics(_Z, np.full(3, 1e200), _Z),
        StateError,
        ("forward_dynamics", "overflow", "qd"),
    ),
    "inverse_dynamics overflow": (
        lambda: _MODEL.inverse_dynamics(_Z, np.full(3, 1e200), _Z),
        StateError,
        ("inverse_dynamics", "overflow"),
    ),
    "Water density a string": (
        lambda: hydroarm.Water(density="abc"),  # type: ignore[arg-type]
        ParameterError,
        ("water.density", "'abc'"),
    ),
    "Water current strings": (
        lambda: hydroarm.Water(current=("a", "b", "c")),  # type: ignore[arg-type]
        ParameterError,
        ("water.current",),
    ),
    "compare duration 0": (
        lambda: compare.run_comparison(duration=0.0),
        ParameterError,
        ("duration", "> 0"),
    ),
    "check samples 0": (lambda: validation.checks(samples=0), ParameterError, ("samples", ">= 1")),
    # issue 16 (uvms): UVMS tasks in hydroarm.gym; absurd stations from Python
    "gym.make_env of a UVMS task file": (
        lambda: _make_env(UVMS_STATION),
        ParameterError,
        ("uvms_station_line.toml", "UVMS task", "[vehicle]", "hydroarm.gym"),
    ),
    "gym.make_env of a parsed UVMS task": (
        lambda: _make_env(uvms_config.load(UVMS_STATION)),
        ValueError,
        ("UVMSExperiment", "UVMS tasks are not supported by hydroarm.gym"),
    ),
    "VehicleConfig station 1e17 m": (
        lambda: uvms_config.VehicleConfig(station=(1e17, 0.0, 1.0)),
        ParameterError,
        ("station", "10 km"),
    ),
    # issue 17 (arms): hydroarm.arms, an arm from its MJCF file
    "arms.load unknown name": (
        lambda: _arms().load("nope"),
        ParameterError,
        ("unknown arm 'nope'", "paper", "alpha5"),
    ),
    "arms.load missing file": (
        lambda: _arms().load("no/such/arm.xml"),
        ParameterError,
        ("no/such/arm.xml", "no such arm model file"),
    ),
    "arms.load no tool site": (
        lambda: _arms().load("alpha5", tool_site="gripper"),
        ParameterError,
        ("alpha5.xml", "no site named 'gripper'"),
    ),
    "arms.load override of no body": (
        lambda: _arms().load("alpha5", hydro={"elbow": {"volume": 1e-5}}),
        ParameterError,
        ("override of body 'elbow'", "no such link body"),
    ),
    "arms.build_plant unknown mode": (
        lambda: _arms().build_plant("paper", mode="wet"),
        ValueError,
        ("unknown hydrodynamics mode 'wet'",),
    ),
    "arms.inverse unreachable": (
        lambda: _arm_kinematics().inverse(_arms().load("paper"), [3.0, 0.0, 0.0], restarts=0),
        ValueError,
        ("point [3.0, 0.0, 0.0] m is out of reach", "'paper'"),
    ),
    # issue 16 (plugins): registrations refused before they enter the registry
    "register a bad colour": (
        lambda: controllers.register("x", gains=controllers.MRCGains, label="x", colour="nope")(
            lambda exp: None
        ),
        ParameterError,
        ("controller 'x'", "'nope'", "matplotlib colour"),
    ),
    "register gains that are not a class": (
        lambda: controllers.register("x", gains=dict, label="x", colour="red")(lambda exp: None),
        ParameterError,
        ("controller 'x'", "dataclass"),
    ),
    "register a builder that is not callable": (
        lambda: controllers.register("x", gains=controllers.MRCGains, label="x", colour="red")(3),
        ParameterError,
        ("controller 'x'", "callable"),
    ),
    "override uncertainty -0.5": (
        lambda: taskfile.with_overrides(taskfile.parse({}), {"uncertainty": -0.5}),
        ParameterError,
        ("override uncertainty=-0.5", "[plant] uncertainty", "[0, 1)"),
    ),
    "override current a pair": (
        lambda: taskfile.with_overrides(taskfile.parse({}), {"current": (1, 2)}),
        ParameterError,
        ("override current=(1, 2)", "[plant.current]"),
    ),
    "register tunable gains unknown": (
        lambda: controllers.register(
            "x", gains=controllers.MRCGains, label="x", colour="red", tunable=("K_Q",)
        )(lambda exp: None),
        ParameterError,
        ("controller 'x'", "K_Q"),
    ),
    # issue 17 item 4 (loops): the stability analysis built from a task file refuses the
    # loops it does not model, naming the key
    "LoopSettings from a PD-observer task": (
        lambda: _loop_settings(ROOT / "tasks" / "paper" / "line_ideal.toml"),
        ParameterError,
        ("[controller] observer", "'pd'", "predictor"),
    ),
    "LoopSettings from a lagging sensor": (
        lambda: _loop_settings(sensor={"response_model": "lag"}),
        ParameterError,
        ("[sensor] response_model", "'lag'", "delay"),
    ),
    "LoopSettings dead_time < 0": (
        lambda: stability.LoopSettings(dead_time=-1),
        ParameterError,
        ("dead_time", ">= 0"),
    ),
    # issue 17 (generic6): the closed-loop functions of an arm of n ≠ 3 joints refuse
    # vectors of another length, and the paper-only helpers another arm, naming them
    "closed_loop_matrix of a 6-joint arm without settings": (
        lambda: stability.closed_loop_matrix(arm=_arms().load("generic6")),
        ParameterError,
        ("settings", "6 joints", "LoopSettings.from_experiment"),
    ),
    "largest_lag of a 6-joint arm with the paper's 3 gains": (
        lambda: stability.largest_lag(
            settings=stability.LoopSettings(), arm=_arms().load("generic6")
        ),
        ParameterError,
        ("mrc.K_P has 3 values", "6 joints"),
    ),
    "closed_loop_matrix q0 of 3 on a 6-joint arm": (
        lambda: stability.closed_loop_matrix(np.zeros(3), arm=_arms().load("generic6")),
        ParameterError,
        ("q0 must have 6 values",),
    ),
    "pd_observer_matrix of 6 joints, Table 2's 3 gains": (
        lambda: stability.pd_observer_matrix(np.eye(6), ObserverGains.paper()),
        ParameterError,
        ("L has 3 values", "6 joints"),
    ),
    "line_start of a 6-joint arm": (
        lambda: stability.line_start(_arms().load("generic6")),
        ParameterError,
        ("line_start", "the paper's arm only", "ArmModel"),
    ),
    "trajectory_joints of a 6-joint arm": (
        lambda: stability.trajectory_joints("line", arm=_arms().load("generic6")),
        ParameterError,
        ("trajectory_joints", "the paper's arm only"),
    ),
    "stability summary of a 6-joint task": (
        lambda: stability.summary(taskfile.load(ROOT / "tasks" / "generic6" / "line_ideal.toml")),
        ParameterError,
        ("summary", "paper arm's", "'generic6'"),
    ),
    # issue 19 (xcurrent): the negative-stiffness margin of one joint
    "stiffness_margin joint out of range": (
        lambda: stability.stiffness_margin(joint=3),
        ParameterError,
        ("joint", "0, 1 or 2", "3"),
    ),
    "stiffness_margin upper <= 0": (
        lambda: stability.stiffness_margin(upper=0.0),
        ParameterError,
        ("upper", "> 0"),
    ),
}


def _arms():  # issue 17 (arms)
    from hydroarm import arms

    return arms


def _arm_kinematics():  # issue 17 (arms)
    from hydroarm.arms import kinematics

    return kinematics


def _loop_settings(path: Path = LINE_IDEAL, **tables: dict) -> stability.LoopSettings:
    """:meth:`LoopSettings.from_experiment` of a task file with ``tables`` overriding it."""
    from hydroarm import taskfile

    exp = taskfile.load(path)
    env = dataclasses.replace(
        exp.env,
        **{k: dataclasses.replace(getattr(exp.env, k), **v) for k, v in tables.items()},
    )
    return stability.LoopSettings.from_experiment(dataclasses.replace(exp, env=env))


@pytest.mark.parametrize("name", list(API_CASES))
def test_bad_api_input_raises_a_named_error(name: str) -> None:
    call, error, words = API_CASES[name]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow RuntimeWarning on the way
        with pytest.raises(error) as info:
            call()
    for word in words:
        assert word in str(info.value), f"{word!r} not in {info.value}"
    assert "x" not in controllers.names()  # a refused registration leaves nothing
