"""The study's own inertias: the links of its URDF, read and fused as its dynamics saw them.

The Hinsdale study's simulation takes every body's mass and inertia from its URDF
(``urdf/blue_rov_hardware_fixedjaw.urdf`` @ 18d9b2f; its inertial facts shipped as
``data/hinsdale2023/study_inertials.urdf``), whose masses lump added mass into the rigid
bodies (errata H4: the vehicle's 25.14 kg is 14.24 kg and the mean of its three added
masses; the arm's links are heavier than ``MagicNumAlpha.jl``'s too), while its weights
come from ``MagicNumAlpha.jl`` and ``MagicNumBlueROVHardware.jl`` (gravity is zero in
its mechanism). hydroarm's published configuration keeps the rigid masses of those
files and its own added masses (per axis on the vehicle, from geometry on the links).

:func:`inertias` reads the URDF's links, each link's inertia about its own frame's
origin in its axes, with every link on a fixed joint fused into its parent (as
RigidBodyDynamics.jl moves them rigidly, and as MuJoCo's URDF import fuses them): the
wrist carries the jaw's three links. :data:`BODIES` pairs them with hydroarm's bodies
(whose frames are the URDF's link frames: tested). Units: kg, m, kg·m².
"""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from hydroarm.hinsdale import data

#: hydroarm's body (in :func:`hydroarm.hinsdale.model.build`) → the study's URDF link.
BODIES = {
    "vehicle": "vehicle_frame",
    "arm/base": "r5m_base_link",
    "arm/shoulder_link": "r5m_shoulder_link",
    "arm/upper_arm": "r5m_upper_arm_link",
    "arm/forearm": "r5m_forearm_link",
    "arm/wrist_link": "r5m_wrist_link",
}


@dataclasses.dataclass(frozen=True)
class Inertia:
    """A rigid body's inertia in a frame: mass, first moment and inertia about the origin.

    Attributes:
        mass: [kg].
        moment: (3,) mass × centre of mass [kg·m], in the frame.
        about_origin: (3, 3) inertia tensor about the frame's origin [kg·m²], its axes.
    """

    mass: float
    moment: np.ndarray
    about_origin: np.ndarray

    @classmethod
    def at_com(cls, mass: float, com: np.ndarray, about_com: np.ndarray) -> Inertia:
        """From the mass, the centre of mass (3,) and the tensor about it (3, 3)."""
        c = np.asarray(com, dtype=float)
        shift = mass * (c @ c * np.eye(3) - np.outer(c, c))
        return cls(float(mass), mass * c, np.asarray(about_com, dtype=float) + shift)

    @property
    def com(self) -> np.ndarray:
        """The centre of mass (3,) [m]."""
        return self.moment / self.mass

    @property
    def about_com(self) -> np.ndarray:
        """The tensor about the centre of mass (3, 3) [kg·m²]."""
        c = self.com
        return self.about_origin - self.mass * (c @ c * np.eye(3) - np.outer(c, c))

    def moved(self, rotation: np.ndarray, translation: np.ndarray) -> Inertia:
        """This inertia, given in a child frame, expressed in its parent frame.

        ``rotation`` (3, 3) and ``translation`` (3,): the child frame's axes and origin
        in the parent's.
        """
        if self.mass == 0.0:
            return self
        return Inertia.at_com(
            self.mass, rotation @ self.com + translation, rotation @ self.about_com @ rotation.T
        )

    def __add__(self, other: Inertia) -> Inertia:
        return Inertia(
            self.mass + other.mass,
            self.moment + other.moment,
            self.about_origin + other.about_origin,
        )

    def __sub__(self, other: Inertia) -> Inertia:
        return Inertia(
            self.mass - other.mass,
            self.moment - other.moment,
            self.about_origin - other.about_origin,
        )


def path() -> Path:
    """``data/hinsdale2023/study_inertials.urdf``."""
    return data.shipped_folder() / "study_inertials.urdf"


def _floats(text: str | None, n: int, where: str) -> np.ndarray:
    values = (text or " ".join(["0"] * n)).split()
    what = "a finite number" if n == 1 else f"{n} finite numbers"
    try:
        out = np.array([float(v) for v in values])
    except ValueError:
        raise data.DataError(f"{where}: expected {what}, got {text!r}") from None
    if out.shape != (n,) or not np.all(np.isfinite(out)):
        raise data.DataError(f"{where}: expected {what}, got {text!r}")
    return out


def _frame(origin: ET.Element | None, where: str) -> tuple[np.ndarray, np.ndarray]:
    """A URDF ``<origin>``'s rotation (fixed-axis roll, pitch, yaw) and translation."""
    if origin is None:
        return np.eye(3), np.zeros(3)
    rpy = _floats(origin.get("rpy"), 3, f"{where} rpy")
    return Rotation.from_euler("xyz", rpy).as_matrix(), _floats(
        origin.get("xyz"), 3, f"{where} xyz"
    )


def _own(link: ET.Element, where: str) -> Inertia:
    inertial = link.find("inertial")
    if inertial is None:
        return Inertia(0.0, np.zeros(3), np.zeros((3, 3)))
    mass_el, tensor_el = inertial.find("mass"), inertial.find("inertia")
    if mass_el is None or tensor_el is None:
        raise data.DataError(f"{where}: an inertial needs a mass and an inertia")
    mass = float(_floats(mass_el.get("value"), 1, f"{where} mass")[0])
    k = {n: float(_floats(tensor_el.get(n), 1, f"{where} {n}")[0])
         for n in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}  # fmt: skip
    tensor = np.array(
        [
            [k["ixx"], k["ixy"], k["ixz"]],
            [k["ixy"], k["iyy"], k["iyz"]],
            [k["ixz"], k["iyz"], k["izz"]],
        ]
    )
    rot, com = _frame(inertial.find("origin"), f"{where} inertial origin")
    return Inertia.at_com(mass, com, rot @ tensor @ rot.T)


def inertias(file: str | Path | None = None) -> dict[str, Inertia]:
    """Every non-fixed link's inertia in its own frame, its fixed children fused into it.

    Args:
        file: a URDF (default :func:`path`).

    Raises:
        DataError: the file missing or garbled (the message names it).
    """
    file = Path(file) if file is not None else path()
    if not file.is_file():
        raise data.DataError(f"{file}: no such file")
    try:
        root = ET.parse(file).getroot()
    except ET.ParseError as exc:
        raise data.DataError(f"{file}: not readable XML ({exc})") from None
    links = {el.get("name"): _own(el, f"{file}: link {el.get('name')}") for el in root.iter("link")}
    fixed: Children = {}
    fused = set()
    for j in root.iter("joint"):
        if j.get("type") != "fixed":
            continue
        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            raise data.DataError(f"{file}: joint {j.get('name')} needs a parent and a child")
        rot, pos = _frame(j.find("origin"), f"{file}: joint {j.get('name')} origin")
        fixed.setdefault(parent.get("link"), []).append((child.get("link"), rot, pos))
        fused.add(child.get("link"))

    # a link on a fixed joint is fused into its parent, except a link of BODIES: the
    # arm's base, fixed to the vehicle, is a body of its own in hydroarm
    keep = set(BODIES.values())
    return {n: _fused(n, links, fixed, keep) for n in links if n not in fused or n in keep}


#: A link's fixed children: (child, rotation (3, 3), translation (3,)) in its frame.
Children = dict[str, list[tuple[str, np.ndarray, np.ndarray]]]


def _fused(name: str, links: dict[str, Inertia], fixed: Children, keep: set[str]) -> Inertia:
    """``name``'s inertia with its fixed children fused in, except those kept apart."""
    out = links[name]
    for child, rot, pos in fixed.get(name, []):
        if child not in keep:
            out = out + _fused(child, links, fixed, keep).moved(rot, pos)
    return out


def of_body(m: mujoco.MjModel, body: int) -> Inertia:
    """Body ``body``'s own inertia in its frame (``m``'s mass, centre and principal axes)."""
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, m.body_iquat[body])
    rot = rot.reshape(3, 3)
    return Inertia.at_com(
        float(m.body_mass[body]), m.body_ipos[body], rot @ np.diag(m.body_inertia[body]) @ rot.T
    )


def is_rigid(inertia: Inertia) -> bool:
    """Whether ``inertia`` is a rigid body's.

    Positive mass; principal moments not negative, the two smaller summing to at least
    the largest.
    """
    w = np.linalg.eigvalsh(inertia.about_com)
    return inertia.mass > 0.0 and w[0] >= 0.0 and w[0] + w[1] >= w[2]


def welded(m: mujoco.MjModel, body: str) -> list[int]:
    """The bodies of ``m`` welded to ``body`` (no dofs) that :data:`BODIES` does not name."""
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body)
    return [
        c
        for c in range(m.nbody)
        if c != b and m.body_parentid[c] == b and m.body_dofnum[c] == 0
        and mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, c) not in BODIES
    ]  # fmt: skip


def own(m: mujoco.MjModel, body: str) -> Inertia:
    """Body ``body`` of ``m`` in its frame, with what is welded to it.

    The bodies welded to it that :data:`BODIES` does not name count with it (the arm's
    jaw: the URDF's wrist carries its jaw).
    """
    out = of_body(m, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body))
    for child in welded(m, body):
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, m.body_quat[child])
        out = out + of_body(m, child).moved(rot.reshape(3, 3), m.body_pos[child])
    return out
