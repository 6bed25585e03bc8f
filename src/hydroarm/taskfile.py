"""Task files: TOML experiment specs (``tasks/*.toml``) → an :class:`Experiment`.

A task file names every knob of a run. Its tables and keys (units in brackets):

    [task]        trajectory ("line" | "circle": hydroarm.trajectories.TRAJECTORIES),
                  duration [s] (also the trajectory's), elbow ("up" | "down"),
                  initial_error [m] (desired − actual at t = 0), seed
    [task.line]   the line's geometry, base frame: start [m], end [m] (3-lists;
                  defaults: the paper's (0.2, 0.6, 0.5) → (0.5, 0.3, 0.2))
    [task.circle] the circle's geometry, base frame: centre [m] (3-list), radius [m],
                  normal (3-list, any length), revolutions, start_direction (3-list,
                  from the centre towards the first point; its part along the normal
                  is dropped) (defaults: Circle.paper(), diameter 0.4 m centred on
                  (0.35, 0.45, 0.35) normal to the line, from its highest point)
                  Each registered trajectory has such a table of its geometry fields
                  (TrajectoryEntry.units); only the chosen trajectory's is used, the
                  others are checked (so that a sweep over trajectory can carry both).
    [plant]       mode ("paper" | "mujoco" | "none"), timestep [s], uncertainty
                  (relative, plant only), payload [kg], record_every (plant steps)
    [plant.current]  speed [m/s], sideslip [deg], attack [deg] (the mean current)
    [plant.current.gauss_markov]  tau [s], sigma [m/s], start ("stationary" | "mean"):
                  an Ornstein–Uhlenbeck fluctuation around it (hydroarm.currents)
    [actuator]    time_constant [s] (first-order lag), dead_time [s] (transport
                  delay, whole control periods), efficiency, saturation [N·m, motor
                  side], gear_ratio, control_period [s], compensate_efficiency
    [sensor]      period [s], response_time [s], response_model ("delay" | "lag"),
                  noise_mean [rad], noise_std [rad]
    [controller]  observer ("predictor" | "pd"), observer_gains ("bandwidth" |
                  "table2" | "kalman"), observer_bandwidth [rad/s],
                  kalman_disturbance_noise [rad/s²/√s], kalman_velocity_noise
                  [rad/s/√s], disturbance_estimate,
                  model_actuator_lag, compensate_sensor_delay, invert_actuator_lag,
                  command_filter [Hz] (0: none), command_filter_order,
                  payload_adaptation, payload_known (true | false),
                  payload_time_constant [s], structure ("reference" | "luenberger"),
                  substeps, prediction ("rk4" | "frozen"), native (true | false: the
                  period in C where it applies), pid_anti_windup, observer_init,
                  observer_integrator
                  (see hydroarm.controllers.ControllerOptions; defaults: the working
                  design, ControllerOptions.paper() the paper's literal reading);
                  gains ("table" | "design": the MRC's and PID's gains designed for
                  the arm by hydroarm.stability.design_gains; the default for the
                  gains an arm of n ≠ 3 joints leaves out)
    [controller.<name>]  the gains of each registered controller
                  (hydroarm.controllers.CONTROLLERS; the keys are the fields of its
                  gains class), shipped:
    [controller.mrc]  K_P, K_D: diagonals of the backstepping law (3.2)
    [controller.pid]  K_P, K_I, K_D: diagonals of the PID law (4.1)
    [observer]    L, L_D: diagonals of the PD observer (3.2) (for n ≠ 3 joints, 16 and
                  10 on every joint by default)

A diagonal is a list of n numbers, n the arm's joints ([arm] model); a list of
another length is refused naming the key.

Every key is optional (defaults: the paper's values); an unknown key, a value of
the wrong type or out of range is a :class:`TaskFileError` naming the table and key;
a key of earlier versions (:data:`RENAMED_KEYS`) one naming what replaced it. A
UVMS task file (a ``[vehicle]`` table, :mod:`hydroarm.uvms.config`) is refused with
:data:`UVMS_NOT_SUPPORTED`: the readers of arm task files do not run vehicles.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from hydroarm import arms, trajectories
from hydroarm.actuators import ActuatorParams
from hydroarm.config import (
    CurrentConfig,
    EnvConfig,
    Experiment,
    TaskFileError,
    check_value,
    dataclass_from,
    gains_from,
    read_toml,
    reject_unknown,
    subtable,
)
from hydroarm.controllers import CONTROLLERS, MRC, PID, ControllerOptions, MRCGains
from hydroarm.currents import GaussMarkovCurrent
from hydroarm.kinematics import WorkspaceError
from hydroarm.observer import ObserverGains
from hydroarm.params import ParameterError
from hydroarm.sensors import SensorParams

__all__ = [
    "Experiment",
    "TaskFileError",
    "check_reach",
    "dumps",
    "load",
    "parse",
    "read_toml",
    "schema",
    "with_overrides",
]

_TASK_KEYS = {
    "trajectory": "trajectory",
    "duration": "duration",
    "elbow": "elbow",
    "initial_error": "initial_error",
    "seed": "seed",
}
#: [arm] keys → EnvConfig fields.
_ARM_KEYS = {"model": "arm", "tool_site": "tool_site"}
_PLANT_KEYS = {
    "mode": "mode",
    "timestep": "timestep",
    "uncertainty": "uncertainty",
    "payload": "payload",
    "record_every": "record_every",
}

#: Keys of earlier task files, table → key → what replaced it (for the error message).
RENAMED_KEYS: dict[str, dict[str, str]] = {
    "actuator": dict.fromkeys(
        ("delay", "delay_model"),
        'replaced by time_constant [s] (the first-order lag, delay_model = "lag") and '
        'dead_time [s] (a transport delay, delay_model = "transport"): delay = 0.2 is '
        'time_constant = 0.2; delay_model = "transport" with delay = 0.2 is '
        "time_constant = 0.0, dead_time = 0.2",
    ),
}


#: The refusal of a UVMS task file where an arm task file is needed (``view``, ``tune``,
#: :mod:`hydroarm.gym`: everything that reads task files with :func:`parse`).
UVMS_NOT_SUPPORTED = (
    "a UVMS task file (it has a [vehicle] table): not supported here; UVMS tasks run with "
    "hydroarm run and hydroarm sweep (view, tune and hydroarm.gym take arm task files)"
)


def _reject_renamed(doc: Mapping[str, Any], at: str) -> None:
    """A :class:`TaskFileError` for the first key of :data:`RENAMED_KEYS` in ``doc``."""
    for table, keys in RENAMED_KEYS.items():
        for key, hint in keys.items():
            if key in subtable(doc, table, at):
                raise TaskFileError(f"{at}[{table}] {key}: {hint}")


def parse(doc: Mapping[str, Any], *, source: str = "") -> Experiment:
    """Build an :class:`Experiment` from a parsed TOML document.

    Raises:
        TaskFileError: an unknown table or key, a wrong type or a bad value.
    """
    at = f"{source}: " if source else ""
    if "vehicle" in doc:  # hydroarm.uvms.config reads these, [vehicle] taken out
        raise TaskFileError(f"{at}{UVMS_NOT_SUPPORTED}")
    reject_unknown(
        doc,
        ("arm", "task", "plant", "actuator", "sensor", "controller", "observer"),
        f"{at}top level",
    )
    _reject_renamed(doc, at)
    base = EnvConfig()
    env_values: dict[str, Any] = {}
    nested = {"task": set(trajectories.TRAJECTORIES), "plant": {"current"}}
    for table_name, keys in (("task", _TASK_KEYS), ("plant", _PLANT_KEYS)):
        table = subtable(doc, table_name, at)
        reject_unknown(table, set(keys) | nested[table_name], f"{at}[{table_name}]")
        for key, value in table.items():
            if key in nested[table_name]:
                continue
            field = keys[key]
            env_values[field] = check_value(
                f"{at}[{table_name}] {key}", value, getattr(base, field)
            )
    env_values.update(_arm(subtable(doc, "arm", at), source, at))
    geometries = {
        name: _geometry(entry, subtable(subtable(doc, "task", at), name, at, "task"), at)
        for name, entry in trajectories.TRAJECTORIES.items()
        if name in subtable(doc, "task", at)
    }
    chosen = env_values.get("trajectory", base.trajectory)
    if chosen in geometries:
        env_values["geometry"] = geometries[chosen]
    plant_table = subtable(doc, "plant", at)
    current_table = dict(subtable(plant_table, "current", at, "plant"))
    process = None
    if "gauss_markov" in current_table:
        gm = dict(subtable(current_table, "gauss_markov", at, "plant.current"))
        current_table.pop("gauss_markov")
        process = dataclass_from(GaussMarkovCurrent, gm, f"{at}[plant.current.gauss_markov]")
    current = dataclass_from(CurrentConfig, current_table, f"{at}[plant.current]")
    if process is not None:
        env_values["current_process"] = process
    actuator = dataclass_from(ActuatorParams, subtable(doc, "actuator", at), f"{at}[actuator]")
    sensor = dataclass_from(SensorParams, subtable(doc, "sensor", at), f"{at}[sensor]")
    controller = subtable(doc, "controller", at)
    option_keys = {f.name for f in dataclasses.fields(ControllerOptions)}
    reject_unknown(controller, set(CONTROLLERS) | option_keys | {"gains"}, f"{at}[controller]")
    design = controller.get("gains", "table")
    if design not in GAINS_SOURCES:
        raise TaskFileError(
            f"{at}[controller] gains: must be one of {', '.join(map(repr, GAINS_SOURCES))}, "
            f"got {design!r}"
        )
    options = dataclass_from(
        ControllerOptions,
        {k: v for k, v in controller.items() if k in option_keys},
        f"{at}[controller]",
    )
    _check_ranges(env_values, actuator, at)
    if options.observer_gains == "kalman" and sensor.noise_std <= 0.0:
        raise TaskFileError(
            f'{at}[sensor] noise_std: must be > 0 rad with [controller] observer_gains = "kalman" '
            f"(the filter's measurement noise), got {sensor.noise_std!r}"
        )
    try:
        env = EnvConfig(current=current, actuator=actuator, sensor=sensor, **env_values)
    except (ParameterError, ValueError) as exc:
        # name the table and key where the message starts with an environment field
        message = str(exc)
        for table, keys in (("arm", _ARM_KEYS), ("task", _TASK_KEYS), ("plant", _PLANT_KEYS)):
            for key, field in keys.items():
                if message.startswith(f"{field} "):
                    message = f"[{table}] {key}{message[len(field) :]}"
        raise TaskFileError(f"{at}{message}") from exc
    n = env.n
    shipped = {MRC: "mrc", PID: "pid"}
    for name, entry in CONTROLLERS.items():  # the tables' own values first, by name
        table = subtable(controller, name, at, "controller")
        gains_from(entry.gains, table, f"{at}[controller.{name}]", n=n, base=entry.gains.paper())
    designed = None
    if design == "design" or n != 3:
        # the shipped controllers' gains the file leaves out: designed for this arm
        missing = [c for c in shipped if c not in controller or design == "design"]
        if missing:
            designed = _designed(env, options, source, at)
    gains = {}
    for name, entry in CONTROLLERS.items():
        base = None
        if designed is not None and name in shipped:
            base = designed.mrc if name == MRC else designed.pid
        table = subtable(controller, name, at, "controller")
        where = f"{at}[controller.{name}]"
        gains[name] = gains_from(entry.gains, table, where, n=n, base=base)
    observer_base = None if n == 3 else ObserverGains(L=(16.0,) * n, L_D=(10.0,) * n)
    observer = gains_from(
        ObserverGains, subtable(doc, "observer", at), f"{at}[observer]", n=n, base=observer_base
    )
    return Experiment(env=env, gains=gains, observer=observer, options=options, source=source)


@dataclasses.dataclass(frozen=True)
class _GainsSource:
    """The ``[controller] gains`` key, for :func:`schema`."""

    gains: str = "table"


#: ``[controller] gains``: "table" (the tables' values, the paper's Table 2 where left
#: out: the default for the paper's arm) or "design" (designed for the arm by
#: :func:`hydroarm.stability.design_gains`; the default for the gains an arm of n ≠ 3
#: joints leaves out)
GAINS_SOURCES = ("table", "design")


def _designed(env: EnvConfig, options: ControllerOptions, source: str, at: str) -> Any:
    """The MRC and PID gains :func:`hydroarm.stability.design_gains` gives ``env``'s arm."""
    from hydroarm import stability

    n = env.n
    seed = Experiment(
        env=env,
        gains={MRC: MRCGains(K_P=(1.0,) * n, K_D=(1.0,) * n)},
        options=options,
        source=source,
    )
    check_reach(env, source=source)  # a path out of reach is named as such
    try:
        return stability.design_gains(seed)
    except (ParameterError, ValueError) as exc:
        raise TaskFileError(f'{at}[controller] gains = "design": {exc}') from exc


def _arm(table: Mapping[str, Any], source: str, at: str) -> dict[str, Any]:
    """The EnvConfig fields of ``[arm]``: the model by name, or its file's absolute path.

    A path that is not absolute is taken relative to the task file's folder.
    """
    reject_unknown(table, set(_ARM_KEYS), f"{at}[arm]")
    values = {}
    for key, field in _ARM_KEYS.items():
        if key in table:
            values[field] = check_value(f"{at}[arm] {key}", table[key], "")
    model = values.get("arm")
    if model is not None and model not in arms.ARMS:
        path = Path(model).expanduser()
        if not path.is_absolute() and source:
            path = Path(source).resolve().parent / path
        values["arm"] = str(path)
    if values.get("arm", "paper") != "paper" or values.get("tool_site", "tool") != "tool":
        # the model is loaded here: a bad name, file or site is refused by name
        try:
            arms.load(values.get("arm", "paper"), tool_site=values.get("tool_site", "tool"))
        except arms.ArmError as exc:
            raise TaskFileError(f"{at}[arm] model: {exc}") from exc
    return values


def schema() -> dict[str, Any]:
    """Every key :func:`parse` reads, dotted (``"plant.current.speed"``) → its default.

    Built from the same tables, registries and dataclasses as :func:`parse` (a new
    field of one of them is listed by itself): every trajectory's geometry table,
    ``[plant.current.gauss_markov]`` and every registered controller's gains table.
    The tests set each key to another valid value and require the episode to change
    (a task file never accepts a setting and ignores it).
    """
    env = EnvConfig()
    keys: dict[str, Any] = {}
    for table, fields in (("arm", _ARM_KEYS), ("task", _TASK_KEYS), ("plant", _PLANT_KEYS)):
        keys.update({f"{table}.{key}": getattr(env, field) for key, field in fields.items()})
    for name, entry in trajectories.TRAJECTORIES.items():
        geometry = entry.paper()
        keys.update({f"task.{name}.{key}": getattr(geometry, key) for key in entry.units})
    tables = [
        ("plant.current", CurrentConfig()),
        ("plant.current.gauss_markov", GaussMarkovCurrent()),
        ("actuator", ActuatorParams()),
        ("sensor", SensorParams()),
        ("controller", ControllerOptions()),
        *((f"controller.{name}", entry.gains.paper()) for name, entry in CONTROLLERS.items()),
        ("controller", _GainsSource()),
        ("observer", ObserverGains.paper()),
    ]
    for table, defaults in tables:
        keys.update(
            {f"{table}.{f.name}": getattr(defaults, f.name) for f in dataclasses.fields(defaults)}
        )
    return keys


def _geometry(entry: trajectories.TrajectoryEntry, table: Mapping[str, Any], at: str) -> Any:
    """The geometry of ``[task.<name>]``: the entry's default with the table's values."""
    where = f"{at}[task.{entry.name}]"
    reject_unknown(table, entry.units, where)
    return dataclass_from(entry.cls, table, where, defaults=entry.paper())


#: Task seeds are 32-bit unsigned integers (numpy's legacy ``RandomState``).
SEED_LIMIT = 2**32


def _check_ranges(values: Mapping[str, Any], actuator: ActuatorParams, at: str) -> None:
    """Range checks of [task] and [plant] values that EnvConfig would not catch by name.

    Raises:
        TaskFileError: a seed outside [0, 2³²), an uncertainty outside [0, 1), or a
            duration that is not a whole number of control periods.
    """
    seed = values.get("seed", 0)
    if not 0 <= seed < SEED_LIMIT:
        raise TaskFileError(f"{at}[task] seed: must be in [0, 2**32), got {seed}")
    uncertainty = values.get("uncertainty", 0.0)
    if not 0.0 <= uncertainty < 1.0:
        raise TaskFileError(
            f"{at}[plant] uncertainty: must be in [0, 1) (a relative error; 0.1 is 10 %), "
            f"got {uncertainty!r}"
        )
    duration = values.get("duration", EnvConfig.duration)
    period = actuator.control_period
    if duration > 0 and period > 0:
        periods = duration / period
        if abs(periods - round(periods)) > 1e-9 * max(1.0, periods) or round(periods) < 1:
            lower = max(1, math.floor(periods)) * period
            raise TaskFileError(
                f"{at}[task] duration: {duration!r} s is {periods:.6g} control periods "
                f"([actuator] control_period = {period!r} s); it must be a whole number, "
                f"e.g. {lower:.6g} or {math.ceil(periods) * period:.6g}"
            )


def check_reach(env: EnvConfig, *, source: str = "") -> None:
    """Check that the arm can follow ``env``'s path and start at its initial point.

    What ``hydroarm run`` checks before it simulates (and what a sweep or a tuning
    spec checks of each of its tasks before anything runs): every point of the path
    within reach and away from singularities (:func:`hydroarm.trajectories.validate`),
    and the initial point p_d(0) − initial_error reachable. The check is inverse
    kinematics along the path, so its verdict is cached per distinct path, elbow and
    initial error (a sweep of many points over few geometries checks each once).

    Args:
        env: the environment (its nominal arm, path, elbow and initial error).
        source: the task file, for the message.

    Raises:
        TaskFileError: naming the file and ``[task.<trajectory>]`` (a point of the path
            out of reach or near a singularity) or ``[task] initial_error`` (the
            initial point out of reach).
    """
    at = f"{source}: " if source else ""
    key = (env.nominal_arm(), env.path(), env.elbow, tuple(env.initial_error))
    try:
        where, problem = _reach_problem(*key)
    except TypeError:  # an unhashable geometry (a plugin's trajectory): no cache
        where, problem = _reach_problem.__wrapped__(*key)
    if problem:
        table = f"[task.{env.trajectory}]" if where == "path" else "[task] initial_error"
        raise TaskFileError(f"{at}{table}: {problem}")


@functools.lru_cache(maxsize=1024)
def _reach_problem(
    arm: Any, path: trajectories.Trajectory, elbow: str, error: tuple[float, ...]
) -> tuple[str, str]:
    """("path" | "start", the message) of what is out of reach; ("", "") if nothing is."""
    try:
        trajectories.validate(arm, path, elbow=elbow)
    except WorkspaceError as exc:
        return "path", f"the path is out of the arm's reach: {exc}"
    try:
        trajectories.initial_joints(arm, path, error, elbow=elbow)
    except WorkspaceError as exc:
        return "start", str(exc)
    return "", ""


def load(path: str | Path) -> Experiment:
    """Read and parse a task file.

    Raises:
        TaskFileError: the file is missing, not TOML, or not a valid task.
    """
    _, doc = read_toml(path)
    return parse(doc, source=str(path))


def dumps(exp: Experiment) -> str:
    """The experiment as a task file (every knob written out)."""
    env = exp.env

    def fmt(v: Any) -> str:
        if isinstance(v, str):
            return f'"{v}"'
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, tuple | list):
            return "[" + ", ".join(fmt(x) for x in v) + "]"
        return repr(v)

    lines = ["[arm]"]
    for key, field in _ARM_KEYS.items():
        lines.append(f"{key} = {fmt(getattr(env, field))}")
    lines += ["", "[task]"]
    for key, field in _TASK_KEYS.items():
        lines.append(f"{key} = {fmt(getattr(env, field))}")
    path = env.path()
    lines += ["", f"[task.{env.trajectory}]"]
    for key in trajectories.get(env.trajectory).units:
        lines.append(f"{key} = {fmt(getattr(path, key))}")
    lines += ["", "[plant]"]
    for key, field in _PLANT_KEYS.items():
        lines.append(f"{key} = {fmt(getattr(env, field))}")
    for title, obj in (
        ("plant.current", env.current),
        ("actuator", env.actuator),
        ("sensor", env.sensor),
        ("controller", exp.options),
        *((f"controller.{name}", gains) for name, gains in exp.gains.items()),
        ("observer", exp.observer),
    ):
        lines += ["", f"[{title}]"]
        for f in dataclasses.fields(obj):
            lines.append(f"{f.name} = {fmt(getattr(obj, f.name))}")
        if title == "plant.current" and env.current_process is not None:
            lines += ["", "[plant.current.gauss_markov]"]
            for f in dataclasses.fields(env.current_process):
                lines.append(f"{f.name} = {fmt(getattr(env.current_process, f.name))}")
    return "\n".join(lines) + "\n"


#: EnvConfig fields set by a whole table of the task file (the others are keys of
#: [task] and [plant]); ``geometry`` is ``[task.<trajectory>]``.
_TABLE_FIELDS = {
    "current": "plant.current",
    "current_process": "plant.current.gauss_markov",
    "actuator": "actuator",
    "sensor": "sensor",
}


def _plain(value: Any) -> Any:
    """``value`` as a TOML document holds it: numpy scalars → Python, tuples → lists."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, tuple | list | np.ndarray):
        return [_plain(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    return value


def _location(field: str, trajectory: str) -> tuple[str, str | None]:
    """Where a task file sets the EnvConfig ``field``: (table, key), key None for a table."""
    for table, keys in (("task", _TASK_KEYS), ("plant", _PLANT_KEYS)):
        for key, name in keys.items():
            if name == field:
                return table, key
    if field == "geometry":
        return f"task.{trajectory}", None
    return _TABLE_FIELDS[field], None


def _table_value(field: str, value: Any, table: str, trajectory: str) -> dict[str, Any] | None:
    """A table-valued override as the table's keys (None: drop the table)."""
    if value is None and field in ("current_process", "geometry"):
        return None
    if isinstance(value, Mapping):
        return _plain(value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        keys = (
            trajectories.get(trajectory).units
            if field == "geometry"
            else [f.name for f in dataclasses.fields(value)]
        )
        return {k: _plain(getattr(value, k)) for k in keys}
    kinds = {
        "current": "CurrentConfig",
        "current_process": "GaussMarkovCurrent or None",
        "actuator": "ActuatorParams",
        "sensor": "SensorParams",
        "geometry": "trajectory dataclass or None",
    }
    raise TaskFileError(
        f"override {field}={value!r}: must be a {kinds[field]} or a mapping of the [{table}] keys"
    )


def with_overrides(exp: Experiment, overrides: Mapping[str, Any]) -> Experiment:
    """``exp`` with fields of its :class:`EnvConfig` replaced, checked as a task file is.

    Each override is written into the experiment's task file (:func:`dumps`) at the
    key that sets the field (``seed`` → ``[task] seed``, ``uncertainty`` → ``[plant]
    uncertainty``; ``current``, ``actuator``, ``sensor``, ``current_process`` and
    ``geometry`` a whole table, given as the dataclass or a mapping of some of its
    keys) and the file is parsed again, so the task file's validators see every value
    (types, finiteness, ranges, a duration of whole control periods). numpy scalars
    count as the Python numbers they hold.

    Args:
        exp: the experiment.
        overrides: EnvConfig field → value.

    Raises:
        TaskFileError: an unknown field, or a value the task file would refuse; the
            message names the keyword (``override uncertainty=-0.5: [plant]
            uncertainty: must be in [0, 1) ...``).
    """
    if not overrides:
        return exp
    fields = {f.name for f in dataclasses.fields(EnvConfig)}
    unknown = sorted(set(overrides) - fields)
    if unknown:
        raise TaskFileError(f"unknown EnvConfig override(s) {unknown}; known: {sorted(fields)}")
    doc = tomllib.loads(dumps(exp))
    trajectory = _plain(overrides.get("trajectory", exp.env.trajectory))
    if not isinstance(trajectory, str) or trajectory not in trajectories.TRAJECTORIES:
        raise TaskFileError(
            f"override trajectory={trajectory!r}: [task] trajectory must be one of "
            f"{trajectories.names()}"
        )
    if trajectory != exp.env.trajectory:  # the old geometry does not apply
        doc["task"].pop(exp.env.trajectory, None)
    where: dict[str, str] = {}
    for field, value in overrides.items():
        table, key = _location(field, trajectory)
        node = doc
        parts = table.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        if key is not None:
            node.setdefault(parts[-1], {})[key] = _plain(value)
            where[field] = f"[{table}] {key}"
            continue
        keys = _table_value(field, value, table, trajectory)
        if keys is None:
            node.pop(parts[-1], None)
        else:
            node.setdefault(parts[-1], {}).update(keys)
        where[field] = f"[{table}]"
    try:
        return dataclasses.replace(parse(doc), source=exp.source)
    except TaskFileError as exc:
        message = str(exc)
        named = [f for f, w in where.items() if w in message] or list(overrides)
        given = ", ".join(f"{f}={overrides[f]!r}" for f in named)
        raise TaskFileError(f"override {given}: {message}") from exc
