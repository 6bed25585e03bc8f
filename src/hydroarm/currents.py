"""Water currents: the constant current and a first-order Gauss–Markov current.

The constant current is :class:`hydroarm.config.CurrentConfig` (speed and
two angles → one velocity, written once into ``model.opt.wind``). A
:class:`GaussMarkovCurrent` adds a fluctuation to it: each component of the
current velocity u (3,) [m/s], base frame, is an Ornstein–Uhlenbeck process

    du = −(u − μ)/τ dt + σ √(2/τ) dW,

reverting to its mean μ (the constant current) with correlation time τ [s] and
stationary standard deviation σ [m/s]. It is sampled once per control period Δt
with the exact discretisation

    u_{k+1} = μ + a (u_k − μ) + σ √(1 − a²) ξ_k,   a = exp(−Δt/τ),   ξ_k ~ N(0, I),

so its statistics do not depend on Δt: E[u] = μ, Var[u] = σ², and the
autocorrelation is exp(−|lag|/τ). The value is held (zero-order) over the period.

Seeding: the process draws from its own generator, derived deterministically from
the episode's seed (:func:`current_rng`), so turning the fluctuation on does not
change the stream of the plant-uncertainty and sensor-noise generator.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Literal

import numpy as np

from hydroarm.params import ParameterError

#: Spawn key of the current's generator within the episode seed's SeedSequence.
CURRENT_STREAM = 0xC0


@dataclasses.dataclass(frozen=True)
class GaussMarkovCurrent:
    """A first-order Gauss–Markov (Ornstein–Uhlenbeck) fluctuation of the current.

    Attributes:
        tau: correlation time τ [s], > 0.
        sigma: stationary standard deviation σ of each velocity component [m/s], ≥ 0.
        start: "stationary" (u_0 drawn from N(μ, σ²)) or "mean" (u_0 = μ).
    """

    tau: float = 5.0
    sigma: float = 0.1
    start: Literal["stationary", "mean"] = "stationary"

    def __post_init__(self) -> None:
        if not (isinstance(self.tau, int | float) and math.isfinite(self.tau) and self.tau > 0):
            raise ParameterError(f"gauss_markov tau must be > 0 s, got {self.tau!r}")
        if not (
            isinstance(self.sigma, int | float) and math.isfinite(self.sigma) and self.sigma >= 0
        ):
            raise ParameterError(f"gauss_markov sigma must be >= 0 m/s, got {self.sigma!r}")
        if self.start not in ("stationary", "mean"):
            raise ParameterError(
                f"gauss_markov start must be 'stationary' or 'mean', got {self.start!r}"
            )

    def process(
        self, mean: Sequence[float], dt: float, rng: np.random.Generator
    ) -> OrnsteinUhlenbeck:
        """A sampler of this fluctuation around ``mean`` (3,) [m/s] at period ``dt`` [s]."""
        return OrnsteinUhlenbeck(self, mean, dt, rng)


class OrnsteinUhlenbeck:
    """Exact-discretisation sampler of a :class:`GaussMarkovCurrent`.

    Args:
        params: τ, σ and the start.
        mean: the mean current μ (3,) [m/s].
        dt: sampling period Δt [s], > 0.
        rng: the generator of the increments.
    """

    def __init__(
        self,
        params: GaussMarkovCurrent,
        mean: Sequence[float],
        dt: float,
        rng: np.random.Generator,
    ) -> None:
        if not dt > 0:
            raise ParameterError(f"sampling period must be > 0 s, got {dt!r}")
        self.params = params
        self.mean = np.array(mean, dtype=float)
        self.dt = float(dt)
        self.decay = math.exp(-self.dt / params.tau)
        self.step_std = params.sigma * math.sqrt(1.0 - self.decay**2)
        self._rng = rng
        self.value = self.mean.copy()
        self.reset()

    def reset(self) -> np.ndarray:
        """Draw u_0 (stationary or the mean); returns it (3,) [m/s]."""
        self.value = self.mean.copy()
        if self.params.start == "stationary":
            self.value = self.mean + self.params.sigma * self._rng.standard_normal(3)
        return self.value.copy()

    def step(self) -> np.ndarray:
        """Advance by one period Δt; returns u_{k+1} (3,) [m/s]."""
        xi = self._rng.standard_normal(3)
        self.value = self.mean + self.decay * (self.value - self.mean) + self.step_std * xi
        return self.value.copy()

    def sample(self, n: int) -> np.ndarray:
        """(n, 3) successive values u_1 … u_n [m/s] (for tests and plots)."""
        return np.array([self.step() for _ in range(n)])


def current_rng(seed: int) -> np.random.Generator:
    """The current fluctuation's generator for an episode seeded with ``seed``."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(CURRENT_STREAM,)))
