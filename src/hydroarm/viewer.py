"""Watch a task live in MuJoCo's viewer: ``view(experiment, "mrc")``.

:func:`view` builds the task's environment and the controller as ``hydroarm run``
does (the same plant, seed, sensor and actuator), opens
``mujoco.viewer.launch_passive`` on its plant and runs the episode at real time
scaled by ``speed``, drawing

* the desired path in green (geoms added to the model, as in the videos),
* the tool's trail in the controller's colour (line segments in the viewer's user
  scene, one per 2 mm of travel),
* the current as an arrow with its speed (user scene),
* a text box with the controller, the time and the task error in mm.

Between two controller updates (one control period, 100 ms) the plant advances in
chunks of about one display frame; the viewer is synchronised after each chunk, so
the motion is smooth. Chunking changes nothing in the physics (the controls are
constant over the period). The mouse perturbations of MuJoCo's viewer act on the
plant (double-click a link, Ctrl + drag): the controller sees them as disturbances.

The viewer needs a display. Without one (no ``DISPLAY``/``WAYLAND_DISPLAY``, GLFW
cannot open a window, or macOS without ``mjpython``) :func:`view` raises
:class:`ViewerUnavailable` before anything is simulated, with a message saying so
and how to render a video headless instead (``MUJOCO_GL=osmesa``), never a GLFW
traceback.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import sys
import time
import warnings
from collections.abc import Callable, Iterator, Mapping
from typing import Any, Protocol

import mujoco
import numpy as np

from hydroarm import plots, video
from hydroarm.config import Experiment
from hydroarm.params import ParameterError

#: Display frames per simulated second the plant is chunked into (at speed 1).
FRAME_RATE = 60.0
#: Travel of the tool [m] between two points of its trail.
TRAIL_STEP = 0.002
#: Wall-clock lag [s] behind the scaled real time beyond which the pacing gives up
#: catching up (a slow machine runs slower than real time instead of in bursts).
MAX_LAG = 0.25

HEADLESS_HINT = (
    "run it in a desktop session or over `ssh -X`, or render a video headless "
    "instead: MUJOCO_GL=osmesa hydroarm run TASK.toml --controller both --out DIR "
    "--video FILE.mp4"
)


class ViewerUnavailable(RuntimeError):
    """MuJoCo's interactive viewer cannot open a window here (no display)."""


class Handle(Protocol):
    """What :func:`play` uses of ``mujoco.viewer.Handle``."""

    @property
    def user_scn(self) -> mujoco.MjvScene | None:
        """The scene drawn over the model's."""

    def is_running(self) -> bool:
        """Whether the window is open."""

    def lock(self) -> contextlib.AbstractContextManager[Any]:
        """The lock to hold while changing the physics or the user scene."""

    def sync(self) -> None:
        """Show the current state."""


@dataclasses.dataclass(frozen=True)
class ViewResult:
    """How a viewed episode ended.

    Attributes:
        time: simulated time reached [s].
        periods: control periods run.
        finished: the episode ran to its end (False: the window was closed first,
            or it diverged).
        diverged: the divergence's cause (MuJoCo's instability or warning), or None.
        max_error: the largest task error ‖p_des − p‖ shown [m].
    """

    time: float
    periods: int
    finished: bool
    diverged: str | None
    max_error: float


def check_display(environ: Mapping[str, str] | None = None, platform: str | None = None) -> None:
    """Raise :class:`ViewerUnavailable` if there is evidently no display to open.

    On Linux and the BSDs a window needs ``DISPLAY`` (X11) or ``WAYLAND_DISPLAY``.
    macOS and Windows are left to GLFW (see :func:`launch`).

    Args:
        environ: the environment (default ``os.environ``).
        platform: ``sys.platform`` (default the running one).
    """
    environ = os.environ if environ is None else environ
    platform = sys.platform if platform is None else platform
    if platform.startswith(("darwin", "win", "cygwin")):
        return
    if environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"):
        return
    gl = environ.get("MUJOCO_GL", "")
    offscreen = (
        f"; MUJOCO_GL={gl} renders offscreen only (videos), not into a window"
        if gl.lower() in ("osmesa", "egl")
        else ""
    )
    raise ViewerUnavailable(
        "no display for the live viewer: DISPLAY (or WAYLAND_DISPLAY) is not set"
        f"{offscreen}; {HEADLESS_HINT}"
    )


@contextlib.contextmanager
def _glfw_errors() -> Iterator[list[str]]:
    """Collect GLFW's error messages (the glfw package warns them) instead of showing them."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        messages: list[str] = []
        try:
            yield messages
        finally:
            messages.extend(str(w.message) for w in caught)


def launch(model: mujoco.MjModel, data: mujoco.MjData) -> Handle:
    """``mujoco.viewer.launch_passive(model, data)``, or :class:`ViewerUnavailable`.

    GLFW is initialised here first, in the calling thread: the viewer's own thread
    would otherwise fail there and leave ``launch_passive`` waiting forever.
    """
    check_display()
    with _glfw_errors() as errors:
        try:
            import glfw
            import mujoco.viewer
        except (ImportError, RuntimeError, OSError) as exc:
            raise ViewerUnavailable(
                f"MuJoCo's viewer cannot load GLFW ({exc}); {HEADLESS_HINT}"
            ) from exc
        if not glfw.init():
            detail = "; ".join(errors) or "glfw.init() failed"
            raise ViewerUnavailable(
                f"no display for the live viewer: GLFW cannot open one ({detail}); "
                f"check DISPLAY; {HEADLESS_HINT}"
            )
        try:
            return mujoco.viewer.launch_passive(
                model, data, show_left_ui=False, show_right_ui=False
            )
        except Exception as exc:  # noqa: BLE001 - e.g. macOS without mjpython
            raise ViewerUnavailable(
                f"MuJoCo's viewer did not start ({exc}); on macOS run it under `mjpython`; "
                f"{HEADLESS_HINT}"
            ) from exc


class _Pacer:
    """Sleeps so that simulated time runs at ``speed`` × wall-clock time."""

    def __init__(
        self,
        speed: float,
        clock: Callable[[], float],
        sleep: Callable[[float], None],
        sim_time: float,
    ) -> None:
        self.speed = speed
        self.clock = clock
        self.sleep = sleep
        self.wall0 = clock()
        self.sim0 = sim_time

    def wait(self, sim_time: float) -> None:
        """Return when the wall clock reaches ``sim_time`` on the scaled time line."""
        target = self.wall0 + (sim_time - self.sim0) / self.speed
        now = self.clock()
        if target > now:
            self.sleep(target - now)
        elif now - target > MAX_LAG:  # too slow: carry on from here, don't burst
            self.wall0, self.sim0 = now, sim_time


class _Closed(Exception):
    """Internal: the viewer window was closed during a control period."""


def _texts(label: str, t: float, error: float) -> tuple[Any, Any, str, str]:
    """The viewer's text box: (font, grid position, left column, right column)."""
    return (
        mujoco.mjtFontScale.mjFONTSCALE_150,
        mujoco.mjtGridPos.mjGRID_TOPLEFT,
        "controller\ntime\nerror",
        f"{label}\n{t:.2f} s\n{1e3 * error:.1f} mm",
    )


def play(
    handle: Handle,
    env: Any,
    policy: Any,
    *,
    label: str = "",
    colour: tuple[int, int, int] | None = None,
    speed: float = 1.0,
    hold: bool = True,
    clock: Callable[[], float] = time.perf_counter,
    sleep: Callable[[float], None] = time.sleep,
) -> ViewResult:
    """Run one episode of ``env`` with ``policy``, showing it in ``handle``.

    Args:
        handle: the passive viewer (``mujoco.viewer.Handle``) on the env's plant.
        env: the dm_control environment (``hydroarm.suite.build_environment``).
        policy: the controller (``reset(obs)``, ``policy(obs)`` → torques).
        label: the controller's name for the text box.
        colour: the controller's 8-bit RGB for the trail.
        speed: simulated seconds per wall-clock second.
        hold: after the episode, keep the window (and return when it is closed).
        clock: wall clock [s] (for tests).
        sleep: sleeps [s] (for tests).

    Returns:
        How the episode ended.
    """
    from dm_control.rl.control import PhysicsError

    physics = env.physics
    model = physics.model.ptr
    chunk = max(1, round(speed / (FRAME_RATE * model.opt.timestep)))
    trail_rgba = video.TRAIL_RGBA if colour is None else video._lighter(colour)
    scene = handle.user_scn
    with handle.lock():
        ts = env.reset()
        policy.reset(ts.observation)
        if scene is not None:
            scene.ngeom = 0
            video.add_arrow(scene, np.array(model.opt.wind, dtype=float))
    trail = [physics.tool_position()]
    state = {"error": 0.0, "max_error": 0.0}

    def show() -> None:
        with handle.lock():
            error = -float(env.task.get_reward(physics))  # ‖p_ref − p‖ now
            state["error"], state["max_error"] = error, max(state["max_error"], error)
            p = physics.tool_position()
            if np.linalg.norm(p - trail[-1]) >= TRAIL_STEP:
                if scene is not None:
                    video.add_polyline(
                        scene, np.array([trail[-1], p]), rgba=trail_rgba, min_length=0.0
                    )
                trail.append(p)
        if hasattr(handle, "set_texts"):
            handle.set_texts(_texts(label, float(physics.data.time), state["error"]))
        handle.sync()

    pacer = _Pacer(speed, clock, sleep, float(physics.data.time))
    step = physics.step

    def paced_step(nstep: int = 1) -> None:
        # the period in equal chunks of about one display frame each
        for k in np.diff(np.linspace(0, nstep, max(1, round(nstep / chunk)) + 1).round()):
            with handle.lock():
                step(int(k))
            show()
            pacer.wait(float(physics.data.time))
            if not handle.is_running():
                raise _Closed

    periods, diverged, finished = 0, None, False
    physics.step = paced_step  # the environment's step calls it once per period
    try:
        show()
        while not ts.last() and handle.is_running():
            ts = env.step(policy(ts.observation))
            periods += 1
        finished = ts.last()
    except _Closed:
        pass
    except PhysicsError as exc:
        diverged = str(exc)
    finally:
        del physics.step
    show()
    if hold:
        while handle.is_running():
            sleep(1.0 / 30.0)
    return ViewResult(
        time=float(physics.data.time),
        periods=periods,
        finished=bool(finished),
        diverged=diverged,
        max_error=state["max_error"],
    )


def view(
    experiment: Experiment,
    controller: str,
    *,
    speed: float = 1.0,
    hold: bool = True,
    launcher: Callable[[mujoco.MjModel, mujoco.MjData], Handle] = launch,
) -> ViewResult:
    """Run ``controller`` on the experiment's task in MuJoCo's viewer at ``speed`` × real time.

    Args:
        experiment: the parsed task file (``hydroarm.taskfile.load``).
        controller: a registered controller's name ("mrc", "pid").
        speed: simulated seconds per wall-clock second (> 0; 0.5 is half speed).
        hold: after the episode, keep the window open until the user closes it.
        launcher: opens the viewer on (model, data) (for tests).

    Returns:
        How the episode ended.

    Raises:
        ParameterError: ``speed`` is not positive or the controller is unknown
            (before anything is built).
        ViewerUnavailable: there is no display (before anything is simulated).
        WorkspaceError: the trajectory is out of reach.
    """
    from hydroarm.experiment import make_policy, path_points
    from hydroarm.suite import build_environment

    if not (np.isfinite(speed) and speed > 0):
        raise ParameterError(f"speed must be a positive number, got {speed}")
    policy = make_policy(experiment, controller)
    if launcher is launch:
        check_display()
    env, _ = build_environment(
        experiment.env, extra_spec_edits=(video.path_markers(path_points(experiment.env)),)
    )
    try:
        physics = env.physics
        handle = launcher(physics.model.ptr, physics.data.ptr)
        try:
            return play(
                handle,
                env,
                policy,
                label=plots.controller_label(controller),
                colour=plots.controller_rgb(controller),
                speed=speed,
                hold=hold,
            )
        finally:
            close = getattr(handle, "close", None)
            if close is not None:
                close()
    finally:
        env.close()
