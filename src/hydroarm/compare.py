"""Open-loop comparison of the analytic model and the MuJoCo plant (``hydroarm compare``).

The analytic model (integrated with RK4 at the plant timestep) and the plant in
each hydrodynamics mode are driven by the same open-loop torque profile from the
same initial state; the joint-space divergence between them is recorded. In mode
``paper`` the two integrate the same equations and must agree to integration
round-off; in mode ``mujoco`` they differ by the modelling differences between
MuJoCo's ellipsoid fluid model and the paper's strip theory; in mode ``none`` by
all of the hydrodynamics.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from hydroarm import plant
from hydroarm.dynamics import AnalyticModel
from hydroarm.params import ArmParams, ParameterError, Water

#: Record every this many steps by default.
SAMPLE_EVERY = 10

#: Initial joint angles [rad] of the comparison: the model's ``home`` keyframe.
Q0 = np.array([0.0, np.pi / 4, -np.pi / 2])


def torque_profile(model: AnalyticModel) -> Callable[[float], np.ndarray]:
    """The open-loop torque τ(t) [N·m] (3,): holding torque at Q0 plus sinusoids.

    τ(t) = g(Q0) + (1 sin 1.3t, 2 sin 0.7t, 1 sin 1.9t) N·m: the arm swings about the
    home pose through the workspace.
    """
    hold = model.restoring(Q0)
    amp = np.array([1.0, 2.0, 1.0])
    freq = np.array([1.3, 0.7, 1.9])
    return lambda t: hold + amp * np.sin(freq * t)


@dataclasses.dataclass(frozen=True)
class Comparison:
    """Result of :func:`run_comparison`.

    Attributes:
        time: (N,) sample times [s].
        analytic: (N, 3) analytic joint angles [rad].
        plant: mode → (N, 3) plant joint angles [rad].
    """

    time: np.ndarray
    analytic: np.ndarray
    plant: dict[str, np.ndarray]

    def divergence(self, mode: str) -> np.ndarray:
        """(N,) largest absolute joint difference plant − analytic [rad] at each sample."""
        return np.max(np.abs(self.plant[mode] - self.analytic), axis=1)


def run_comparison(
    arm: ArmParams | None = None,
    water: Water | None = None,
    *,
    modes: Sequence[str] | None = None,
    duration: float = 10.0,
    timestep: float = 0.001,
    sample_every: int = SAMPLE_EVERY,
    progress: Callable[[int], None] | None = None,
) -> Comparison:
    """Drive the analytic model and the plant in each mode with the same torques.

    Args:
        arm: arm parameters (default the paper's).
        water: the water (default sea water at rest).
        modes: plant hydrodynamics modes to run (default: every registered one,
            :data:`hydroarm.plant.MODES`).
        duration: simulated time [s].
        timestep: plant and RK4 step [s].
        sample_every: record every this many steps.
        progress: called with the number of steps just done, for a progress bar.

    Returns:
        The sampled trajectories.

    Raises:
        ParameterError: a duration or timestep that is not finite and > 0, a
            sample_every < 1, or fewer than two samples.
    """
    for name, value in (("duration", duration), ("timestep", timestep)):
        if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
            raise ParameterError(f"{name} must be a finite number > 0 [s], got {value!r}")
    if isinstance(sample_every, bool) or not isinstance(sample_every, int) or sample_every < 1:
        raise ParameterError(f"sample_every must be an integer >= 1, got {sample_every!r}")
    if int(round(duration / timestep)) < sample_every:
        raise ParameterError(
            f"duration ({duration} s) must hold at least sample_every ({sample_every}) "
            f"timesteps of {timestep} s"
        )
    arm = ArmParams.paper() if arm is None else arm
    water = Water() if water is None else water
    analytic = AnalyticModel(arm, water)
    tau = torque_profile(analytic)
    steps = int(round(duration / timestep))
    times = np.arange(0, steps + 1, sample_every) * timestep

    q, qd = Q0.copy(), np.zeros(3)
    rec = [q.copy()]
    for k in range(steps):
        # the torque of step k is held over the step, as data.ctrl is for the plant
        q, qd = analytic.step_rk4(q, qd, tau(k * timestep), timestep)
        if (k + 1) % sample_every == 0:
            rec.append(q.copy())
        if progress is not None:
            progress(1)
    traces = {}
    for mode in plant.MODES.names() if modes is None else modes:
        model = plant.build_model(arm, water, mode=mode, timestep=timestep)
        data = mujoco.MjData(model)
        plant.set_state(model, data, Q0, np.zeros(3))
        out = [data.qpos.copy()]
        for k in range(steps):
            data.ctrl[:] = tau(k * timestep)
            mujoco.mj_step(model, data)
            if (k + 1) % sample_every == 0:
                out.append(data.qpos.copy())
            if progress is not None:
                progress(1)
        traces[mode] = np.array(out)
    return Comparison(time=times, analytic=np.array(rec), plant=traces)
