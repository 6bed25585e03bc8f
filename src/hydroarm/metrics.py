"""Performance metrics of one episode, as a plain dict of floats (JSON-ready).

Conventions:

* Errors are reduced to one number per sample by the Euclidean norm over the three
  joints (joint error, [rad]) or the three axes x, y, z (task error, [m]); the
  observer error likewise over the joints [rad].
* Time integrals use the trapezoidal rule on the given samples (any spacing):
  ISE = ∫‖e‖² dt, IAE = ∫‖e‖ dt; the RMS is the time-weighted one,
  √(ISE / (t_N − t_0)); max is the largest sampled ‖e‖.
* "after cut" metrics use the samples with t ≥ t_cut only (default 2 s: the paper's
  initial errors are compensated in the first seconds) and integrate from the first
  of them.
* Torques: peak = largest |τ_i| over joints and samples, RMS = time-weighted RMS of
  ‖τ‖ over the joints, both for the joint torque and the motor command [N·m]. The
  peak is one joint's, the RMS the norm's over all of them, so the RMS can exceed the
  peak (up to √n times: every joint held at its limit).
* Saturation: the fraction of samples in which at least one joint's |motor command|
  is at the limit (within a relative 1e-9), and the same per joint.

Keys and units (``*`` is ``joint`` [rad] or ``task`` [m]):

====================================  =====================================
``*_ise``, ``*_ise_after_cut``        [rad²·s] or [m²·s]
``*_iae``, ``*_iae_after_cut``        [rad·s] or [m·s]
``*_rms``, ``*_rms_after_cut``        [rad] or [m]
``*_max``, ``*_max_after_cut``        [rad] or [m]
``observer_rms``, ``observer_max``    [rad]
``observer_rms_after_cut``            [rad]
``torque_peak``, ``torque_rms``       joint torque [N·m]
``motor_peak``, ``motor_rms``         motor command [N·m]
``saturated_fraction``                any joint, [0, 1]
``saturated_fraction_1`` … ``_3``     per joint, [0, 1]
``duration``, ``t_cut``               [s]
====================================  =====================================
"""

from __future__ import annotations

import math

import numpy as np

from hydroarm._checks import StateError, series


def _times(name: str, value: object) -> np.ndarray:
    t = np.array(value, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise StateError(f"{name} must have shape (N,) with N >= 2, got {t.shape}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0.0):
        raise StateError(f"{name} must be finite and strictly increasing")
    return t


def _integral(t: np.ndarray, y: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def _error_metrics(prefix: str, t: np.ndarray, norm: np.ndarray) -> dict[str, float]:
    span = float(t[-1] - t[0])
    ise = _integral(t, norm**2)
    return {
        f"{prefix}_ise": ise,
        f"{prefix}_iae": _integral(t, norm),
        f"{prefix}_rms": math.sqrt(ise / span),
        f"{prefix}_max": float(norm.max()),
    }


def episode_metrics(
    time: np.ndarray,
    joint_error: np.ndarray,
    task_error: np.ndarray,
    observer_error: np.ndarray,
    joint_torque: np.ndarray,
    motor_command: np.ndarray,
    saturation: float | np.ndarray,
    *,
    t_cut: float = 2.0,
    observer_time: np.ndarray | None = None,
) -> dict[str, float]:
    """Metrics of one episode; see the module docstring for definitions and units.

    Args:
        time: sample times (N,) [s], strictly increasing, N ≥ 2.
        joint_error: q_d − q (N, 3) [rad].
        task_error: p_d − p (N, 3) [m], base frame.
        observer_error: q − q̂ (N, 3) [rad], or (M, 3) at ``observer_time``.
        joint_torque: joint torque applied (N, 3) [N·m].
        motor_command: motor torque command (N, 3) [N·m].
        saturation: motor torque limit [N·m], scalar or (3,), > 0.
        t_cut: start of the "after cut" window [s]; at least two samples (of
            ``time`` and of ``observer_time``) must lie at or after it.
        observer_time: sample times (M,) [s] of ``observer_error`` when the
            observer is sampled at its own (control) rate; default ``time``.

    Returns:
        A dict of floats.
    """
    t = _times("time", time)
    n = t.size
    to = t if observer_time is None else _times("observer_time", observer_time)
    te = series("task_error", task_error, n)
    # joint quantities: one column per joint of the arm (3 for the paper's)
    nj = np.shape(joint_error)[1] if np.ndim(joint_error) == 2 else 3
    je = series("joint_error", joint_error, n, nj)
    oe = series("observer_error", observer_error, to.size, nj)
    tau = series("joint_torque", joint_torque, n, nj)
    cmd = series("motor_command", motor_command, n, nj)
    sat = np.array(saturation, dtype=float)
    if sat.shape == ():
        sat = np.full(nj, float(sat))
    if sat.shape != (nj,) or not np.all(np.isfinite(sat)) or np.any(sat <= 0.0):
        raise StateError(f"saturation must be > 0, scalar or ({nj},), got {saturation!r}")
    t_cut = float(t_cut)
    after, after_o = t >= t_cut, to >= t_cut
    if after.sum() < 2 or after_o.sum() < 2:
        raise StateError(f"fewer than two samples at or after t_cut = {t_cut} s")

    out: dict[str, float] = {"duration": float(t[-1] - t[0]), "t_cut": t_cut}
    jn, tn, on = (np.linalg.norm(x, axis=1) for x in (je, te, oe))
    for prefix, norm in (("joint", jn), ("task", tn)):
        out.update(_error_metrics(prefix, t, norm))
        cut = _error_metrics(prefix, t[after], norm[after])
        out.update({f"{k}_after_cut": v for k, v in cut.items()})
    span = out["duration"]
    out["observer_rms"] = math.sqrt(_integral(to, on**2) / float(to[-1] - to[0]))
    out["observer_max"] = float(on.max())
    ta = to[after_o]
    out["observer_rms_after_cut"] = math.sqrt(_integral(ta, on[after_o] ** 2) / (ta[-1] - ta[0]))
    out["torque_peak"] = float(np.abs(tau).max())
    out["torque_rms"] = math.sqrt(_integral(t, np.sum(tau**2, axis=1)) / span)
    out["motor_peak"] = float(np.abs(cmd).max())
    out["motor_rms"] = math.sqrt(_integral(t, np.sum(cmd**2, axis=1)) / span)
    at_limit = np.abs(cmd) >= sat * (1.0 - 1e-9)
    out["saturated_fraction"] = float(np.mean(at_limit.any(axis=1)))
    for i in range(nj):
        out[f"saturated_fraction_{i + 1}"] = float(np.mean(at_limit[:, i]))
    return out


def _units() -> dict[str, str]:
    units = {"duration": "s", "t_cut": "s"}
    for prefix, u in (("joint", "rad"), ("task", "m")):
        for suffix in ("", "_after_cut"):
            units[f"{prefix}_ise{suffix}"] = f"{u}^2 s"
            units[f"{prefix}_iae{suffix}"] = f"{u} s"
            units[f"{prefix}_rms{suffix}"] = u
            units[f"{prefix}_max{suffix}"] = u
    units.update(
        {
            "observer_rms": "rad",
            "observer_max": "rad",
            "observer_rms_after_cut": "rad",
            "torque_peak": "N m",
            "torque_rms": "N m",
            "motor_peak": "N m",
            "motor_rms": "N m",
            "saturated_fraction": "1",
            # one per joint, saturated_fraction_1 … _n (the paper arm's three listed)
            "saturated_fraction_1": "1",
            "saturated_fraction_2": "1",
            "saturated_fraction_3": "1",
        }
    )
    return units


#: Unit of every key :func:`episode_metrics` returns.
UNITS: dict[str, str] = _units()

#: Short alias of :func:`episode_metrics`.
compute = episode_metrics
