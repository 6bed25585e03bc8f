"""What the controller knows of its drive: the actuator lag, gain and limit, nominally.

The plant's actuators (:mod:`hydroarm.actuators`) turn the controller's action, a
joint torque command c [N·m], into a motor command c/s clipped to ±saturation
(s = η·N if the driver compensates its efficiency, else N), which MuJoCo passes
through the first-order lag of time constant τ:

    τ̇_a = (k·clip(c, ±c_max) − τ_a)/τ,   k = η·N/s,

τ_a the joint torque [N·m], k the joint torque per unit of command (1 with the
efficiency compensated, η without), c_max the command limit. A :class:`DriveModel`
holds the nominal τ, k and c_max and does two things with them:

* **predicts** τ_a over a control period under a held command (exactly: the
  solution of the linear ODE), for the observer's model (delay switch (a) of the
  working design: the observer's model carries the lag and the known efficiency);
* **inverts** the lag over one period (switch (c)): the command held over [t_k,
  t_k + T] that brings τ_a from its value at t_k to a target at t_k + T,

      c = (τ_target − α τ_a(t_k)) / (k (1 − α)),   α = exp(−T/τ),

  clipped at ±c_max (so the target is reached only within the motor's limit).

A real arm's drive needs for this: the lag's time constant (identified from a step
response of the motor current loop and gear), the gain k (gear ratio and
efficiency), the saturation, and the joint torque τ_a(t_k), which this model
reconstructs from the commands already sent (the same as a torque sensor would give
if the nominal lag is right).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from hydroarm._checks import clip
from hydroarm.actuators import ActuatorParams
from hydroarm.params import ParameterError


@dataclass(frozen=True)
class DriveModel:
    """The nominal joint drive, as the controller models it.

    Attributes:
        lag: time constant τ of the first-order lag [s], ≥ 0 (0: no lag).
        gain: joint torque per unit of command k [N·m/N·m], > 0.
        limit: command limit c_max [N·m, joint side], > 0.
        period: control period T [s], > 0.
    """

    lag: float = 0.0
    gain: float = 1.0
    limit: float | tuple[float, ...] = math.inf
    period: float = 0.1

    def __post_init__(self) -> None:
        if not isinstance(self.limit, int | float):  # one limit per joint
            limits = tuple(float(x) for x in np.asarray(self.limit, dtype=float).reshape(-1))
            if not limits or any(math.isnan(x) or x <= 0.0 for x in limits):
                raise ParameterError(f"drive limit must be > 0, got {self.limit!r}")
            object.__setattr__(self, "limit", limits)
        for name, low, strict in (
            ("lag", 0.0, False),
            ("gain", 0.0, True),
            ("limit", 0.0, True),
            ("period", 0.0, True),
        ):
            if name == "limit" and not isinstance(self.limit, int | float):
                continue
            value = float(getattr(self, name))
            if math.isnan(value) or value < low or (strict and value == low):
                bound = f"> {low}" if strict else f">= {low}"
                raise ParameterError(f"drive {name} must be {bound}, got {value!r}")
            object.__setattr__(self, name, value)
        if math.isinf(self.lag) or math.isinf(self.period) or math.isinf(self.gain):
            raise ParameterError("drive lag, gain and period must be finite")

    @classmethod
    def of(
        cls,
        params: ActuatorParams,
        *,
        model_lag: bool = True,
        known_efficiency: bool = True,
        limit: np.ndarray | None = None,
    ) -> DriveModel:
        """The drive of ``params`` as the controller knows it.

        Args:
            params: the actuator characteristics (their nominal values).
            model_lag: include the first-order lag (``time_constant``; without a lag
                there is nothing to model and this has no effect).
            known_efficiency: the model knows the efficiency loss (k = η when the
                driver does not compensate it); False models k = 1 always.
            limit: the command limit per joint (n,) [N·m, joint side], for an arm
                whose motors have their own ranges; default ``params.command_limit``.
        """
        lag = params.time_constant if model_lag else 0.0
        if params.compensate_efficiency or not known_efficiency:
            gain = 1.0
        else:
            gain = params.efficiency
        return cls(
            lag=lag,
            gain=gain,
            limit=params.command_limit if limit is None else tuple(limit),
            period=params.control_period,
        )

    @functools.cached_property
    def alpha(self) -> float:
        """exp(−T/τ): the share of τ_a(t_k) left at t_k + T (0 without lag)."""
        return math.exp(-self.period / self.lag) if self.lag > 0.0 else 0.0

    @functools.cached_property
    def limits(self) -> np.ndarray:
        """:attr:`limit` as an array: () for one limit, (n,) for one per joint [N·m]."""
        limits = np.asarray(self.limit, dtype=float)
        limits.flags.writeable = False
        return limits

    def clip(self, command: np.ndarray) -> np.ndarray:
        """The command (n,) [N·m] clipped to ±limit, as the driver will clip it."""
        limit = self.limits
        return clip(command, -limit, limit)

    def advance(
        self, tau_a: np.ndarray, command: np.ndarray, dt: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """The joint torque over ``dt`` [s] under a held (clipped) command.

        Args:
            tau_a: joint torque at the start (n,) [N·m].
            command: the clipped command held over dt (n,) [N·m].
            dt: interval [s], > 0.

        Returns:
            (mean over the interval, value at its end), each (n,) [N·m].
        """
        means, end = self.advance_steps(tau_a, command, dt, 1)
        return means[0], end

    def advance_steps(
        self, tau_a: np.ndarray, command: np.ndarray, dt: float, steps: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`advance` over ``steps`` intervals of ``dt`` [s] under one held command.

        Returns:
            (the mean joint torque over each interval (steps, n); the joint torque at
            the end (n,)) [N·m], the same numbers as ``steps`` calls of :meth:`advance`.
        """
        target = self.gain * np.asarray(command, dtype=float)
        if self.lag == 0.0:
            return np.tile(target, (steps, 1)), target
        decay = math.exp(-dt / self.lag)
        ratio, rise = self.lag / dt, 1.0 - decay
        # joint by joint on Python floats: numpy's elementwise arithmetic on the (n,)
        # arrays, the same operations in the same order (so the same roundings), at a
        # fraction of the cost of a numpy call per operation (this runs twice per
        # control period, over every substep of the observer's model)
        goal = target.tolist()
        now = np.asarray(tau_a, dtype=float).tolist()
        means = []
        for _ in range(steps):
            mean, end = [], []
            for a, g in zip(now, goal):  # noqa: B905 (equal lengths; strict costs here)
                gap = a - g
                mean.append(g + gap * ratio * rise)
                end.append(g + gap * decay)
            means.append(mean)
            now = end
        return np.array(means), np.array(now)

    def inverse(self, tau_a: np.ndarray, tau_target: np.ndarray) -> np.ndarray:
        """The command (n,) [N·m], not clipped, that takes τ_a to ``tau_target`` in one period."""
        alpha = self.alpha
        return (tau_target - alpha * tau_a) / (self.gain * (1.0 - alpha))

    def invert(self, tau_a: np.ndarray, tau_target: np.ndarray) -> np.ndarray:
        """:meth:`inverse`, clipped to ±limit."""
        return self.clip(self.inverse(tau_a, tau_target))

    def command_for(self, tau_target: np.ndarray) -> np.ndarray:
        """Without inversion: the command (n,), clipped, whose steady torque is ``tau_target``."""
        return self.clip(tau_target / self.gain)


class CommandFilter:
    """A discrete low-pass on the drive command: ``order`` equal first-order stages.

    Each stage, per joint, at each control period: y_k = a y_{k−1} + (1 − a) x_k,
    a = exp(−2π f_c T) (the pole of a first-order low-pass of cutoff f_c sampled at
    T; unit static gain, so a held command passes unchanged). The first command
    primes every stage (y = x: no start-up transient; the drive then follows the
    filtered command). ``[controller] command_filter``; its dynamics are in the
    sampled loop's analysis (:class:`hydroarm.stability.LoopMap`, the ``filter``
    states).

    Args:
        cutoff: f_c [Hz], > 0.
        period: control period T [s], > 0.
        order: number of stages, ≥ 1.
    """

    def __init__(self, cutoff: float, period: float, order: int = 1) -> None:
        if not (math.isfinite(cutoff) and cutoff > 0.0):
            raise ParameterError(f"command filter cutoff must be > 0 Hz, got {cutoff!r}")
        if not (math.isfinite(period) and period > 0.0):
            raise ParameterError(f"command filter period must be > 0 s, got {period!r}")
        if int(order) != order or order < 1:
            raise ParameterError(f"command filter order must be an integer >= 1, got {order!r}")
        self.pole = filter_pole(cutoff, period)
        self.order = int(order)
        self._stages: list[np.ndarray] | None = None

    def reset(self) -> None:
        """Forget the past: the next command primes the stages."""
        self._stages = None

    def __call__(self, command: np.ndarray) -> np.ndarray:
        """The filtered command (n,) for this period's ``command`` (n,)."""
        x = np.asarray(command, dtype=float)
        if self._stages is None:
            self._stages = [x.copy() for _ in range(self.order)]
            return x.copy()
        a = self.pole
        for i, y in enumerate(self._stages):
            x = a * y + (1.0 - a) * x
            self._stages[i] = x
        return x.copy()


def command_sensitivity(period: float, lag: float) -> tuple[float, float, float]:
    """(α, s_q [s²], s_v [s]) of a first-order lag τ = ``lag`` [s] over one period T [s].

    α = e^(−T/τ) is the share of the torque left after T; a command change Δc held
    over T moves the torque by kΔc(1 − e^(−t/τ)), whose integral over the period is
    s_v = T − τ(1 − α) and double integral s_q = T²/2 − τT + τ²(1 − α) (with the
    inertia held, the velocity moves by M⁻¹kΔc·s_v and the position by M⁻¹kΔc·s_q).
    Without lag (τ = 0): α = 0, s_v = T, s_q = T²/2. The predictor, its frozen step
    and the loop's analysis all take these from here.
    """
    T = float(period)
    if lag == 0.0:
        return 0.0, 0.5 * T * T, T
    alpha = math.exp(-T / lag)
    one = 1.0 - alpha
    return alpha, 0.5 * T * T - lag * T + lag * lag * one, T - lag * one


def filter_pole(cutoff: float, period: float) -> float:
    """The pole a = exp(−2π f_c T) of one :class:`CommandFilter` stage (f_c [Hz], T [s])."""
    return math.exp(-2.0 * math.pi * cutoff * period)
