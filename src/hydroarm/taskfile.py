"""Task files: TOML experiment specs (``tasks/*.toml``) → an :class:`Experiment`.

A task file names every knob of a run. Its tables and keys (units in brackets):

    [task]        trajectory ("line" | "circle"), duration [s], elbow ("up" | "down"),
                  initial_error [m] (desired − actual at t = 0), seed
    [plant]       mode ("paper" | "mujoco" | "none"), timestep [s], uncertainty
                  (relative, plant only), payload [kg], record_every (plant steps)
    [plant.current]  speed [m/s], sideslip [deg], attack [deg] (the mean current)
    [plant.current.gauss_markov]  tau [s], sigma [m/s], start ("stationary" | "mean"):
                  an Ornstein–Uhlenbeck fluctuation around it (hydroarm.currents)
    [actuator]    delay [s], delay_model ("lag" | "transport"), efficiency, saturation
                  [N·m, motor side], gear_ratio, control_period [s]
    [sensor]      period [s], response_time [s], response_model ("delay" | "lag"),
                  noise_mean [rad], noise_std [rad]
    [controller]  observer ("predictor" | "pd"), observer_gains ("bandwidth" |
                  "table2"), observer_bandwidth [rad/s], disturbance_estimate,
                  model_actuator_lag, compensate_sensor_delay, invert_actuator_lag,
                  payload_adaptation, payload_known (true | false),
                  payload_time_constant [s], structure ("reference" | "luenberger"),
                  substeps, pid_anti_windup, observer_init, observer_integrator
                  (see hydroarm.controllers.ControllerOptions; defaults: the working
                  design, ControllerOptions.paper() the paper's literal reading)
    [controller.mrc]  K_P, K_D: diagonals of the backstepping law (3.2)
    [controller.pid]  K_P, K_I, K_D: diagonals of the PID law (4.1)
    [observer]    L, L_D: diagonals of the PD observer (3.2)

Every key is optional (defaults: the paper's values); an unknown key, a value of
the wrong type or out of range is a :class:`TaskFileError` naming the table and key.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from hydroarm.actuators import ActuatorParams
from hydroarm.controllers import ControllerOptions, MRCGains, PIDGains
from hydroarm.currents import GaussMarkovCurrent
from hydroarm.observer import ObserverGains
from hydroarm.params import ParameterError
from hydroarm.sensors import SensorParams
from hydroarm.suite.tracking import CurrentConfig, EnvConfig


class TaskFileError(ParameterError):
    """A task file that cannot be used; the message names the file, table and key."""


@dataclasses.dataclass(frozen=True)
class Experiment:
    """A parsed task file.

    Attributes:
        env: the environment (trajectory, plant, actuator, sensor).
        mrc: gains of the model-reference backstepping controller.
        pid: gains of the PID controller.
        observer: gains of the PD observer (shared by both controllers).
        options: implementation choices of the controllers.
        source: the file it came from, if any.
    """

    env: EnvConfig
    mrc: MRCGains
    pid: PIDGains
    observer: ObserverGains
    options: ControllerOptions = ControllerOptions()
    source: str = ""


_TASK_KEYS = {
    "trajectory": "task",
    "duration": "duration",
    "elbow": "elbow",
    "initial_error": "initial_error",
    "seed": "seed",
}
_PLANT_KEYS = {
    "mode": "mode",
    "timestep": "timestep",
    "uncertainty": "uncertainty",
    "payload": "payload",
    "record_every": "record_every",
}


def _check_type(where: str, value: Any, default: Any) -> Any:
    """``value`` if it has the kind of ``default`` (numbers, strings, 3-lists)."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise TaskFileError(f"{where}: must be true or false, got {value!r}")
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise TaskFileError(f"{where}: must be an integer, got {value!r}")
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise TaskFileError(f"{where}: must be a number, got {value!r}")
        if not math.isfinite(value):
            raise TaskFileError(f"{where}: must be finite, got {value!r}")
        return float(value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise TaskFileError(f"{where}: must be a string, got {value!r}")
        return value
    if isinstance(default, tuple):
        if (
            not isinstance(value, list)
            or len(value) != len(default)
            or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
        ):
            raise TaskFileError(f"{where}: must be a list of {len(default)} numbers, got {value!r}")
        bad = [i for i, v in enumerate(value) if not math.isfinite(v)]
        if bad:
            raise TaskFileError(
                f"{where}: must be finite, got {value!r} (element {bad[0]} is {value[bad[0]]!r})"
            )
        return tuple(float(v) for v in value)
    raise TaskFileError(f"{where}: unsupported value {value!r}")  # pragma: no cover


def _table(doc: Mapping[str, Any], name: str, where: str, parent: str = "") -> Mapping[str, Any]:
    """The sub-table ``name`` of ``doc`` (empty if absent); ``parent`` is doc's dotted name."""
    value = doc.get(name, {})
    if not isinstance(value, Mapping):
        dotted = f"{parent}.{name}" if parent else name
        raise TaskFileError(f"{where}[{dotted}]: must be a table, got {value!r}")
    return value


def _unknown(table: Mapping[str, Any], known: typing.Iterable[str], where: str) -> None:
    extra = sorted(set(table) - set(known))
    if extra:
        raise TaskFileError(
            f"{where}: unknown key {extra[0]!r}; known keys: {', '.join(sorted(known))}"
        )


def _dataclass(cls: type, table: Mapping[str, Any], where: str) -> Any:
    defaults = cls()
    fields = {f.name for f in dataclasses.fields(cls)}
    _unknown(table, fields, where)
    values = {k: _check_type(f"{where} {k}", v, getattr(defaults, k)) for k, v in table.items()}
    try:
        return cls(**values)
    except (ParameterError, ValueError, TypeError) as exc:
        raise TaskFileError(f"{where}: {exc}") from exc


def _gains(cls: type, table: Mapping[str, Any], where: str) -> Any:
    defaults = cls.paper()
    names = {f.name.lower(): f.name for f in dataclasses.fields(cls)}
    _unknown({str(k).lower(): v for k, v in table.items()}, names, where)
    seen: dict[str, str] = {}
    for k in table:
        other = seen.setdefault(str(k).lower(), str(k))
        if other != k:
            raise TaskFileError(
                f"{where}: {other} and {k} name the same gain (keys are case-insensitive); "
                "give it once"
            )
    checked = {
        k: _check_type(f"{where} {k}", v, getattr(defaults, names[str(k).lower()]))
        for k, v in table.items()
    }
    try:
        return cls.from_mapping(checked)
    except (ParameterError, ValueError) as exc:
        raise TaskFileError(f"{where}: {exc}") from exc


def parse(doc: Mapping[str, Any], *, source: str = "") -> Experiment:
    """Build an :class:`Experiment` from a parsed TOML document.

    Raises:
        TaskFileError: an unknown table or key, a wrong type or a bad value.
    """
    at = f"{source}: " if source else ""
    _unknown(
        doc, ("task", "plant", "actuator", "sensor", "controller", "observer"), f"{at}top level"
    )
    base = EnvConfig()
    env_values: dict[str, Any] = {}
    for table_name, keys in (("task", _TASK_KEYS), ("plant", _PLANT_KEYS)):
        table = _table(doc, table_name, at)
        known = set(keys) | ({"current"} if table_name == "plant" else set())
        _unknown(table, known, f"{at}[{table_name}]")
        for key, value in table.items():
            if key == "current":
                continue
            field = keys[key]
            env_values[field] = _check_type(
                f"{at}[{table_name}] {key}", value, getattr(base, field)
            )
    plant_table = _table(doc, "plant", at)
    current_table = dict(_table(plant_table, "current", at, "plant"))
    process = None
    if "gauss_markov" in current_table:
        gm = dict(_table(current_table, "gauss_markov", at, "plant.current"))
        current_table.pop("gauss_markov")
        process = _dataclass(GaussMarkovCurrent, gm, f"{at}[plant.current.gauss_markov]")
    current = _dataclass(CurrentConfig, current_table, f"{at}[plant.current]")
    if process is not None:
        env_values["current_process"] = process
    actuator = _dataclass(ActuatorParams, _table(doc, "actuator", at), f"{at}[actuator]")
    sensor = _dataclass(SensorParams, _table(doc, "sensor", at), f"{at}[sensor]")
    controller = _table(doc, "controller", at)
    option_keys = {f.name for f in dataclasses.fields(ControllerOptions)}
    _unknown(controller, {"mrc", "pid"} | option_keys, f"{at}[controller]")
    options = _dataclass(
        ControllerOptions,
        {k: v for k, v in controller.items() if k in option_keys},
        f"{at}[controller]",
    )
    mrc = _gains(MRCGains, _table(controller, "mrc", at, "controller"), f"{at}[controller.mrc]")
    pid = _gains(PIDGains, _table(controller, "pid", at, "controller"), f"{at}[controller.pid]")
    observer = _gains(ObserverGains, _table(doc, "observer", at), f"{at}[observer]")
    _check_ranges(env_values, actuator, at)
    try:
        env = EnvConfig(current=current, actuator=actuator, sensor=sensor, **env_values)
    except (ParameterError, ValueError) as exc:
        # name the table and key where the message starts with an environment field
        message = str(exc)
        for table, keys in (("task", _TASK_KEYS), ("plant", _PLANT_KEYS)):
            for key, field in keys.items():
                if message.startswith(f"{field} "):
                    message = f"[{table}] {key}{message[len(field) :]}"
        raise TaskFileError(f"{at}{message}") from exc
    return Experiment(env=env, mrc=mrc, pid=pid, observer=observer, options=options, source=source)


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


def load(path: str | Path) -> Experiment:
    """Read and parse a task file.

    Raises:
        TaskFileError: the file is missing, not TOML, or not a valid task.
    """
    _, doc = read_toml(path)
    return parse(doc, source=str(path))


def read_toml(
    path: str | Path, error: type[Exception] = TaskFileError
) -> tuple[str, dict[str, Any]]:
    """The text of a TOML file and its parsed document.

    Args:
        path: the file.
        error: the exception raised, with a message naming the file, when it cannot
            be read or is not valid TOML.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise error(f"{path}: cannot read: {exc.strerror}") from exc
    except UnicodeDecodeError as exc:
        raise error(
            f"{path}: not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at offset "
            f"{exc.start}); TOML files must be UTF-8"
        ) from exc
    try:
        return text, tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML: {exc}") from exc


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

    lines = ["[task]"]
    for key, field in _TASK_KEYS.items():
        lines.append(f"{key} = {fmt(getattr(env, field))}")
    lines += ["", "[plant]"]
    for key, field in _PLANT_KEYS.items():
        lines.append(f"{key} = {fmt(getattr(env, field))}")
    for title, obj in (
        ("plant.current", env.current),
        ("actuator", env.actuator),
        ("sensor", env.sensor),
        ("controller", exp.options),
        ("controller.mrc", exp.mrc),
        ("controller.pid", exp.pid),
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
