"""The MuJoCo plant of the vehicle–manipulator system: uvms.xml with parameters applied.

The model is ``uvms_scene.xml`` (``uvms.xml`` in the water of ``water.xml``) as an
``MjSpec``, with a :class:`~hydroarm.uvms.params.UVMSParams` written into it: the
arm's links as in :func:`hydroarm.plant.build_model` (names prefixed ``arm/``), the
vehicle's mass and inertia (with the trim foam's, by the parallel-axis theorem), its
centre of buoyancy (hull and foam together), the mount, the thruster layout, lag and
limits (with the ``"article"`` thruster model no lag: its third-order response runs
outside MuJoCo, :class:`hydroarm.uvms.thrusters.ThrustResponse`).

Hydrodynamics, one source of truth again: the vehicle is one more record of the
``hydroarm_hydro`` numeric read by the same passive callback as the arm's links
(:func:`hydroarm.plant.passive_python` and its C translation), so its 6×6 added mass
goes into the joint-space inertia on the free joint's six dofs (ΣJᵀAJ with the
vehicle's body Jacobian, which for the free joint is the identity rotated into the
body frame) together with the links', which move with the base; its Kirchhoff
velocity terms, linear and quadratic damping on the velocity relative to the
current (``opt.wind``) and buoyancy at the centre of buoyancy come from
:mod:`hydroarm.hydro`. Modes: ``paper`` (all of it) and ``none`` (dry, rigid); the
``mujoco`` mode of the fixed arm has no counterpart here (MuJoCo's ellipsoid model
knows nothing of the vehicle's identified coefficients) and is refused
(:func:`uvms_modes`).

Generalised coordinates are MuJoCo's: qpos = (vehicle position in the world [m],
vehicle orientation quaternion (w, x, y, z), q₁..qₙ [rad]); qvel = (vehicle linear
velocity in the world frame [m/s], angular velocity in the body frame [rad/s],
q̇₁..q̇ₙ [rad/s]); n = 3 for the paper's arm, any arm's own n otherwise.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from hydroarm import hydro, plant
from hydroarm.arms.model import ArmModel
from hydroarm.params import GRAVITY, Water
from hydroarm.plant import Backend, HydroRecord, Mode, PlantError
from hydroarm.uvms.params import Mount, UVMSParams

#: The arm's name prefix in uvms.xml.
ARM_PREFIX = "arm/"
VEHICLE = "vehicle"
THRUSTER_NAMES = tuple(f"thruster{i}" for i in range(1, 9))
#: The paper arm's mount in uvms.xml: a visual bracket above the frame ``arm_mount``, moved
#: with the mount, deleted with the arm when another arm (or none) rides the vehicle.
STRUT = "strut"
#: Named sensors of uvms.xml: the vehicle's pose (world frame) and body-frame velocities.
VEHICLE_SENSORS = ("vehicle_pos", "vehicle_quat", "vehicle_linvel", "vehicle_angvel")


def uvms_modes() -> list[str]:
    """The registered hydrodynamics modes a UVMS plant can be built in.

    Those without MuJoCo's fluid model and without FLAG_GEOM_FRAME: MuJoCo's
    ellipsoid model knows nothing of the vehicle's identified coefficients.
    """
    return [
        name
        for name, m in plant.MODES.items()
        if not m.fluid_model and not m.flags & plant.FLAG_GEOM_FRAME
    ]


def check_mode(mode: Mode) -> None:
    """A PlantError naming the choices unless ``mode`` is one of :func:`uvms_modes`."""
    if mode not in uvms_modes():
        raise PlantError(
            f"hydrodynamics mode {mode!r} is not available on the vehicle; choose one of "
            f"{uvms_modes()}"
        )


def vehicle_hydro(params: UVMSParams, water: Water, *, mode: Mode = "paper") -> hydro.LinkHydro:
    """The vehicle's hydrodynamic matrices (at CO, body frame), as the callback reads them.

    The identified added mass and damping of [vB22], the added mass and the quadratic
    damping scaled with the water's density as buoyancy is (by ρ/ρ_ref,
    :meth:`~hydroarm.uvms.params.VehicleParams.density_scale`: exactly 1 at the
    reference density, the default water's); the displaced volume is the hull's plus
    the trim foam's (:func:`centre_of_buoyancy` says where).
    """
    v = params.vehicle
    wet = plant.MODES[mode].in_water
    rho = water.density if wet else 0.0
    scale = 1.0 if wet else 0.0
    inertial = scale * v.density_scale(water.density)  # ∝ ρ: added mass, form drag
    lin, quad = np.array(v.linear_damping), np.array(v.quadratic_damping)
    return hydro.LinkHydro(
        added_mass=inertial * np.array(v.added_mass),
        skin_friction=scale * lin[:3],
        drag=inertial * quad[:3],
        lift=np.zeros(3),
        volume=v.volume + params.trim.volume,  # hull, foam and ballast
        cob=centre_of_buoyancy(params),
        density=rho,
        angular_linear=scale * lin[3:],
        angular_quadratic=inertial * quad[3:],
    )


def centre_of_buoyancy(params: UVMSParams) -> np.ndarray:
    """Centroid (3,) [m] of the hull's and the trim's displaced volume, body frame."""
    v = params.vehicle
    parts = params.trim.parts()
    total = v.volume + sum(p.volume for p in parts)
    if total <= 0.0:
        return np.array(v.cob)
    moment = v.volume * np.array(v.cob) + sum(p.volume * np.array(p.centre) for p in parts)
    return moment / total


def vehicle_rigid_body(params: UVMSParams) -> tuple[float, np.ndarray, np.ndarray]:
    """The vehicle with its trim (foam and ballast, solid boxes): mass, centre and inertia.

    Returns:
        Mass [kg], centre of mass (3,) [m] and inertia (3, 3) about it [kg·m²], body
        frame.
    """
    v = params.vehicle
    bodies = [(v.mass, np.array(v.cog), np.diag(v.inertia))]
    for part in params.trim.parts():
        a, b, c = (2.0 * h for h in part.half_size)
        box = part.mass / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
        bodies.append((part.mass, np.array(part.centre), box))
    m = sum(mass for mass, _, _ in bodies)
    com = sum(mass * c for mass, c, _ in bodies) / m

    def shift(mass: float, d: np.ndarray) -> np.ndarray:
        return mass * (d @ d * np.eye(3) - np.outer(d, d))

    inertia = sum(i + shift(mass, c - com) for mass, c, i in bodies)
    return m, com, inertia


def _zaxis_quat(direction: Sequence[float]) -> list[float]:
    """A quaternion (w, x, y, z) turning +z onto ``direction`` (unit)."""
    quat = np.zeros(4)
    mujoco.mju_quatZ2Vec(quat, np.asarray(direction, dtype=float))
    return quat.tolist()


def build_spec(
    params: UVMSParams,
    water: Water,
    *,
    mode: Mode = "paper",
    timestep: float = 0.001,
    integrator: str = "RK4",
    gravity: float = GRAVITY,
    fixed_vehicle: bool = False,
) -> mujoco.MjSpec:
    """The UVMS scene as an ``MjSpec`` with ``params``, ``water`` and ``mode`` applied.

    ``fixed_vehicle`` removes the vehicle's free joint: the vehicle is welded to the
    world where the keyframe ``home`` puts it (the arm on a fixed base, for checks).
    The paper's arm is arm.xml's, its parameters written in
    (:func:`hydroarm.plant.apply_arm`), its mount's :data:`STRUT` moved with it; any
    other arm (an :class:`~hydroarm.arms.ArmModel`) is attached whole at the mount
    frame ``arm_mount`` by :func:`hydroarm.plant.attach_arm`, its file's world frame at
    the mount, in place of arm.xml's (and without its strut).
    """
    return _build_spec(
        params,
        water,
        mode=mode,
        timestep=timestep,
        integrator=integrator,
        gravity=gravity,
        fixed_vehicle=fixed_vehicle,
    )[0]


def _build_spec(
    params: UVMSParams,
    water: Water,
    *,
    mode: Mode = "paper",
    timestep: float = 0.001,
    integrator: str = "RK4",
    gravity: float = GRAVITY,
    fixed_vehicle: bool = False,
) -> tuple[mujoco.MjSpec, list[HydroRecord]]:
    """:func:`build_spec`, and any arm's hydro records (none for the paper's)."""
    check_mode(mode)
    hydro_mode = plant.MODES[mode]
    spec = mujoco.MjSpec.from_file(str(plant.models_dir() / "uvms_scene.xml"))
    vehicle_home = list(spec.key("home").qpos)[:7]
    plant.set_options(
        spec, water, hydro_mode, timestep=timestep, integrator=integrator, gravity=gravity
    )
    records: list[HydroRecord] = []
    if params.arm is None:  # the vehicle alone
        _remove_arm(spec)
    elif isinstance(params.arm, ArmModel):  # any arm: attached whole at the mount
        _remove_arm(spec)
        records = plant.attach_arm(
            spec,
            spec.frame("arm_mount"),
            params.arm,
            water,
            mode=mode,
            prefix=ARM_PREFIX,
            fallback_geom="hull",
        )
    else:
        plant.apply_arm(spec, params.arm, hydro_mode, prefix=ARM_PREFIX)
        _carry_to_mount(spec.geom(STRUT), spec.frame("arm_mount"), params.mount)

    body = spec.body(VEHICLE)
    mass, com, inertia = vehicle_rigid_body(params)
    body.mass = mass
    body.ipos = com.tolist()
    # principal axes (MuJoCo's body inertia is diagonal in the frame iquat)
    moments, axes = np.linalg.eigh(inertia)
    if np.linalg.det(axes) < 0.0:
        axes[:, 0] = -axes[:, 0]
    iquat = np.zeros(4)
    mujoco.mju_mat2Quat(iquat, axes.flatten())
    body.inertia = moments.tolist()
    body.iquat = iquat.tolist()
    body.explicitinertial = True
    spec.site("vehicle_cob").pos = centre_of_buoyancy(params).tolist()
    trim = params.trim
    for name, part in (("foam", trim.foam_volume > 0.0), ("ballast", trim.ballast_mass > 0.0)):
        geom = spec.geom(name)
        if not part:
            spec.delete(geom)
    for part in trim.parts():
        geom = spec.geom("foam" if part.mass < part.volume * 1000.0 else "ballast")
        geom.size = list(part.half_size)
        geom.pos = list(part.centre)

    mount = spec.frame("arm_mount")
    mount.pos = list(params.mount.position)
    mount.quat = list(params.mount.quat)

    th = params.thrusters
    if th.count != len(THRUSTER_NAMES):
        raise PlantError(f"uvms.xml has {len(THRUSTER_NAMES)} thrusters, the layout {th.count}")
    for name, pos, direction in zip(THRUSTER_NAMES, th.positions, th.directions, strict=True):
        quat = _zaxis_quat(direction)
        for element in (spec.geom(name), spec.site(name)):
            element.pos = list(pos)
            element.quat = quat
        act = spec.actuator(name)
        act.dynprm[0] = th.time_constant
        act.ctrlrange = [-th.max_reverse, th.max_forward]
        if th.model == "article":  # force = ctrl: the response runs in UVMSPhysics.step
            act.dyntype = mujoco.mjtDyn.mjDYN_NONE

    # the arm's own keyframe came along with it (its qpos lacks the vehicle's): drop it
    for key in list(spec.keys):
        if key.name != "home":
            spec.delete(key)
    if isinstance(params.arm, ArmModel):  # (attaching merged the arm's own "home" into it)
        spec.key("home").qpos = vehicle_home + [float(x) for x in params.arm.home]
    if fixed_vehicle:
        home = spec.key("home")
        qpos = list(home.qpos)
        body.pos = qpos[:3]
        body.quat = qpos[3:7]
        home.qpos = qpos[7:]
        spec.delete(spec.joint(VEHICLE))
    if isinstance(params.arm, ArmModel):
        nrec = len(records) + 1
    else:
        nrec = (0 if params.arm is None else len(plant.LINK_NAMES)) + 1
    spec.add_numeric(
        name=plant.NUMERIC_NAME, data=[0.0] * (plant.HEADER + nrec * plant.RECORD_STRIDE)
    )
    return spec, records


def _carry_to_mount(geom: mujoco.MjsGeom, frame: mujoco.MjsFrame, mount: Mount) -> None:
    """Move ``geom`` (vehicle frame) with the arm's mount from ``frame``'s pose to ``mount``.

    T_geom ← T_mount · T_frame⁻¹ · T_geom; at the file's own mount nothing changes (the
    model is the file's to the bit).
    """
    old_pos, old_quat = np.array(frame.pos, float), np.array(frame.quat, float)
    new_pos, new_quat = np.array(mount.position), np.array(mount.quat)
    if np.array_equal(old_pos, new_pos) and np.array_equal(old_quat, new_quat):
        return
    inv_pos, inv_quat = np.zeros(3), np.zeros(4)
    mujoco.mju_negPose(inv_pos, inv_quat, old_pos, old_quat)
    rel_pos, rel_quat = np.zeros(3), np.zeros(4)
    mujoco.mju_mulPose(rel_pos, rel_quat, new_pos, new_quat, inv_pos, inv_quat)
    pos, quat = np.zeros(3), np.zeros(4)
    geom_pos, geom_quat = np.array(geom.pos, float), np.array(geom.quat, float)
    mujoco.mju_mulPose(pos, quat, rel_pos, rel_quat, geom_pos, geom_quat)
    geom.pos, geom.quat = pos.tolist(), quat.tolist()


def _remove_arm(spec: mujoco.MjSpec) -> None:
    """Delete the paper arm from ``spec``: its bodies, actuators and sensors and its mount.

    The arm's elements are those named ``arm/…``; its mount is the visual bracket
    :data:`STRUT` under the vehicle, on which no other arm sits.
    """
    for element in [*spec.sensors, *spec.actuators]:
        if element.name.startswith(ARM_PREFIX):
            spec.delete(element)
    spec.delete(spec.body(f"{ARM_PREFIX}base"))
    spec.delete(spec.geom(STRUT))


def build_model(
    params: UVMSParams | None = None,
    water: Water | None = None,
    *,
    mode: Mode = "paper",
    timestep: float = 0.001,
    integrator: str = "RK4",
    gravity: float = GRAVITY,
    backend: Backend = "auto",
    edit_spec: Sequence[Callable[[mujoco.MjSpec], None]] = (),
    fixed_vehicle: bool = False,
) -> mujoco.MjModel:
    """Compile the UVMS plant and install the passive callback (as the arm's plant).

    Args:
        params: the system; default :meth:`UVMSParams.default` (no payload, trimmed).
        water: the fluid; default ``Water()``.
        mode: one of :func:`uvms_modes` (``paper``, ``none``).
        timestep: plant timestep [s].
        integrator: MuJoCo integrator.
        gravity: gravitational acceleration [m/s²].
        backend: the passive callback, see :func:`hydroarm.plant.install_callback`.
        edit_spec: functions applied to the ``MjSpec`` before compiling.
        fixed_vehicle: weld the vehicle to the world (see :func:`build_spec`).
    """
    water = Water() if water is None else water
    params = UVMSParams.default(water=water) if params is None else params
    spec, records = _build_spec(
        params,
        water,
        mode=mode,
        timestep=timestep,
        integrator=integrator,
        gravity=gravity,
        fixed_vehicle=fixed_vehicle,
    )
    for edit in edit_spec:
        edit(spec)
    with plant.callback_suspended():
        model = spec.compile()
    wet = plant.MODES[mode].in_water
    vehicle = HydroRecord(
        VEHICLE, "vehicle_co", "hull", "vehicle_cob", vehicle_hydro(params, water, mode=mode)
    )
    paper_arm = params.arm is not None and not isinstance(params.arm, ArmModel)
    plant.write_hydro_numeric(
        model,
        plant.link_hydro_for_mode(params.arm, water, mode) if paper_arm else [],
        mode=mode,
        density=water.density if wet else 0.0,
        prefix=ARM_PREFIX,
        extra=[*records, vehicle],
    )
    plant.install_callback(backend=backend)
    return model


# --- named readouts -------------------------------------------------------------------


def arm_joint_names(model: mujoco.MjModel) -> list[str]:
    """The arm's hinge joints (names with the prefix ``arm/``), base to tip."""
    names = [model.joint(j).name for j in range(model.njnt)]
    return [n for n in names if n.startswith(ARM_PREFIX)]


def arm_dofs(model: mujoco.MjModel) -> np.ndarray:
    """The arm joints' indices (n,) in qvel."""
    return np.array([model.jnt_dofadr[model.joint(j).id] for j in arm_joint_names(model)])


def arm_qpos(model: mujoco.MjModel) -> np.ndarray:
    """The arm joints' indices (n,) in qpos."""
    return np.array([model.jnt_qposadr[model.joint(j).id] for j in arm_joint_names(model)])


def vehicle_pose(data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """The vehicle's position (3,) [m] and quaternion (4,) (w, x, y, z), world frame."""
    return data.qpos[:3].copy(), data.qpos[3:7].copy()


def body_velocity(data: mujoco.MjData) -> np.ndarray:
    """The vehicle's body-frame twist ν = (u, v, w, p, q, r) (6,) [m/s, rad/s] at CO."""
    R = data.xmat[1].reshape(3, 3)
    return np.concatenate((R.T @ data.qvel[:3], data.qvel[3:6]))


def tool_position(data: mujoco.MjData) -> np.ndarray:
    """The tool tip in the world frame (3,) [m]."""
    return data.site(f"{ARM_PREFIX}{'tool'}").xpos.copy()


def roll_pitch_yaw(quat: np.ndarray) -> np.ndarray:
    """Z-Y-X Euler angles (φ, θ, ψ) (3,) [rad] of a (w, x, y, z) quaternion.

    scipy's :class:`~scipy.spatial.transform.Rotation` (the quaternion normalised
    first; equal to the closed-form atan2/asin expressions to round-off on unit
    quaternions, tests/test_uvms_plant.py). At the gimbal lock (θ = ±90°) it sets the
    roll to 0 and warns.
    """
    return Rotation.from_quat(np.asarray(quat, float), scalar_first=True).as_euler("ZYX")[::-1]


def vehicle_attitude_deg(qpos: np.ndarray) -> np.ndarray:
    """(N, 3) roll, pitch, yaw [deg] (Z-Y-X) of the vehicle in each row of ``qpos`` (N, nq)."""
    quats = np.asarray(qpos, dtype=float)[:, 3:7]
    return np.degrees(np.array([roll_pitch_yaw(q) for q in quats]).reshape(-1, 3))
