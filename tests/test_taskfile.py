"""Task files: the shipped ones parse, dumps/parse round-trips, mistakes are named."""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path

import numpy as np
import pytest

from hydroarm import experiment, kinematics, taskfile, trajectories
from hydroarm.actuators import ActuatorParams
from hydroarm.controllers import ControllerOptions, MRCGains, PIDGains
from hydroarm.currents import GaussMarkovCurrent
from hydroarm.kinematics import WorkspaceError
from hydroarm.observer import ObserverGains
from hydroarm.plant import models_dir
from hydroarm.sensors import SensorParams
from hydroarm.suite import CurrentConfig, EnvConfig, build_environment
from hydroarm.taskfile import Experiment, TaskFileError
from hydroarm.trajectories import Circle, Line

TASKS = Path(__file__).resolve().parents[1] / "tasks"
#: the top-level tables of a task file
TASK_TABLES = {"task", "plant", "actuator", "sensor", "controller", "observer"}
#: task files: the TOML files of tasks/ made of those tables only (tasks/ also holds
#: other specifications, e.g. sweeps ([sweep], [axes]) and tuning ([tune]))
TASK_FILES = sorted(
    p for p in TASKS.glob("*.toml") if set(tomllib.loads(p.read_text())) <= TASK_TABLES
)
#: the paper's four tasks with its literal reading (the working design is in tasks/)
PAPER_FILES = sorted((TASKS / "paper").glob("*.toml"))
PAPER_DURATION = {
    "line": trajectories.Line.paper().duration,
    "circle": trajectories.Circle.paper().duration,
}


def test_there_are_task_files() -> None:
    names = {p.name for p in TASK_FILES}
    assert {
        "line_ideal.toml",
        "line_disturbed.toml",
        "circle_ideal.toml",
        "circle_disturbed.toml",
    } <= names


@pytest.mark.parametrize("path", TASK_FILES, ids=lambda p: p.name)
def test_every_task_file_parses(path: Path) -> None:
    exp = taskfile.load(path)
    assert isinstance(exp, Experiment)
    assert exp.source == str(path)
    # the paper's tasks are named <trajectory>_<condition> and equal the presets,
    # run over the trajectory's own duration (line 10 s, circle one turn in 20 s)
    task, condition = path.stem.split("_")
    preset = EnvConfig.preset(task, condition)
    assert exp.env == dataclasses.replace(preset, duration=PAPER_DURATION[task])
    assert exp.mrc == MRCGains.paper()
    assert exp.pid == PIDGains.paper()
    assert exp.observer == ObserverGains.paper()
    # the shipped tasks run the working design, the defaults of ControllerOptions
    assert exp.options == ControllerOptions()
    # and they round-trip
    again = taskfile.parse(tomllib.loads(taskfile.dumps(exp)), source=exp.source)
    assert again == exp


def test_paper_folder_holds_the_same_four_tasks_with_the_literal_reading() -> None:
    assert [p.name for p in PAPER_FILES] == [
        "circle_disturbed.toml",
        "circle_ideal.toml",
        "line_disturbed.toml",
        "line_ideal.toml",
    ]
    for path in PAPER_FILES:
        literal, working = taskfile.load(path), taskfile.load(TASKS / path.name)
        # every physical setting and gain the same, only the controller's build differs
        assert literal.env == working.env
        assert (literal.mrc, literal.pid, literal.observer) == (
            working.mrc,
            working.pid,
            working.observer,
        )
        assert literal.options == ControllerOptions.paper()
        assert literal.options.observer == "pd" and not literal.options.payload_adaptation


def _changed_everywhere() -> Experiment:
    """An experiment in which every knob differs from its default."""
    period = 0.04
    env = EnvConfig(
        trajectory="circle",
        geometry=Circle(
            centre=(0.3, 0.4, 0.3),
            radius=0.15,
            normal=(0.0, 0.6, 0.8),
            duration=7.52,
            revolutions=2.0,
            start_direction=(1.0, 0.0, 0.0),
        ),
        duration=7.52,
        elbow="down",
        initial_error=(0.05, -0.1, 0.2),
        seed=7,
        mode="mujoco",
        timestep=0.002,
        uncertainty=0.05,
        payload=2.5,
        current=CurrentConfig(speed=0.3, sideslip=10.0, attack=-20.0),
        current_process=GaussMarkovCurrent(tau=2.0, sigma=0.05, start="mean"),
        actuator=ActuatorParams(
            time_constant=0.05,
            dead_time=0.12,
            efficiency=0.9,
            saturation=4.0,
            gear_ratio=80.0,
            control_period=period,
            compensate_efficiency=True,
        ),
        sensor=SensorParams(
            period=period,
            response_time=0.05,
            response_model="lag",
            noise_mean=0.002,
            noise_std=0.003,
        ),
        record_every=4,
        # the paper arm as an MJCF file (any arm's code path), another site as the tool
        arm=str(models_dir() / "arm.xml"),
        tool_site="link3_cob",
    )
    options = ControllerOptions(
        structure="luenberger",
        model_actuator_lag=False,
        compensate_sensor_delay=False,
        substeps=3,
        pid_anti_windup=True,
        observer_init="reference",
        observer_integrator="analytic",
        observer="pd",
        observer_gains="table2",
        observer_bandwidth=5.5,
        kalman_disturbance_noise=2.5,
        kalman_velocity_noise=0.3,
        disturbance_estimate=False,
        invert_actuator_lag=False,
        payload_adaptation=False,
        payload_time_constant=2.0,
        payload_known=True,
        predict_law=False,
        native=False,
    )
    return Experiment(
        env=env,
        gains={
            "mrc": MRCGains(K_P=(1.0, 2.0, 3.0), K_D=(0.5, 0.6, 0.7)),
            "pid": PIDGains(K_P=(10.0, 20.0, 30.0), K_D=(1.0, 2.0, 3.0), K_I=(0.1, 0.2, 0.3)),
        },
        observer=ObserverGains(L=(4.0, 5.0, 6.0), L_D=(7.0, 8.0, 9.0)),
        options=options,
        source="changed.toml",
    )


def _leaves(obj: object, prefix: str = "") -> dict[str, object]:
    out: dict[str, object] = {}
    for f in dataclasses.fields(obj):  # type: ignore[arg-type]
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            out.update(_leaves(value, f"{prefix}{f.name}."))
        elif isinstance(value, dict):  # Experiment.gains: controller name -> gains
            for name, gains in value.items():
                out.update(_leaves(gains, f"{prefix}{f.name}.{name}."))
        else:
            out[f"{prefix}{f.name}"] = value
    return out


def test_dumps_then_parse_round_trips_every_knob() -> None:
    exp = _changed_everywhere()
    default = Experiment(
        env=EnvConfig(),
        gains={"mrc": MRCGains.paper(), "pid": PIDGains.paper()},
        observer=ObserverGains.paper(),
    )
    changed, base = _leaves(exp), _leaves(default)
    # (a knob that is None by default and set here has leaves the default lacks)
    # (the command filter needs the predictor observer, this experiment has the PD
    # one: the filter's round trip is tests/test_command_filter.py's; issue 19 cmdfilter;
    # so does the "frozen" prediction: tests/test_native_controller.py's)
    fixed = (
        "source",
        "options.command_filter",
        "options.command_filter_order",
        "options.prediction",
    )
    same = [k for k in changed if k not in fixed and k in base and changed[k] == base[k]]
    assert not same, f"the round-trip experiment should change these knobs too: {same}"
    text = taskfile.dumps(exp)
    again = taskfile.parse(tomllib.loads(text), source=exp.source)
    assert again == exp
    assert _leaves(again) == changed
    # and dumps is a fixed point
    assert taskfile.dumps(again) == text


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "task.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("text", "named"),
    [
        ("[plant]\ntimestepp = 0.001\n", ["[plant]", "timestepp"]),
        ("[plantt]\ntimestep = 0.001\n", ["plantt"]),
        ('[plant]\ntimestep = "abc"\n', ["[plant] timestep", "abc"]),
        ("[plant]\ntimestep = 0.0\n", ["timestep", "> 0"]),
        ("[plant]\ntimestep = -0.001\n", ["timestep", "> 0"]),
        ('[plant]\nmode = "wavy"\n', ["mode", "wavy"]),
        ('[task]\nelbow = "sideways"\n', ["elbow", "sideways"]),
        ('[task]\ntrajectory = "spiral"\n', ["spiral"]),
        ("[task]\ninitial_error = [0.1, 0.3]\n", ["initial_error", "3 numbers"]),
        ("[task]\nseed = 1.5\n", ["seed", "integer"]),
        ("[actuator]\nefficiency = 1.5\n", ["[actuator]", "efficiency"]),
        ("[actuator]\ndead_time = 0.05\n", ["[actuator]", "dead_time", "control_period"]),
        ("[actuator]\ndelay = 0.2\n", ["[actuator] delay", "time_constant", "dead_time"]),
        (
            '[actuator]\ndelay_model = "transport"\n',
            ["[actuator] delay_model", "time_constant", "dead_time"],
        ),
        ("[sensor]\nperiod = 0.05\n", ["sensor.period", "control period"]),
        ("[controller]\nsubsteps = 0\n", ["[controller]", "substeps"]),
        ("[controller.mrc]\nK_Q = [1.0, 2.0, 3.0]\n", ["[controller.mrc]", "k_q"]),
        ("[controller.pid]\nK_P = [-1.0, 2.0, 3.0]\n", ["[controller.pid]", "K_P"]),
        ("[plant.current]\nspeeed = 1.0\n", ["[plant.current]", "speeed"]),
        ("[plant\n", ["not valid TOML"]),
    ],
    ids=lambda v: v if isinstance(v, str) else None,
)
def test_mistakes_are_task_file_errors_naming_the_key(
    tmp_path: Path, text: str, named: list[str]
) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(TaskFileError) as info:
        taskfile.load(path)
    message = str(info.value)
    assert str(path) in message
    for part in named:
        assert part in message, (part, message)


def test_missing_file_is_a_task_file_error(tmp_path: Path) -> None:
    path = tmp_path / "nope.toml"
    with pytest.raises(TaskFileError, match="nope.toml"):
        taskfile.load(path)


@pytest.mark.parametrize(
    ("initial_error", "point"),
    [
        # p_d(0) = (0.2, 0.6, 0.5) m; the start p_d(0) − e0 is out of the 0.8 m reach
        ((-1.0, -1.0, -1.0), "(1.2, 1.6, 1.5)"),
        ((0.2, 0.6, -0.5), "(0, 0, 1)"),  # 0.906 m from joint 2: just out
    ],
)
def test_unreachable_start_is_named_before_any_episode(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    initial_error: tuple[float, float, float],
    point: str,
) -> None:
    text = '[task]\ntrajectory = "line"\nduration = 10.0\ninitial_error = [{}]\n'.format(
        ", ".join(repr(x) for x in initial_error)
    )
    exp = taskfile.load(_write(tmp_path, text))  # a well-formed file ...

    def no_episode(*args: object, **kwargs: object) -> None:
        raise AssertionError("an episode ran before the start point was checked")

    monkeypatch.setattr(experiment, "run_episode", no_episode)
    with pytest.raises(WorkspaceError) as info:  # ... whose start cannot be reached
        experiment.run(exp, out=tmp_path / "out")
    message = str(info.value)
    assert "initial point" in message
    assert point in message
    assert "out of reach" in message
    assert not (tmp_path / "out").exists()


def test_reachable_variants_are_accepted(tmp_path: Path) -> None:
    # the paper's initial error on the elbow-down branch, a shorter line: fine
    text = '[task]\nelbow = "down"\nduration = 3.0\ninitial_error = [0.1, 0.3, 0.25]\n'
    exp = taskfile.load(_write(tmp_path, text))
    assert exp.env.elbow == "down"
    assert exp.env.duration == 3.0
    assert exp.env.path().duration == 3.0


def test_trajectory_geometry_from_the_task_file(tmp_path: Path) -> None:
    # the paper's geometry by default, named in dumps
    default = taskfile.load(_write(tmp_path, "[task]\nduration = 10.0\n"))
    assert default.env.geometry is None
    assert default.env.path() == Line.paper()
    assert "[task.line]\nstart = [0.2, 0.6, 0.5]\nend = [0.5, 0.3, 0.2]\n" in taskfile.dumps(
        default
    )
    # a changed line: parsed, round-trips through dumps, moves the reference
    text = "[task]\nduration = 10.0\n\n[task.line]\nstart = [0.25, 0.55, 0.45]\n"
    exp = taskfile.load(_write(tmp_path, text))
    assert exp.env.path() == Line((0.25, 0.55, 0.45), (0.5, 0.3, 0.2), 10.0)
    again = taskfile.parse(tomllib.loads(taskfile.dumps(exp)))
    assert again == dataclasses.replace(exp, source="")
    p0, _, _ = exp.env.path().sample(0.0)
    np.testing.assert_allclose(p0, (0.25, 0.55, 0.45))
    env, task = build_environment(exp.env)
    q_ref = task.reference.sample(0.0)[0]
    np.testing.assert_allclose(kinematics.forward(exp.env.nominal_arm(), q_ref), p0, atol=1e-12)
    # the geometry of another trajectory is checked, not used
    other = taskfile.load(_write(tmp_path, "[task.circle]\nradius = 0.1\n"))
    assert other.env.geometry is None
    with pytest.raises(taskfile.TaskFileError, match=r"\[task.circle\]: radius"):
        taskfile.load(_write(tmp_path, "[task.circle]\nradius = -0.1\n"))
    with pytest.raises(taskfile.TaskFileError, match=r"\[task.line\].*unknown key 'radius'"):
        taskfile.load(_write(tmp_path, "[task.line]\nradius = 0.1\n"))


def test_the_arm_table_names_the_model_and_resolves_a_path(tmp_path: Path) -> None:
    assert taskfile.parse({"arm": {"model": "paper"}}).env.arm == "paper"
    # any arm runs (issue 17); the paper's line is out of the small Alpha's reach
    with pytest.raises(TaskFileError, match=r"out of the arm's reach.*'alpha5'"):
        taskfile.parse({"arm": {"model": "alpha5"}})
    gains = {
        "mrc": {"K_P": [1.0] * 4, "K_D": [2.0] * 4},
        "pid": {"K_P": [1.0] * 4, "K_D": [2.0] * 4, "K_I": [0.1] * 4},
    }
    assert taskfile.parse({"arm": {"model": "alpha5"}, "controller": gains}).env.n == 4
    with pytest.raises(TaskFileError, match=r"\[arm\] model.*no/such\.xml"):
        taskfile.parse({"arm": {"model": "no/such.xml"}}, source=str(tmp_path / "t.toml"))
    with pytest.raises(TaskFileError, match=r"\[arm\].*'colour'"):
        taskfile.parse({"arm": {"colour": "red"}})
