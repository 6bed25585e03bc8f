"""The Hinsdale plant: the BlueROV2 Heavy as tested with the ``alpha5`` arm at its mount.

One MuJoCo multibody: the vehicle on a free joint (rigid mass 14.24 kg, the source's
box inertia), the ``alpha5`` arm (:func:`hydroarm.arms.load`) attached whole at
:data:`~hydroarm.hinsdale.config.MOUNT` with ``MjSpec.attach`` (names prefixed
``arm/``), and the water as records of the ``hydroarm_hydro`` numeric that the
native passive callback reads: one per element of the arm
(:meth:`~hydroarm.arms.ArmModel.hydro_elements`, at sites ``arm/hydro/…``; attached
by :func:`hydroarm.plant.attach_arm`, the UVMS plant's one path) and one for
the vehicle, as :mod:`hydroarm.uvms` does (its added mass, damping and buoyancy at the
sites ``vehicle_co`` and ``vehicle_cob``).

The vehicle's weights, foams, DVL and the arm base's buoyancy are forces fixed to the
vehicle (:data:`~hydroarm.hinsdale.config.FORCES`): their sum and first moment are
carried exactly by the vehicle's gravity (MuJoCo's, at its rigid centre of mass) and
one buoyancy at the centre :func:`buoyancy` solves for — the same force and moment at
every attitude, since all of them are vertical.

Variants (the baselines of ``validate``): ``full``; ``dry_arm`` (the arm's added mass,
drag and skin friction zero, its buoyancy kept); ``no_added_mass`` (no added mass on
the vehicle or the links). And :data:`STUDY_INERTIA`, for the study's own simulation:
no added mass, every body given the study's inertia (its URDF's, which lumps added
mass into the bodies; :mod:`hydroarm.hinsdale.urdf`) by a weightless welded child, the
weights unchanged.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from hydroarm import arms, hydro, plant
from hydroarm.hinsdale import config, urdf
from hydroarm.hinsdale.config import Params, buoyancy
from hydroarm.params import Water

ARM_PREFIX = "arm/"
VEHICLE = "vehicle"
VARIANTS = ("full", "dry_arm", "no_added_mass")
#: A variant for comparing with the study's own simulation (:mod:`hydroarm.hinsdale.studysim`):
#: its inertias (:mod:`hydroarm.hinsdale.urdf`), no added mass, the same weights.
STUDY_INERTIA = "study_inertia"
#: Plant timestep [s] (RK4): within 0.005° of 1 ms on a 23 s trial (003-0), six times faster.
TIMESTEP = 0.004
#: The joint servo (:func:`servo_torque`): a critically damped PD of this natural
#: frequency [rad/s] on each joint's effective inertia (:func:`servo_gains`), with the
#: joints' loads and the reference's velocity and acceleration fed forward.
SERVO_OMEGA = 40.0


@dataclasses.dataclass(frozen=True)
class Plant:
    """The compiled plant and the indices a replay needs.

    Attributes:
        model: the MuJoCo model (callback installed).
        arm: the arm.
        qpos: the arm joints' qpos indices (4,).
        dofs: the arm joints' qvel indices (4,).
        params: what it was built with.
        variant: one of :data:`VARIANTS`.
    """

    model: mujoco.MjModel
    arm: arms.ArmModel
    qpos: np.ndarray
    dofs: np.ndarray
    params: Params
    variant: str


def water(params: Params | None = None) -> Water:
    """The pool: fresh water of the study's density, still but for ``params``' current.

    The current (``current_x``, ``current_y``) is in the world frame, the pool's.
    """
    params = Params() if params is None else params
    return Water(density=config.DENSITY, current=(params.current_x, params.current_y, 0.0))


def vehicle_hydro(params: Params, variant: str) -> hydro.LinkHydro:
    """The vehicle's record: added mass, damping and buoyancy volume (at CO, body axes).

    ``trans_linear`` and ``trans_quadratic`` scale the translational damping's linear and
    quadratic terms, ``rot_damping`` both rotational ones.
    """
    damping = config.DAMPING_AS_RUN if params.damping == "as_run" else config.DAMPING_AS_NAMED
    force, _ = buoyancy(params)
    added = np.concatenate([config.ADDED_MASS, config.added_inertia()])
    if variant in ("no_added_mass", STUDY_INERTIA):
        added = np.zeros(6)
    return hydro.LinkHydro(
        added_mass=added,
        skin_friction=params.trans_linear * np.array(damping["linear"]),
        drag=params.trans_quadratic * np.array(damping["quadratic"]),
        lift=np.zeros(3),
        volume=force / (config.DENSITY * config.GRAVITY),
        cob=np.zeros(3),
        density=config.DENSITY,
        angular_linear=params.rot_damping * np.array(damping["angular_linear"]),
        angular_quadratic=params.rot_damping * np.array(damping["angular_quadratic"]),
    )


def _arm_hydro(h: hydro.LinkHydro, params: Params, variant: str) -> hydro.LinkHydro:
    if variant == "dry_arm":
        zero = np.zeros(3)
        return dataclasses.replace(
            h, added_mass=np.zeros(6), skin_friction=zero, drag=zero, lift=zero
        )
    if variant in ("no_added_mass", STUDY_INERTIA):
        h = dataclasses.replace(h, added_mass=np.zeros(6))
    return dataclasses.replace(h, drag=params.link_drag * h.drag)


def build(
    params: Params | None = None,
    variant: str = "full",
    *,
    timestep: float = TIMESTEP,
    backend: plant.Backend = "auto",
) -> Plant:
    """Compile the Hinsdale plant.

    Args:
        params: the identifiable parameters (default: the published configuration).
        variant: one of :data:`VARIANTS`.
        timestep: plant timestep [s] (RK4).
        backend: the passive callback (see :func:`hydroarm.plant.install_callback`).
    """
    params = Params() if params is None else params
    if variant not in (*VARIANTS, STUDY_INERTIA):
        raise ValueError(
            f"unknown variant {variant!r}; choose one of {VARIANTS + (STUDY_INERTIA,)}"
        )
    arm = arms.load("alpha5")
    fluid = water(params)
    spec = mujoco.MjSpec()
    spec.modelname = "hinsdale_uvms"
    spec.compiler.degree = False
    plant.set_options(
        spec, fluid, plant.MODES["paper"], timestep=timestep, integrator="RK4",
        gravity=config.GRAVITY,
    )  # fmt: skip
    body = spec.worldbody.add_body(name=VEHICLE)
    body.add_freejoint(name=VEHICLE)
    body.mass = config.RIGID_MASS
    body.ipos = list(config.RIGID_COM)
    body.inertia = config.rigid_inertia().tolist()
    body.explicitinertial = True
    _, cob = buoyancy(params)
    hull = body.add_geom(
        name="hull", type=mujoco.mjtGeom.mjGEOM_BOX, size=[b / 2 for b in config.BOX],
        density=0.0, contype=0, conaffinity=0, rgba=[0.25, 0.5, 0.62, 0.5],
    )  # fmt: skip
    del hull
    body.add_site(name="vehicle_co", pos=[0, 0, 0], group=5)
    body.add_site(name="vehicle_cob", pos=cob.tolist(), group=5)
    body.add_site(name="imu", pos=[0, 0, 0], group=5)
    mount = body.add_frame(pos=list(config.MOUNT))
    records = [
        dataclasses.replace(r, hydro=_arm_hydro(r.hydro, params, variant))
        for r in plant.attach_arm(
            spec, mount, arm, fluid, prefix=ARM_PREFIX, fallback_geom="hull", base_at_frame=True
        )
    ]
    vehicle = vehicle_hydro(params, variant)
    records.append(plant.HydroRecord(VEHICLE, "vehicle_co", "hull", "vehicle_cob", vehicle))
    spec.add_numeric(
        name=plant.NUMERIC_NAME, data=[0.0] * (plant.HEADER + len(records) * plant.RECORD_STRIDE)
    )
    with plant.callback_suspended():
        model = spec.compile()
        if variant == STUDY_INERTIA:
            _add_study_inertia(spec, model)
            model = spec.compile()
    plant.write_hydro_numeric(model, [], mode="paper", density=config.DENSITY, extra=records)
    plant.install_callback(backend=backend)
    joints = [model.joint(f"{ARM_PREFIX}{j}") for j in arm.joint_names]
    return Plant(
        model=model,
        arm=arm,
        qpos=np.array([model.jnt_qposadr[j.id] for j in joints]),
        dofs=np.array([model.jnt_dofadr[j.id] for j in joints]),
        params=params,
        variant=variant,
    )


def _add_study_inertia(spec: mujoco.MjSpec, model: mujoco.MjModel) -> None:
    """Give each body of :data:`hydroarm.hinsdale.urdf.BODIES` the study's inertia.

    The weights stay the configuration's. Where the study's centre of mass is the body's
    own (every body but the wrist, whose URDF link carries the jaw), the body takes the
    study's mass and tensor and the extra mass is made weightless (``gravcomp`` = extra
    / study mass). Otherwise a welded child carries the difference, weightless
    (``gravcomp`` 1); it must be a rigid body's.

    Raises:
        ValueError: a difference that no rigid body has.
    """
    study = urdf.inertias()
    for body, link in urdf.BODIES.items():
        mine, theirs = urdf.own(model, body), study[link]
        b = spec.body(body)
        if not urdf.welded(model, body) and np.allclose(theirs.com, mine.com, atol=1e-12):
            moments, axes = np.linalg.eigh(theirs.about_com)
            if np.linalg.det(axes) < 0:
                axes[:, 0] = -axes[:, 0]
            b.mass, b.ipos = theirs.mass, theirs.com.tolist()
            b.inertia = moments.tolist()
            b.iquat = Rotation.from_matrix(axes).as_quat(scalar_first=True).tolist()
            b.ialt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT  # the MJCF's euler dropped
            b.explicitinertial = True
            b.gravcomp = 1.0 - mine.mass / theirs.mass
            continue
        extra = theirs - mine
        if not urdf.is_rigid(extra):
            raise ValueError(f"{body}: the study's inertia less hydroarm's is no rigid body's")
        child = b.add_body(name=f"{body}/study_inertia", pos=extra.com.tolist())
        t = extra.about_com
        child.mass, child.ipos = extra.mass, [0.0, 0.0, 0.0]
        child.fullinertia = [t[0, 0], t[1, 1], t[2, 2], t[0, 1], t[0, 2], t[1, 2]]
        child.explicitinertial = True
        child.gravcomp = 1.0


def servo_gains(p: Plant, d: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness (4,) [N·m/rad] and damping (4,) [N·m·s/rad] of the joint servo at ``d``'s state.

    ``m_i ω²`` and ``2 m_i ω`` with m_i = 1/(M⁻¹)_ii the joint's effective inertia (M
    the joint-space inertia, added mass included, after ``mj_forward``; the smallest
    inertia the joint can show, with every other dof free) and ω =
    :data:`SERVO_OMEGA`: each joint follows its reference within a few hundredths of a
    second, stably at the plant's timestep.
    """
    full = plant.joint_inertia(p.model, d)
    inertia = 1.0 / np.diag(np.linalg.inv(full))[p.dofs]
    return inertia * SERVO_OMEGA**2, 2.0 * inertia * SERVO_OMEGA


def servo_torque(
    p: Plant,
    d: mujoco.MjData,
    gains: tuple[np.ndarray, np.ndarray],
    q_ref: np.ndarray,
    qd_ref: np.ndarray,
    qdd_ref: np.ndarray | float = 0.0,
) -> np.ndarray:
    """The joint servo's torque (4,) [N·m] at ``d``'s state: a computed-torque tracker.

    ``kp (q_ref − q) + kd (q̇_ref − q̇) + m q̈_ref + (qfrc_bias − qfrc_passive)`` on the
    arm's joints: the PD of :func:`servo_gains` (``m = kp / ω²`` the joints' effective
    inertias), the reference's acceleration, and the loads the joints carry — gravity,
    buoyancy, Coriolis and the water's forces — as MuJoCo last computed them in ``d``
    (the latest step's, or ``mj_forward``'s before the first). Without the loads a
    PD of this stiffness sags under the arm's own weight in water: 1–2° RMS at the
    shoulder and elbow on the shipped trials (up to 3.8°); with them each joint stays
    within 0.26° RMS on every trial (docs/validation.md).
    The real arm's joint controllers hold the recorded angles; the replay follows them.
    """
    kp, kd = gains
    a, v = p.qpos, p.dofs
    load = d.qfrc_bias[v] - d.qfrc_passive[v]
    return (
        kp * (q_ref - d.qpos[a]) + kd * (qd_ref - d.qvel[v]) + kp / SERVO_OMEGA**2 * qdd_ref + load
    )


def joint_angles(recorded: np.ndarray) -> np.ndarray:
    """The model's joint angles (…, 4) [rad] from the recorded Reach axes e, d, c, b."""
    return np.asarray(recorded) - np.array(config.JOINT_OFFSETS)


def hold_pose(p: Plant, d: mujoco.MjData, q: np.ndarray, duration: float) -> None:
    """Step ``d`` for ``duration`` [s] with the servo holding the joints at ``q`` (4,) [rad].

    The gains of :func:`servo_gains` at ``d``'s state (``mj_forward`` done), held; the
    vehicle free, with whatever ``d.qfrc_applied`` already holds on its dofs.
    """
    gains = servo_gains(p, d)
    zero = np.zeros(len(p.dofs))
    for _ in range(int(duration / p.model.opt.timestep)):
        d.qfrc_applied[p.dofs] = servo_torque(p, d, gains, q, zero)
        mujoco.mj_step(p.model, d)


def equilibrium(p: Plant, q: np.ndarray, duration: float = 60.0) -> np.ndarray:
    """Roll, pitch (2,) [rad] where the vehicle comes to rest with the joints held at ``q``."""
    m = p.model
    d = mujoco.MjData(m)
    d.qpos[3:7] = [1, 0, 0, 0]
    d.qpos[p.qpos] = q
    mujoco.mj_forward(m, d)
    hold_pose(p, d, q, duration)
    from hydroarm.uvms.plant import roll_pitch_yaw

    return roll_pitch_yaw(d.qpos[3:7])[:2]


def net_buoyancy(p: Plant, q: np.ndarray | None = None) -> float:
    """The plant's net vertical force at rest [N], + up: every buoyancy less every weight.

    The vehicle level at the origin, the joints at ``q`` (default zero) and every
    velocity zero: the free joint's world-z generalised force of the water (buoyancy)
    less that of gravity. Independent of ``q`` and of the attitude (all the forces are
    vertical).
    """
    m = p.model
    d = mujoco.MjData(m)
    d.qpos[3:7] = [1, 0, 0, 0]
    if q is not None:
        d.qpos[p.qpos] = q
    mujoco.mj_forward(m, d)
    return float(d.qfrc_passive[2] - d.qfrc_bias[2])
