"""Every task-file key changes the episode or is refused: no setting accepted and ignored.

Issue 16: UVMS tasks accepted ``[plant.current.gauss_markov]`` and ran the constant
current. Here every key the readers accept (:func:`hydroarm.taskfile.schema` for an
arm task, :func:`hydroarm.uvms.config.schema` for a UVMS task: built from the readers'
own tables, so a new key is enumerated by itself) is set to another valid value and
the short episode is run again: some recorded array must differ from the baseline's.

The changed value is derived from the key's value in the baseline (a boolean flipped,
an integer + 1, a number × 1.5, a list × 1.1 + 0.01), or given in :data:`VALUES`
where that is not valid; a string key must be given there (the test says so). Keys
that act only under other settings get them in both runs (:data:`CONTEXT`); coupled
keys, refused one without the other, change together (:data:`TOGETHER`). A key the
reader refuses for its changed value must be listed in :data:`REFUSED` with the reason,
and one that cannot change a short episode in :data:`NO_EFFECT` (both empty: every key
acts).

Cheap: 0.3 s episodes (three control periods), the MRC's episode unless the key is a
PID's (:func:`controller_of`), the UVMS task's two default schemes.
"""

from __future__ import annotations

import copy
import re
from collections.abc import Mapping
from typing import Any

import numpy as np
import pytest

from hydroarm import controllers, experiment, taskfile
from hydroarm.config import TaskFileError, set_dotted
from hydroarm.episode import DivergedError, run_episode
from hydroarm.uvms import config as uconfig
from hydroarm.uvms import episode as uepisode

#: The baseline task files: 0.3 s, defaults otherwise (the UVMS task starts on its path).
BASE: dict[str, dict[str, Any]] = {
    "arm": {"task": {"duration": 0.3}},
    "uvms": {"task": {"duration": 0.3, "initial_error": [0.0, 0.0, 0.0]}, "vehicle": {}},
}

#: key → the changed value, where the generic change is not valid (or the key is a string).
VALUES: dict[str, Any] = {
    "task.trajectory": "circle",
    "task.duration": 0.4,
    "task.elbow": "down",
    "task.circle.centre": [0.33, 0.43, 0.33],  # the generic change leaves the reach
    "task.circle.radius": 0.22,
    "plant.mode": "none",  # a UVMS task refuses "mujoco"; "none" is valid for both
    "plant.timestep": 0.0005,  # a whole fraction of the control period
    "plant.record_every": 20,  # divides the 100 steps of a control period
    "plant.current.gauss_markov.start": "mean",
    "actuator.dead_time": 0.1,  # whole control periods
    "actuator.efficiency": 0.8,  # in (0, 1]
    "actuator.saturation": 0.5,  # low enough for the MRC's commands to reach it
    "actuator.control_period": 0.05,
    "sensor.period": 0.05,
    "sensor.response_time": 0.2,  # whole sensor periods for the "delay" model
    "sensor.response_model": "lag",
    "controller.structure": "luenberger",
    "controller.observer_init": "reference",
    "controller.observer_integrator": "analytic",
    "controller.observer": "pd",
    "controller.observer_gains": "table2",
    "controller.kalman_velocity_noise": 0.5,  # the default 0 × 1.5 is no change
    "controller.command_filter": 2.0,  # issue 19 (cmdfilter): the default 0 × 1.5 is 0
    "controller.prediction": "frozen",
    "arm.model": "alpha5",  # on a line both arms reach (CONTEXT)
    "arm.tool_site": "tool_centre",  # a site no shipped arm has: refused by name
    "controller.gains": "design",
    "vehicle.schemes": ["coordinated", "free_floating"],
    "vehicle.navigation_period": 0.2,  # whole control periods
    "vehicle.name": "bluerov2_heavy_hinsdale",  # no mount for the paper arm: refused
    "vehicle.thruster_model": "article",  # issue 18 (vehfix): the article's thrusters
    # issue 17 (mount): the arm 5 cm lower than the vehicle's entry puts it; turned 5°
    "vehicle.mount.position": [-0.25, 0.0, -0.40],
    "vehicle.mount.quat": [0.9990482, 0.0, 0.0, 0.0436194],
}

#: key → settings of both runs, under which the key acts.
CONTEXT: dict[str, dict[str, Any]] = {
    **dict.fromkeys(
        ("centre", "radius", "normal", "revolutions", "start_direction"),
        {"task.trajectory": "circle"},
    ),
    "plant.current.sideslip": {"plant.current.speed": 0.5},
    "plant.current.attack": {"plant.current.speed": 0.5},
    # the fluctuation's parameters, changed on a fluctuating current
    "plant.current.gauss_markov.tau": {"plant.current.gauss_markov.sigma": 0.1},
    "plant.current.gauss_markov.sigma": {"plant.current.gauss_markov.tau": 5.0},
    "plant.current.gauss_markov.start": {"plant.current.gauss_markov.sigma": 0.1},
    # these need the payload estimate off (refused with it)
    "controller.observer": {"controller.payload_adaptation": False},
    "controller.payload_known": {"controller.payload_adaptation": False, "plant.payload": 5.0},
    # "structure" is the PD observer's (the predictor has none)
    "controller.structure": {"controller.observer": "pd", "controller.payload_adaptation": False},
    # [observer] L, L_D: the PD observer's gains, and the predictor's with "table2"
    "observer.L": {"controller.observer_gains": "table2"},
    "observer.L_D": {"controller.observer_gains": "table2"},
    # the Alpha-class arm on a line inside both arms' workspaces
    "arm.model": {
        "task.line.start": [0.20, -0.10, 0.68],
        "task.line.end": [0.24, 0.10, 0.60],
        "task.initial_error": [0.02, 0.02, 0.02],
    },
    # the native period runs an MJCF arm's controller (the paper arm's runs in Python):
    # the same episode to rounding, not bit for bit (tests/test_native_controller.py)
    "controller.native": {
        "arm.model": "alpha5",
        "task.line.start": [0.20, -0.10, 0.68],
        "task.line.end": [0.24, 0.10, 0.60],
        "task.initial_error": [0.02, 0.02, 0.02],
    },
    # issue 19 (kalman): the Kalman design's process noise, under that design
    "controller.kalman_disturbance_noise": {"controller.observer_gains": "kalman"},
    "controller.kalman_velocity_noise": {"controller.observer_gains": "kalman"},
    # issue 17 (mount): the quaternion is read with a mount's position (the entry's)
    "vehicle.mount.quat": {"vehicle.mount.position": [-0.25, 0.0, -0.35]},
    # issue 19 (cmdfilter): the filter's order, with a filter
    "controller.command_filter_order": {"controller.command_filter": 2.0},
    # anti-windup shows once the PID's command leaves the saturation it reached
    # (saturated throughout, the clipped commands are equal): five periods
    "controller.pid_anti_windup": {"task.duration": 0.5},
}
CONTEXT = {(f"task.circle.{k}" if "." not in k else k): v for k, v in CONTEXT.items()}

#: key → what the changed run sets with it: the control period and the sensor's period
#: must be equal (either alone is refused).
TOGETHER: dict[str, dict[str, Any]] = {
    "actuator.control_period": {"sensor.period": 0.05},
    "sensor.period": {"actuator.control_period": 0.05},
}

#: key → why the reader refuses its changed value (none: every key has a valid change).
REFUSED: dict[str, str] = {
    "arm.tool_site": "the paper arm's tool site is 'tool'; another name is no site of it",
    "vehicle.name": "the other registered vehicle (bluerov2_heavy_hinsdale) has no mount for "
    "the base task's paper arm: refused by name",
}
#: key → why it cannot change a short episode (none: every key acts on the episode).
NO_EFFECT: dict[str, str] = {}


def controller_of(key: str) -> str:
    """The arm controller whose episode ``key`` acts on: a gains table's, else the MRC."""
    parts = key.split(".")
    if parts[0] == "controller" and len(parts) == 3:
        return parts[1]
    if key == "controller.pid_anti_windup":
        return controllers.PID
    return controllers.MRC


def _lookup(doc: Mapping[str, Any], key: str, default: Any) -> Any:
    node: Any = doc
    for part in key.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return default
        node = node[part]
    return node


def changed_value(key: str, current: Any) -> Any:
    """The other valid value of ``key`` whose value is ``current``."""
    if key in VALUES:
        return VALUES[key]
    if isinstance(current, bool):
        return not current
    if isinstance(current, int):
        return current + 1
    if isinstance(current, float):
        return current * 1.5 if current else 0.05
    if isinstance(current, tuple | list) and all(isinstance(x, int | float) for x in current):
        return [float(x) * 1.1 + 0.01 for x in current]
    raise AssertionError(f"{key} = {current!r}: give it another valid value in VALUES")


def _records(kind: str, doc: dict[str, Any], controller: str) -> dict[Any, dict[str, np.ndarray]]:
    """Every recorded array of the task's episode(s) with the arm's ``controller``."""
    out: dict[Any, dict[str, np.ndarray]] = {}
    if kind == "arm":
        exp = taskfile.parse(doc)
        runs = [(controller, lambda: run_episode(exp.env, experiment.make_policy(exp, controller)))]
    else:
        uexp = uconfig.parse(doc)
        runs = [
            (s, lambda s=s: uepisode.run_episode(uexp, s, controller=controller))
            for s in uexp.vehicle.schemes
        ]
    for name, run in runs:
        try:
            ep, _ = run()
        except DivergedError as exc:
            ep = exc.episode
        out[name] = ep.arrays()
    return out


def _same(a: dict, b: dict) -> bool:
    if a.keys() != b.keys():
        return False
    return all(
        a[k].keys() == b[k].keys()
        and all(
            a[k][f].shape == b[k][f].shape and np.array_equal(a[k][f], b[k][f], equal_nan=True)
            for f in a[k]
        )
        for k in a
    )


SCHEMAS = {"arm": taskfile.schema, "uvms": uconfig.schema}
PARSERS = {"arm": taskfile.parse, "uvms": uconfig.parse}


@pytest.mark.parametrize("kind", ["arm", "uvms"])
def test_every_key_changes_the_episode_or_is_refused(kind: str) -> None:
    baselines: dict[tuple, dict] = {}
    ignored, refused = [], []
    for key, default in SCHEMAS[kind]().items():
        if key in NO_EFFECT:
            continue
        base = copy.deepcopy(BASE[kind])
        for k, v in CONTEXT.get(key, {}).items():
            set_dotted(base, k, v)
        controller = controller_of(key)
        cache = (repr(sorted(CONTEXT.get(key, {}).items())), controller)
        if cache not in baselines:
            baselines[cache] = _records(kind, base, controller)
        doc = copy.deepcopy(base)
        set_dotted(doc, key, changed_value(key, _lookup(base, key, default)))
        for k, v in TOGETHER.get(key, {}).items():
            set_dotted(doc, k, v)
        try:
            PARSERS[kind](copy.deepcopy(doc))
        except TaskFileError as exc:
            if key not in REFUSED:
                refused.append(f"{key}: {exc}")
            continue
        try:
            changed = _records(kind, doc, controller)
        except Exception as exc:
            raise AssertionError(f"{key} = {_lookup(doc, key, None)!r}: {exc}") from exc
        if _same(baselines[cache], changed):
            ignored.append(key)
    assert not refused, "changed values refused (give a valid one in VALUES):\n" + "\n".join(
        refused
    )
    assert not ignored, f"accepted, and the episode did not change: {ignored}"


def _known_keys(message: str) -> set[str]:
    match = re.search(r"known keys: (.*)$", message)
    assert match, message
    return {k.strip().lower() for k in match.group(1).split(",")}


@pytest.mark.parametrize("kind", ["arm", "uvms"])
def test_the_schema_lists_every_key_the_reader_knows(kind: str) -> None:
    """Each table's unknown-key message lists only keys (or tables) the schema has."""
    keys = list(SCHEMAS[kind]())
    tables = {""} | {k.rsplit(".", 1)[0] for k in keys}
    tables |= {t.rsplit(".", 1)[0] for t in tables if "." in t}
    children: dict[str, set[str]] = {t: set() for t in tables}
    for name in set(keys) | (tables - {""}):
        parent, _, child = name.rpartition(".")
        children.setdefault(parent, set()).add(child.lower())
    for table in sorted(tables):
        doc = copy.deepcopy(BASE[kind])
        set_dotted(doc, f"{table}.zz_unknown" if table else "zz_unknown", 1)
        with pytest.raises(TaskFileError, match="unknown key 'zz_unknown'") as info:
            PARSERS[kind](doc)
        listed = _known_keys(str(info.value))
        assert listed <= children[table], (table or "top level", listed - children[table])
