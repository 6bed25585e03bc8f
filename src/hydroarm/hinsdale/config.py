"""The Hinsdale 2023 configuration: the BlueROV2 Heavy as tested, every number with its source.

Sources (``hkolano/UVMS-SysID-with-EAs``, commit 18d9b2f, MIT licence): *MNH*
``src/julia-sim/ConfigFiles/MagicNumBlueROVHardware.jl``, *MNA* ``MagicNumAlpha.jl``,
*CMN* ``ConstMagicNums.jl``, *URDF* ``urdf/blue_rov_hardware_fixedjaw.urdf`` (the file
``MainPitchValidation.jl`` loads), *MPV* ``src/julia-sim/MainPitchValidation.jl``,
*HC* ``src/julia-sim/HydroCalc.jl``. The table of docs/validation.md lists them.

Conventions of the source, read from its code:

- Frames: the vehicle frame is the URDF's ``vehicle_frame``, x forward, y left, z up
  (hydroarm's FLU); points are in it, in metres. Forces are magnitudes in newtons
  (``grav_mag_dict`` and ``buoyancy_mag_dict`` hold ``mass × 9.81`` or, for the added
  parts, their weight in water), applied along the world's ∓z at those points (*HC*).
- Damping: *HC* computes ``tau_d = -d_lin .* vel - d_nonlin .* vel .* abs.(vel)`` with
  ``vel = velocity(state, joint_dict["vehicle"])``, the floating joint's velocity in
  RigidBodyDynamics.jl's order **[ω; v]** (angular first, body frame), and builds
  ``Wrench(frame, tau_d[1:3], tau_d[4:6])`` (angular, linear). So the coefficients
  4.03, 6.22, 5.18 (and 18.18, 21.66, 36.99) act on the **rotation** p, q, r and the
  ones named ``d_lin_angular`` = 0.07 (``d_nonlin_angular`` = 1.55) on the
  **translation**: the model as run, which its foams and centre of buoyancy were tuned
  with. :data:`DAMPING_AS_NAMED` is the other reading (errata H1).
- Masses: the URDF's ``vehicle_frame`` mass 25.14 kg is "measured hardware mass minus
  alpha mass = 14.24 kg" plus the added mass "5.5 x, 12.7 y, 14.57 z (avg 10.9)" lumped
  (its comments). hydroarm keeps the 14.24 kg rigid and the three added masses apart.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hydroarm.params import ParameterError

#: The study's gravity [m/s²] (*MNH*, *MNA*: every weight is ``× 9.81``).
GRAVITY = 9.81
#: The study's water density [kg/m³] (*CMN* ``rho``).
DENSITY = 997.0
#: Reach axis e (base) and b (wrist) zero offsets [rad]: the model's joint = axis − offset
#: (*MPV*: ``set_configuration!(state, joint_dict["base"], js_df[1,:axis_e_pos]-3.07)``,
#: ``...["wrist"], js_df[1,:axis_b_pos]-2.879``); d and c are used as recorded.
JOINT_OFFSETS = (3.07, 0.0, 0.0, 2.879)


@dataclasses.dataclass(frozen=True)
class PointForce:
    """A vertical force fixed to the vehicle: a weight (down) or a buoyancy (up).

    Attributes:
        name: the source's name.
        force: signed [N], + up (buoyancy), − down (weight).
        point: where it acts, vehicle frame [m].
        source: file and variable.
    """

    name: str
    force: float
    point: tuple[float, float, float]
    source: str


#: The vehicle's own weight and buoyancy and the added parts, as the study applies them.
FORCES = (
    PointForce("vehicle buoyancy", 13.082 * GRAVITY, (0.0074, 0.0, 0.02),
               "MNH buoyancy_mag_dict/cob_vec_dict['vehicle'] (the 'pitch = .025, imu' set)"),
    PointForce("vehicle weight", -13.17 * GRAVITY, (0.0, 0.0, 0.0),
               "MNH grav_mag_dict/com_vec_dict['vehicle']"),
    PointForce("weightCA", -3.24, (-0.20, 0.165, -0.075), "MNH grav_mag_dict/com_vec_dict"),
    PointForce("weightBL", -1.62, (-0.0975, 0.1275, -0.1325), "MNH grav_mag_dict/com_vec_dict"),
    PointForce("weightBR", -1.62, (-0.0975, -0.1275, -0.1325), "MNH grav_mag_dict/com_vec_dict"),
    PointForce("dvl", -0.69, (-0.1887, 0.0439, -0.1095 + 0.05), "MNH grav_mag_dict/com_vec_dict"),
    PointForce("dvlbracket", -1.01, (-0.1887 + 0.0345, 0.0439, -0.1295 + 0.05),
               "MNH grav_mag_dict/com_vec_dict"),
    PointForce("foamL", 8.46, (0.0, 0.11, 0.027),
               "MNH buoyancy_mag_dict/cob_vec_dict (the last of three assignments)"),
    PointForce("foamR", 8.66 + 0.2, (0.0, -0.11, 0.027),
               "MNH buoyancy_mag_dict/cob_vec_dict (the last of three assignments)"),
)  # fmt: skip

#: The arm's mount: the base link's origin in the vehicle frame, axes parallel
#: (*URDF* joint ``arm_to_vehicle``, xyz = .25 -.10965 0.005, rpy = 0).
MOUNT = (0.25, -0.10965, 0.005)
#: The arm's base link (fixed to the vehicle): its buoyancy (*MNA* ``link_volumes``
#: ``armbase`` 0.202 L at its ``com_vec_dict`` point, which *UVMSsetup.jl* also uses as
#: its centre of buoyancy); its 0.341 kg are the ``alpha5`` base body's own.
ARMBASE_VOLUME = 0.202e-3
ARMBASE_COB = (-0.075, -0.006, -0.003)

#: The vehicle's rigid mass [kg] (*URDF* comment "measured hardware mass minus alpha
#: mass = 14.24kg") and centre of mass (*URDF* ``vehicle_frame`` inertial origin).
RIGID_MASS = 14.24
RIGID_COM = (0.0, 0.0, -0.02)
#: The source's vehicle inertia, rigid and added together [kg·m²] (*URDF* inertia of
#: ``vehicle_frame``, ixx .228, iyy .381, izz .4185, about its inertial origin).
TOTAL_INERTIA = (0.228, 0.381, 0.4185)
#: The box the source's comment sizes the vehicle by [m] (*URDF*/*MNH* comment xd, yd, zd).
BOX = (0.4571, 0.3381, 0.127)
#: Translational added mass [kg] (*URDF* comment "5.5 x, 12.7 y, 14.57 z").
ADDED_MASS = (5.5, 12.7, 14.57)

#: Damping as run (see the module docstring): translation linear [N·s/m], quadratic
#: [N·s²/m²]; rotation linear [N·m·s], quadratic [N·m·s²] (*MNH* ``d_lin_coeffs``,
#: ``d_nonlin_coeffs`` applied to [ω; v]).
DAMPING_AS_RUN = {
    "linear": (0.07, 0.07, 0.07),
    "quadratic": (1.55, 1.55, 1.55),
    "angular_linear": (4.03, 6.22, 5.18),
    "angular_quadratic": (18.18, 21.66, 36.99),
}
#: Damping as its names read (the first three translational): errata H1.
DAMPING_AS_NAMED = {
    "linear": (4.03, 6.22, 5.18),
    "quadratic": (18.18, 21.66, 36.99),
    "angular_linear": (0.07, 0.07, 0.07),
    "angular_quadratic": (1.55, 1.55, 1.55),
}


def rigid_inertia() -> np.ndarray:
    """The vehicle's rigid rotational inertia (3,) [kg·m²]: the source's box of 14.24 kg.

    ``m/12 (yd² + zd²)`` etc. with the comment's xd, yd, zd (hydroarm's split of the
    URDF's lumped inertia; the rest is added inertia, :func:`added_inertia`).
    """
    x, y, z = BOX
    m = RIGID_MASS / 12.0
    return np.array([m * (y * y + z * z), m * (x * x + z * z), m * (x * x + y * y)])


def added_inertia() -> np.ndarray:
    """The vehicle's rotational added mass (3,) [kg·m²]: the URDF's total less the rigid box."""
    return np.array(TOTAL_INERTIA) - rigid_inertia()


@dataclasses.dataclass(frozen=True)
class Params:
    """The identifiable parameters (all zero or one: the published configuration).

    Attributes:
        cob_dx: offset of the vehicle's centre of buoyancy, forward [m].
        cob_dy: offset of the vehicle's centre of buoyancy, left [m].
        cob_dz: offset of the vehicle's centre of buoyancy, up [m] (the righting arm).
        rot_damping: scale of the vehicle's rotational damping (linear and quadratic).
        link_drag: scale of the arm links' drag.
        imu_roll: the IMU's mounting roll: measured = vehicle + this [rad].
        imu_pitch: the IMU's mounting pitch [rad].
        joint_lead: the joint record's clock against the IMU's: the joints are at
            the recorded angle of time t + joint_lead at time t [s] (a transport or
            time-stamping delay of the arm's states).
        buoyancy_offset: a vertical force added to the fixed forces at the vehicle
            frame's origin (where the source applies the vehicle's weight), + up [N]:
            the error of the configuration's net buoyancy (:data:`HEAVE`).
        trans_linear: scale of the vehicle's linear translational damping, every axis
            (:data:`HEAVE`).
        trans_quadratic: scale of its quadratic translational damping.
        current_x: the pool water's velocity along the pool frame's x [m/s]: whatever
            pushes the vehicle steadily sideways (a circulation, the tether), as a
            uniform current the vehicle's and the links' drag act against.
        current_y: the same along the pool frame's y [m/s].
        damping: ``"as_run"`` (:data:`DAMPING_AS_RUN`) or ``"as_named"``.
        trim: each trial's own trim (:func:`hydroarm.hinsdale.replay.trim_moment`): a
            constant moment on the vehicle, body frame, that makes the trial's measured
            initial state a rest with the arm at its first pose. From the initial state
            alone (what the ``hold`` baseline also uses), not from the motion after it.
            With it, the static offsets (``cob_dx``, ``cob_dy``, ``imu_roll``,
            ``imu_pitch``) are no longer what sets the attitude at rest (:data:`TRIMMED`).
    """

    cob_dx: float = 0.0
    cob_dy: float = 0.0
    cob_dz: float = 0.0
    rot_damping: float = 1.0
    link_drag: float = 1.0
    imu_roll: float = 0.0
    imu_pitch: float = 0.0
    joint_lead: float = 0.0
    buoyancy_offset: float = 0.0
    trans_linear: float = 1.0
    trans_quadratic: float = 1.0
    current_x: float = 0.0
    current_y: float = 0.0
    damping: str = "as_run"
    trim: bool = False

    def __post_init__(self) -> None:
        for f in PARAMETERS:
            value = getattr(self, f)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ParameterError(f"hinsdale parameter {f} must be finite, got {value!r}")
            low, high = BOUNDS[f]
            if not low <= value <= high:
                raise ParameterError(f"hinsdale parameter {f} = {value!r} not in [{low}, {high}]")
        if self.damping not in ("as_run", "as_named"):
            raise ParameterError(f"hinsdale damping {self.damping!r}: choose as_run or as_named")
        if not isinstance(self.trim, bool):
            raise ParameterError(f"hinsdale trim must be true or false, got {self.trim!r}")

    def vector(self, names: Sequence[str] | None = None) -> np.ndarray:
        """The parameters ``names`` (default :data:`FITTED`) as a vector."""
        return np.array([getattr(self, f) for f in names or FITTED], dtype=float)

    def with_vector(self, x: np.ndarray, names: Sequence[str] | None = None) -> Params:
        """A copy with the parameters ``names`` (default :data:`FITTED`) set to ``x``."""
        pairs = zip(names or FITTED, x, strict=True)
        return dataclasses.replace(self, **{f: float(v) for f, v in pairs})


def buoyancy(params: Params) -> tuple[float, np.ndarray]:
    """The vehicle's one buoyancy: force [N] and centre (3,) [m] carrying every fixed force.

    With W = m g at the rigid centre of mass c_g (MuJoCo's gravity), the buoyancy
    F_b = ΣF_i + W at c_b = (ΣF_i c_i + W c_g)/F_b reproduces the sum and first moment
    of :data:`FORCES`, the arm base's buoyancy and ``buoyancy_offset`` (at the
    origin); the parameters' centre-of-buoyancy offsets move the vehicle's own
    buoyancy (13.082 kg).
    """
    shift = np.array([params.cob_dx, params.cob_dy, params.cob_dz])
    forces = [
        (f.force, np.array(f.point) + (shift if f.name == "vehicle buoyancy" else 0.0))
        for f in FORCES
    ]
    forces.append((params.buoyancy_offset, np.zeros(3)))
    base = DENSITY * ARMBASE_VOLUME * GRAVITY
    forces.append((base, np.array(MOUNT) + np.array(ARMBASE_COB)))
    weight = RIGID_MASS * GRAVITY
    total = sum(f for f, _ in forces) + weight
    moment = sum(f * c for f, c in forces) + weight * np.array(RIGID_COM)
    return total, moment / total


#: The attitude set: what ``hydroarm identify`` fits first, on the roll and pitch errors.
FITTED = (
    "cob_dx", "cob_dy", "cob_dz", "rot_damping", "link_drag", "imu_roll", "imu_pitch",
    "joint_lead",
)  # fmt: skip
#: The attitude set with each trial's own trim (``Params.trim``): the per-trial trim sets
#: the attitude at rest in the first pose, so the static offsets (the centre of
#: buoyancy's horizontal shift, the IMU's mounting) are left at the starting point's
#: values and the fit is of what shapes the response to the arm's motion.
TRIMMED = ("cob_dz", "rot_damping", "link_drag", "joint_lead")
#: The heave set: what it fits then, the attitude set held, on the position errors.
HEAVE = ("buoyancy_offset", "trans_linear", "trans_quadratic", "current_x", "current_y")
#: Every number of the ``[hinsdale]`` table, in its order.
PARAMETERS = FITTED + HEAVE
#: The table's other keys: the damping's reading and the per-trial trim.
SWITCHES = ("damping", "trim")
#: The bounds: attitude set a centimetre-scale shift, down to the as-named damping's
#: 1/100, 5°, half a second; heave set ±2 N (the DVL's weight in water is 0.69 N), up to
#: 1000 × the as-run translational damping (the as-named heave damping is 74 × and 24 ×
#: its linear and quadratic terms), ±0.1 m/s (four times the trials' drift).
BOUNDS = {
    "cob_dx": (-0.02, 0.02),
    "cob_dy": (-0.02, 0.02),
    "cob_dz": (-0.02, 0.05),
    "rot_damping": (0.01, 10.0),
    "link_drag": (0.0, 10.0),
    "imu_roll": (-0.09, 0.09),
    "imu_pitch": (-0.09, 0.09),
    "joint_lead": (-0.5, 0.5),
    "buoyancy_offset": (-2.0, 2.0),
    "trans_linear": (0.0, 1000.0),
    "trans_quadratic": (0.1, 1000.0),
    "current_x": (-0.1, 0.1),
    "current_y": (-0.1, 0.1),
}
UNITS = {
    "cob_dx": "m",
    "cob_dy": "m",
    "cob_dz": "m",
    "rot_damping": "",
    "link_drag": "",
    "imu_roll": "rad",
    "imu_pitch": "rad",
    "joint_lead": "s",
    "buoyancy_offset": "N",
    "trans_linear": "",
    "trans_quadratic": "",
    "current_x": "m/s",
    "current_y": "m/s",
}
#: What each parameter means physically (docs/validation.md's table).
MEANINGS = {
    "cob_dx": "the vehicle's own centre of buoyancy moved forward",
    "cob_dy": "… moved left",
    "cob_dz": "… moved up (a longer righting arm)",
    "rot_damping": "scale of the rotational damping as run (4.03, 6.22, 5.18 N·m·s; "
    "18.18, 21.66, 36.99 N·m·s²)",
    "link_drag": "scale of the arm links' quadratic drag",
    "imu_roll": "the IMU's mounting roll: it reads the vehicle's roll plus this",
    "imu_pitch": "the IMU's mounting pitch",
    "joint_lead": "the joint record's clock lag behind the IMU's",
    "buoyancy_offset": "net buoyancy added at the vehicle's origin (+ up): the error of "
    "the configuration's +0.028 N (errata H6)",
    "trans_linear": "scale of the linear translational damping as run (0.07 N·s/m, every axis)",
    "trans_quadratic": "scale of the quadratic translational damping as run "
    "(1.55 N·s²/m², every axis)",
    "current_x": "uniform water velocity along the pool's x: what pushes the vehicle "
    "steadily sideways (a circulation or the tether)",
    "current_y": "… along the pool's y",
}
#: The table of the task file that holds identified values.
TABLE = "hinsdale"


def attitude_set_only(params: Params) -> Params:
    """``params`` with the heave set (:data:`HEAVE`) back at its published values.

    What ``validate`` runs by default: the attitude set of an identified table, the
    vehicle's heave as published (``--heave`` keeps the table's heave set too).
    """
    published = Params()
    return dataclasses.replace(params, **{n: getattr(published, n) for n in HEAVE})


def identified_path() -> Path:
    """The shipped identified parameters: ``tasks/hinsdale_identified.toml``."""
    return Path(__file__).resolve().parents[3] / "tasks" / "hinsdale_identified.toml"


def trimmed_path() -> Path:
    """The parameters identified with each trial's own trim: ``tasks/hinsdale_trimmed.toml``."""
    return identified_path().with_name("hinsdale_trimmed.toml")


def params_from_table(table: Mapping[str, Any], where: str) -> Params:
    """:class:`Params` from a task file's ``[hinsdale]`` table (keys of :data:`PARAMETERS`).

    Raises:
        ParameterError: an unknown key, or a value not a finite number within
            :data:`BOUNDS`, naming ``where`` and the key.
    """
    values = {}
    for key, value in table.items():
        if key not in PARAMETERS and key not in SWITCHES:
            raise ParameterError(
                f"{where}: [{TABLE}] has no key {key!r}; known: {', '.join(PARAMETERS)}, "
                f"{', '.join(SWITCHES)}"
            )
        if key == "trim" and not isinstance(value, bool):
            raise ParameterError(f"{where}: [{TABLE}] trim must be true or false, got {value!r}")
        if key in PARAMETERS and (isinstance(value, bool) or not isinstance(value, (int, float))):
            raise ParameterError(f"{where}: [{TABLE}] {key} must be a number, got {value!r}")
        values[key] = float(value) if key in PARAMETERS else value
    try:
        return Params(**values)
    except ParameterError as exc:
        raise ParameterError(f"{where}: [{TABLE}] {exc}") from None


def read_params(path: str | Path) -> Params:
    """The ``[hinsdale]`` table of the TOML file ``path`` (see :func:`params_from_table`)."""
    from hydroarm.config import read_toml

    _, doc = read_toml(path, ParameterError)
    table = doc.get(TABLE)
    if not isinstance(table, dict):
        raise ParameterError(f"{path}: no [{TABLE}] table")
    return params_from_table(table, str(path))
