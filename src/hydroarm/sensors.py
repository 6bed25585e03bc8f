"""Joint position sensors (potentiometers) of the paper's §4.1.

The paper measures joint positions only, "sensor response time ... 100 ms" and
"Gaussian noise of 0.01 rad mean and 0.01 rad standard deviation". Our reading:

* Readings are taken every ``period`` seconds (the controller's 100 ms), one call of
  :meth:`JointSensor.measure` per sample, with the true joint angles at that instant.
* ``response_model="delay"`` (default): a potentiometer has no dynamics of its own, so
  the response time is read as a latency of the reading chain. The reading at t_k is
  the position at t_k − response_time; the response time must then be a whole number
  of periods (0 is allowed). Before enough samples exist the reading is the position
  given to :meth:`JointSensor.reset`.
* ``response_model="lag"``: a first-order low-pass filter of time constant
  ``response_time``, discretised exactly for a position held over the period:
  y_k = y_{k−1} + a(q_k − y_{k−1}), a = 1 − exp(−period/response_time), started at
  y = q0 by ``reset`` (a = 1, no filtering, for response_time = 0).
* Noise: independent Gaussian N(noise_mean, noise_std²) [rad] per joint and sample,
  drawn from the injected generator after the delay or lag (the mean is a bias of
  the reading).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Literal

import numpy as np

from hydroarm._checks import vector
from hydroarm.params import ParameterError, finite_field

ResponseModel = Literal["delay", "lag"]
RESPONSE_MODELS: tuple[str, ...] = ("delay", "lag")


@dataclass(frozen=True)
class SensorParams:
    """Joint position sensor characteristics (paper §4.1).

    Attributes:
        period: sampling period [s], > 0.
        response_time: latency ("delay") or lag time constant ("lag") [s], ≥ 0.
        response_model: "delay" or "lag"; see the module docstring.
        noise_mean: mean of the additive Gaussian noise [rad].
        noise_std: its standard deviation [rad], ≥ 0.
    """

    period: float = 0.1
    response_time: float = 0.1
    response_model: ResponseModel = "delay"
    noise_mean: float = 0.01
    noise_std: float = 0.01

    def __post_init__(self) -> None:
        for name in ("period", "response_time", "noise_mean", "noise_std"):
            finite_field(self, name)
        if self.period <= 0.0:
            raise ParameterError(f"period must be > 0 s, got {self.period!r}")
        if self.response_time < 0.0:
            raise ParameterError(f"response_time must be >= 0 s, got {self.response_time!r}")
        if self.noise_std < 0.0:
            raise ParameterError(f"noise_std must be >= 0 rad, got {self.noise_std!r}")
        if self.response_model not in RESPONSE_MODELS:
            raise ParameterError(
                f"response_model must be one of {RESPONSE_MODELS}, got {self.response_model!r}"
            )
        if self.response_model == "delay":
            _ = self.delay_samples

    @classmethod
    def ideal(cls, *, period: float = 0.1) -> SensorParams:
        """Exact readings: no latency, no noise (the paper's "ideal condition")."""
        return cls(period=period, response_time=0.0, noise_mean=0.0, noise_std=0.0)

    @property
    def delay_samples(self) -> int:
        """Latency in samples ("delay" model; 0 for "lag")."""
        if self.response_model != "delay":
            return 0
        n = self.response_time / self.period
        k = round(n)
        if abs(n - k) > 1e-9 * max(1.0, n):
            raise ParameterError(
                f"response_time = {self.response_time!r} s must be a whole multiple of "
                f"period = {self.period!r} s for the 'delay' response model"
            )
        return int(k)

    @property
    def lag_factor(self) -> float:
        """The lag model's factor a = 1 − exp(−period/response_time) (1 without lag)."""
        if self.response_time == 0.0:
            return 1.0
        return 1.0 - math.exp(-self.period / self.response_time)


class JointSensor:
    """Noisy, delayed or lagged readings of the arm's joint angles.

    Args:
        params: sensor characteristics.
        rng: the one source of randomness (noise).
        n: the number of joints.
    """

    def __init__(self, params: SensorParams, rng: np.random.Generator, *, n: int = 3) -> None:
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self.params = params
        self.rng = rng
        self.n = int(n)
        self._history: deque[np.ndarray] = deque()
        self._filtered = np.zeros(self.n)
        self._started = False

    def reset(self, q0: np.ndarray) -> None:
        """Start at rest at joint angles q0 (n,) [rad]: delay line and filter hold q0."""
        q0 = vector("q0", q0, self.n)
        self._history = deque(q0.copy() for _ in range(self.params.delay_samples))
        self._filtered = q0.copy()
        self._started = True

    def measure(self, q_true_now: np.ndarray) -> np.ndarray:
        """One sample: the reading (n,) [rad] given the true angles now (n,) [rad]."""
        if not self._started:
            raise RuntimeError("call reset(q0) before measure()")
        q = vector("q_true_now", q_true_now, self.n)  # a new array, the sensor's own
        p = self.params
        if p.response_model == "delay":
            if self._history:
                self._history.append(q)
                clean = self._history.popleft()  # no longer held: the caller's
            else:
                clean = q
        else:
            self._filtered = self._filtered + p.lag_factor * (q - self._filtered)
            clean = self._filtered.copy()
        if p.noise_std == 0.0 and p.noise_mean == 0.0:
            return clean
        return clean + self.rng.normal(p.noise_mean, p.noise_std, size=self.n)
