r"""A third controller in one file: computed torque on the measured joint angles.

    τ = M(q_m)(q̈_d + K_P (q_d − q_m) + K_D (q̇_d − q̇_m)) + b(q_m, q̇_m),

q_m the sensor's reading and q̇_m its finite difference over one control period: no
observer, no delay compensation (the sensor's latency and noise go straight into the
law). M and b are the nominal model's (the paper's arm in still sea water, as the
shipped controllers carry).

Importing this module registers the controller ``computed_torque``; from then on it
is a name like ``mrc`` and ``pid`` everywhere: ``[controller.computed_torque]`` in
task files, ``hydroarm run --controller computed_torque`` (with ``--plugin``), sweeps,
tuning and the figures (README, "Extending hydroarm")::

    hydroarm --plugin examples/computed_torque.py run tasks/line_ideal.toml \
        --controller computed_torque --out out/ct
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from hydroarm import controllers
from hydroarm.config import Experiment
from hydroarm.dynamics import AnalyticModel
from hydroarm.observer import Diag, GainsMixin, diagonal

NAME = "computed_torque"


@dataclass(frozen=True)
class ComputedTorqueGains(GainsMixin):
    """Gains of the computed-torque law (the ``[controller.computed_torque]`` keys).

    Attributes:
        K_P: proportional diagonal (3,) [1/s²], > 0 (it multiplies M(q)).
        K_D: derivative diagonal (3,) [1/s], > 0.
    """

    K_P: Diag = (4.0, 4.0, 4.0)
    K_D: Diag = (3.0, 3.0, 3.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "K_P", diagonal("K_P", self.K_P))
        object.__setattr__(self, "K_D", diagonal("K_D", self.K_D))

    @classmethod
    def paper(cls) -> ComputedTorqueGains:
        """The defaults (this law is not in the paper)."""
        return cls()


class ComputedTorque:
    """Computed torque on the measured position with a finite-difference velocity.

    Args:
        model: the nominal model (M and the bias b = Cq̇ + Dq̇ + g).
        gains: K_P, K_D.
        period: control period [s].
        torque_limit: joint-side torque limit [N·m].
    """

    def __init__(
        self, model: AnalyticModel, gains: ComputedTorqueGains, period: float, torque_limit: float
    ) -> None:
        self.model = model
        self._KP, self._KD = np.array(gains.K_P), np.array(gains.K_D)
        self.period = period
        self.limit = torque_limit
        self._previous = np.zeros(3)
        self._estimate = (np.zeros(3), np.zeros(3))

    def reset(self, obs: Mapping[str, Any]) -> None:
        """Start at rest at the first reading."""
        self._previous = np.array(obs["joint_pos"], dtype=float)
        self._estimate = (self._previous.copy(), np.zeros(3))

    def __call__(self, obs: Mapping[str, Any]) -> np.ndarray:
        """The joint torque command (3,) [N·m], clipped to the limit."""
        q = np.array(obs["joint_pos"], dtype=float)
        qd = (q - self._previous) / self.period
        self._previous = q
        self._estimate = (q, qd)
        M, bias = self.model.mass_matrix_and_bias(q, qd)
        e, ed = obs["q_ref"] - q, obs["qd_ref"] - qd
        tau = M @ (obs["qdd_ref"] + self._KP * e + self._KD * ed) + bias
        return np.clip(tau, -self.limit, self.limit)

    @property
    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """(q_m, finite-difference q̇_m) used by the last command."""
        return self._estimate


@controllers.register(NAME, gains=ComputedTorqueGains, label="computed torque", colour="tab:green")
def build(exp: Experiment) -> ComputedTorque:
    """The controller for an experiment: its gains, the nominal model, the drive's limit."""
    env = exp.env
    return ComputedTorque(
        controllers.controller_model(exp),
        exp.gains[NAME],
        env.control_period,
        env.actuator.command_limit,
    )
