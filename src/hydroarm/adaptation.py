"""Online estimate of an unknown payload at the tool tip, from the observer's d̂.

A point mass m at the tool tip needs the joint torque m·φ(q, q̇, q̈) with the
regressor (torque per kilogram, from the tool Jacobian J and its derivative)

    φ = Jᵀ (g ẑ + J q̈ + J̇ q̇)     [N·m/kg],

(the payload's own rotational inertia 0.4·m·r², 1e-3 kg·m² per kg for the
default 5 cm sphere, is neglected here). If the observer's model carries the
estimate m̂ and its disturbance estimate is d̂ (the torque the model lacks:
plant M q̈ + b + m φ = τ + d_o, model M q̈ + b + m̂ φ = τ + d̂), then
d̂ ≈ d_o − (m − m̂) φ. The update law, once per sample, is a normalised gradient
step on ‖d̂‖² with projection onto [0, m_max]:

    m̂⁺ = clip(m̂ − κ φᵀ d̂ / (φᵀ φ + ε), 0, m_max),   κ = T/τ_m,

τ_m the adaptation time constant [s], ε = 1 (N·m/kg)² against a vanishing
regressor. When m̂ changes by Δ the observer's d̂ is shifted by Δ·φ at the same
state, so that the observer's prediction is unchanged (a re-labelling of the same
torque between "payload" and "disturbance"): the adaptation never kicks the
estimate, and the controller's model — mass matrix and gravity — takes the
payload over as it is identified.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hydroarm import kinematics
from hydroarm.arms import kinematics as arm_kinematics
from hydroarm.arms.model import ArmModel
from hydroarm.params import GRAVITY, ArmParams, ParameterError


def payload_regressor(
    arm: ArmParams | ArmModel,
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    *,
    gravity: float = GRAVITY,
) -> np.ndarray:
    """φ (n,) [N·m/kg]: the joint torque a 1 kg point mass at the tool tip needs.

    Args:
        arm: the arm (its payload, if any, is ignored): the paper's (closed-form
            Jacobian) or any arm's model (MuJoCo's tool-site Jacobian and its
            derivative, :mod:`hydroarm.arms.kinematics`).
        q: joint angles (n,) [rad].
        qd: joint velocities (n,) [rad/s].
        qdd: joint accelerations (n,) [rad/s²].
        gravity: g [m/s²] along −z.
    """
    if isinstance(arm, ArmModel):
        J, Jd = arm_kinematics.jacobian_and_dot(arm, q, qd)
    else:
        J = kinematics.jacobian(arm, q)
        Jd = kinematics.jacobian_dot(arm, q, qd)
    accel = J @ np.asarray(qdd, dtype=float) + Jd @ np.asarray(qd, dtype=float)
    accel[2] += gravity
    return J.T @ accel


@dataclass(frozen=True)
class PayloadAdaptation:
    """Settings of the payload estimate.

    Attributes:
        time_constant: τ_m [s], > 0: the estimate closes 63 % of a constant gap in
            about τ_m (for a well-excited regressor).
        max_mass: upper bound m_max [kg], > 0.
    """

    time_constant: float = 1.0
    max_mass: float = 50.0

    def __post_init__(self) -> None:
        for name in ("time_constant", "max_mass"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ParameterError(f"payload adaptation {name} must be > 0, got {value!r}")


class PayloadEstimator:
    """The update law of the module docstring, one call per sample.

    Args:
        arm: the nominal arm (the Jacobian's geometry): the paper's or any arm's model.
        settings: time constant and bound.
        period: sample period T [s].
        initial: starting estimate [kg].
    """

    def __init__(
        self,
        arm: ArmParams | ArmModel,
        settings: PayloadAdaptation,
        *,
        period: float,
        initial: float = 0.0,
        gravity: float = GRAVITY,
    ) -> None:
        self.arm = arm
        self.settings = settings
        self.gain = min(1.0, float(period) / settings.time_constant)
        self.gravity = float(gravity)
        self.initial = float(initial)
        self.mass = self.initial

    def reset(self) -> None:
        """Back to the initial estimate."""
        self.mass = self.initial

    def update(
        self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, disturbance: np.ndarray
    ) -> tuple[float, np.ndarray]:
        """One step of the law at the estimated state.

        Args:
            q: the estimate's joint angles (n,) [rad].
            qd: its joint velocities (n,) [rad/s].
            qdd: its joint accelerations (n,) [rad/s²].
            disturbance: the observer's d̂ (n,) [N·m], with the model at the current m̂.

        Returns:
            (the change Δ of the estimate [kg], Δ·φ (n,) [N·m]: the shift for d̂).
        """
        phi = payload_regressor(self.arm, q, qd, qdd, gravity=self.gravity)
        step = -self.gain * float(phi @ disturbance) / (float(phi @ phi) + 1.0)
        new = min(max(self.mass + step, 0.0), self.settings.max_mass)
        delta = new - self.mass
        self.mass = new
        return delta, delta * phi
