"""Replaying a trial: the vehicle free and unactuated, the joints driven along the record.

Frames (stated once, used everywhere):

- World: the motion-capture frame of the pool (z up, the data set's ``x_pose`` …
  ``z_pose``); gravity along −z. The simulated vehicle's position is the mocap
  body's origin, taken to be the vehicle frame's origin (the data set gives no
  offset between them).
- Vehicle: FLU, the source's ``vehicle_frame``; roll and pitch are the Z-Y-X Euler
  angles of its orientation in the world (:func:`hydroarm.uvms.plant.roll_pitch_yaw`),
  as the source's ``calc_rpy`` (``RotZYX``) computes them for the IMU and mocap.
- IMU: its quaternion's roll and pitch are the vehicle's plus the mounting offsets
  ``imu_roll``, ``imu_pitch`` (zero in the published configuration); its heading is
  arbitrary (not used). Its rates are taken in the vehicle's axes.

Initial state at t₀ (the start of the span every stream covers, plus
:data:`MARGIN`): roll and pitch from the IMU (less its mounting offsets), heading and
position from motion capture, the world velocity from a straight-line fit of the
mocap positions over ±:data:`MARGIN`, the body rates the IMU's mean over the same
span, the joints at the record's angles and velocities. Then the joints follow the
record (:func:`hydroarm.hinsdale.model.servo_torque`, its gains recomputed every
:data:`GAIN_PERIOD` as the arm's inertia changes), thrusters off (there are
none in the model), until the span's end. With ``Params.trim`` the vehicle also
carries the trial's trim (:func:`trim_moment`) throughout. Comparisons at the IMU's samples; the
position only where a mocap sample lies within :data:`MOCAP_GAP` (the mocap has
drop-outs of up to 2.8 s).
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from hydroarm.hinsdale import model as hmodel
from hydroarm.hinsdale.data import Trial
from hydroarm.hinsdale.model import Plant
from hydroarm.uvms.plant import roll_pitch_yaw

#: Time after the first common sample before the replay starts, and the half-width of
#: the initial-velocity fits [s].
MARGIN = 0.1
#: A mocap sample farther than this from an IMU sample leaves that sample out of the
#: position comparison [s].
MOCAP_GAP = 0.1
#: Grid of the joint reference [s] and the moving-average window smoothing it (samples).
REF_DT = 0.01
REF_SMOOTH = 5
#: The joint servo's gains follow the arm's inertia, recomputed this often [s].
GAIN_PERIOD = 0.05
#: The metrics' keys, in order (degrees and metres).
METRICS = (
    "roll_rmse_deg",
    "pitch_rmse_deg",
    "roll_max_err_deg",
    "pitch_max_err_deg",
    "position_rmse_m",
)


@dataclasses.dataclass(frozen=True)
class Replay:
    """A replayed trial, sampled at the IMU's times.

    Attributes:
        code: the trial.
        time: (n,) sample times [s] (the data set's clock).
        imu: (n, 2) measured roll, pitch [rad] (IMU).
        mocap: (n, 2) roll, pitch of motion capture [rad] (NaN in its gaps).
        sim: (n, 2) simulated roll, pitch as the IMU would read them [rad].
        hold: (2,) the ``hold`` baseline: the initial roll, pitch as the IMU reads them.
        pos: (n, 3) measured position [m] (NaN in the mocap's gaps).
        sim_pos: (n, 3) simulated position [m].
        hold_pos: (3,) the initial position [m].
        diverged: the simulation stopped with a non-finite state (the rest is NaN).
        trim: (3,) the trim moment applied [N·m], vehicle frame (zero without
            ``Params.trim``).
        joint_rmse: (4,) each joint's RMS deviation from the record's reference over
            the replay [rad] (the servo's tracking; NaN for ``hold_only``).
    """

    code: str
    time: np.ndarray
    imu: np.ndarray
    mocap: np.ndarray
    sim: np.ndarray
    hold: np.ndarray
    pos: np.ndarray
    sim_pos: np.ndarray
    hold_pos: np.ndarray
    diverged: bool = False
    trim: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    joint_rmse: np.ndarray = dataclasses.field(default_factory=lambda: np.full(4, np.nan))


def _rp(quat: np.ndarray) -> np.ndarray:
    return np.array([roll_pitch_yaw(q)[:2] for q in quat])


def _mocap_at(trial: Trial, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mocap position (n, 3), roll/pitch (n, 2) and heading (n,) at ``t``, NaN in gaps."""
    mt = trial.mocap_time
    i = np.clip(np.searchsorted(mt, t), 1, mt.size - 1)
    near = np.minimum(np.abs(mt[i] - t), np.abs(mt[i - 1] - t)) <= MOCAP_GAP
    pos = np.stack([np.interp(t, mt, trial.mocap_pos[:, k]) for k in range(3)], axis=1)
    rpy = np.array([roll_pitch_yaw(q) for q in trial.mocap_quat])
    rpy[:, 2] = np.unwrap(rpy[:, 2])
    ang = np.stack([np.interp(t, mt, rpy[:, k]) for k in range(3)], axis=1)
    pos[~near] = np.nan
    ang[~near] = np.nan
    return pos, ang[:, :2], ang[:, 2]


def joint_reference(
    trial: Trial, t0: float, t1: float, lead: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The joints' reference: grid (m,) [s], angles (m, 4) [rad], velocities (m, 4) [rad/s].

    At grid time t the record's angles of time t + ``lead`` (held at its ends).
    """
    grid = np.arange(t0 - 2 * REF_DT * REF_SMOOTH, t1 + 2 * REF_DT * REF_SMOOTH, REF_DT)
    q = hmodel.joint_angles(trial.joints)
    ref = np.stack([np.interp(grid + lead, trial.joint_time, q[:, k]) for k in range(4)], axis=1)
    kernel = np.ones(REF_SMOOTH) / REF_SMOOTH
    pad = REF_SMOOTH // 2
    padded = np.pad(ref, ((pad, pad), (0, 0)), mode="edge")
    smooth = np.stack([np.convolve(padded[:, k], kernel, mode="valid") for k in range(4)], axis=1)
    return grid, smooth, np.gradient(smooth, REF_DT, axis=0)


def initial_state(trial: Trial, p: Plant, t0: float) -> tuple[np.ndarray, np.ndarray]:
    """The plant's qpos and qvel at ``t0`` from the measurements (see the module docstring)."""
    params = p.params
    rp = _rp(trial.imu_quat)
    roll = np.interp(t0, trial.imu_time, rp[:, 0]) - params.imu_roll
    pitch = np.interp(t0, trial.imu_time, rp[:, 1]) - params.imu_pitch
    sel = np.abs(trial.mocap_time - t0) <= MARGIN
    if sel.sum() < 3:  # a gap at the start: the nearest samples
        sel = np.argsort(np.abs(trial.mocap_time - t0))[:5]
    mt = trial.mocap_time[sel]
    fit = [np.polyfit(mt - t0, trial.mocap_pos[sel, k], 1) for k in range(3)]
    pos = np.array([f[1] for f in fit])
    vel = np.array([f[0] for f in fit])
    _, _, yaw = _mocap_at(trial, np.array([trial.mocap_time[sel][0]]))
    quat = Rotation.from_euler("ZYX", [yaw[0], pitch, roll]).as_quat(scalar_first=True)
    rsel = np.abs(trial.imu_time - t0) <= MARGIN
    if not rsel.any():
        rsel = np.argsort(np.abs(trial.imu_time - t0))[:2]
    rates = trial.imu_rate[rsel].mean(axis=0)
    qpos = np.zeros(p.model.nq)
    qvel = np.zeros(p.model.nv)
    qpos[:3], qpos[3:7] = pos, quat
    qvel[:3], qvel[3:6] = vel, rates
    grid, q, qd = joint_reference(trial, t0, t0 + 1.0, params.joint_lead)
    qpos[p.qpos] = [np.interp(t0, grid, q[:, k]) for k in range(4)]
    qvel[p.dofs] = [np.interp(t0, grid, qd[:, k]) for k in range(4)]
    return qpos, qvel


def trim_moment(p: Plant, qpos: np.ndarray) -> np.ndarray:
    """The trim (3,) [N·m]: the moment that holds the plant at rest in ``qpos``.

    The vehicle at the attitude of ``qpos`` with the joints held at its angles, every
    velocity zero: the rotational generalised force of the free joint (vehicle frame,
    about its origin) that gravity and buoyancy leave, −(qfrc_passive − qfrc_bias),
    so that with it added the system is in moment balance there. A trial's trim is
    taken at its measured initial state: the assumption that the vehicle is at rest at
    its start, as the ``hold`` baseline assumes, with the moment standing for whatever
    sets the real vehicle's trim that day (a weight or a foam a little off, water in a
    housing, the tether's pull). Equivalent to moving the buoyancy's line of action by
    moment / buoyancy (tenths of a millimetre on the shipped trials).
    """
    d = mujoco.MjData(p.model)
    d.qpos[:] = qpos
    mujoco.mj_forward(p.model, d)
    return (d.qfrc_bias[3:6] - d.qfrc_passive[3:6]).copy()


def replay(trial: Trial, p: Plant, *, hold_only: bool = False) -> Replay:
    """Replay ``trial`` on plant ``p`` (its parameters' IMU offsets applied).

    Args:
        trial: the measurements.
        p: the plant (:func:`hydroarm.hinsdale.model.build`).
        hold_only: skip the simulation (``sim`` is then the ``hold`` baseline).
    """
    params = p.params
    start, end = trial.window
    t0 = start + MARGIN
    sample = (trial.imu_time >= t0) & (trial.imu_time <= end)
    t = trial.imu_time[sample]
    imu = _rp(trial.imu_quat[sample])
    pos, mocap_rp, _ = _mocap_at(trial, t)
    m = p.model
    d = mujoco.MjData(m)
    qpos, qvel = initial_state(trial, p, t0)
    offset = np.array([params.imu_roll, params.imu_pitch])
    hold = roll_pitch_yaw(qpos[3:7])[:2] + offset
    hold_pos = qpos[:3].copy()
    n = t.size
    if hold_only:
        sim = np.tile(hold, (n, 1))
        return Replay(trial.code, t, imu, mocap_rp, sim, hold, pos, np.tile(hold_pos, (n, 1)),
                      hold_pos)  # fmt: skip
    trim = trim_moment(p, qpos) if params.trim else np.zeros(3)
    d.qpos[:], d.qvel[:] = qpos, qvel
    d.qfrc_applied[3:6] = trim  # held: the loop writes the joints' entries only
    mujoco.mj_forward(m, d)
    dt = m.opt.timestep
    steps = int(math.ceil((t[-1] - t0) / dt)) + 1
    grid, q_ref, qd_ref = joint_reference(trial, t0, t[-1] + dt, params.joint_lead)
    times = t0 + dt * np.arange(steps + 1)
    qr = np.stack([np.interp(times, grid, q_ref[:, k]) for k in range(4)], axis=1)
    qdr = np.stack([np.interp(times, grid, qd_ref[:, k]) for k in range(4)], axis=1)
    qddr = np.gradient(qdr, dt, axis=0)
    states = np.full((steps + 1, 7), np.nan)
    states[0] = d.qpos[:7]
    joints = np.full((steps + 1, 4), np.nan)
    joints[0] = d.qpos[p.qpos]
    va = p.dofs
    diverged = False
    every = max(1, int(round(GAIN_PERIOD / dt)))
    for i in range(steps):
        if i % every == 0:
            gains = hmodel.servo_gains(p, d)
        d.qfrc_applied[va] = hmodel.servo_torque(p, d, gains, qr[i], qdr[i], qddr[i])
        mujoco.mj_step(m, d)
        states[i + 1] = d.qpos[:7]
        joints[i + 1] = d.qpos[p.qpos]
        if not np.isfinite(d.qpos[2]) or d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
            diverged = True
            break
    pos_sim = np.stack([np.interp(t, times, states[:, k]) for k in range(3)], axis=1)
    quat = np.stack([np.interp(t, times, states[:, 3 + k]) for k in range(4)], axis=1)
    ok = np.all(np.isfinite(quat), axis=1)
    sim = np.full((n, 2), np.nan)
    if ok.any():
        sim[ok] = _rp(quat[ok]) + offset
    tracking = np.sqrt(np.nanmean((joints - qr) ** 2, axis=0))
    return Replay(trial.code, t, imu, mocap_rp, sim, hold, pos, pos_sim, hold_pos, diverged, trim,
                  tracking)  # fmt: skip


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.nanmean(x * x))) if np.any(np.isfinite(x)) else math.nan


def scores(r: Replay, sim: np.ndarray | None = None, sim_pos: np.ndarray | None = None) -> dict:
    """The :data:`METRICS` of a simulated attitude (n, 2) and position (n, 3) against ``r``.

    Default: the replay's own simulation. A diverged replay scores NaN.
    """
    sim = r.sim if sim is None else sim
    sim_pos = r.sim_pos if sim_pos is None else sim_pos
    err = np.degrees(sim - r.imu)
    if not np.all(np.isfinite(err)):
        return {k: math.nan for k in METRICS}
    dpos = np.linalg.norm(sim_pos - r.pos, axis=1)
    return {
        "roll_rmse_deg": _rms(err[:, 0]),
        "pitch_rmse_deg": _rms(err[:, 1]),
        "roll_max_err_deg": float(np.max(np.abs(err[:, 0]))),
        "pitch_max_err_deg": float(np.max(np.abs(err[:, 1]))),
        "position_rmse_m": _rms(dpos),
    }


def floor(r: Replay) -> dict:
    """The IMU–motion-capture disagreement on roll and pitch (RMSE, deg): the data's floor."""
    err = np.degrees(r.mocap - r.imu)
    return {"roll_rmse_deg": _rms(err[:, 0]), "pitch_rmse_deg": _rms(err[:, 1])}


def hold_scores(r: Replay) -> dict:
    """The ``hold`` baseline's :data:`METRICS`: initial attitude and position throughout."""
    n = r.time.size
    return scores(r, np.tile(r.hold, (n, 1)), np.tile(r.hold_pos, (n, 1)))
