"""The quadruped bodies (Table 2): a GO1-like robot written as URDF by this module, and the A1.

The GO1-like body is built from Table 2's numbers: base 10.5 kg, each leg 2 kg, hip / thigh / shank
0.1 / 0.2 / 0.2 m, 33.5 N·m torque limit, PD gains abduction 80/2, hip 120/4, knee 90/3, initial
base position [0, 0, 0.26] m, initial motor angles [0, 0.9, -1.8] rad. Table 2 gives only the leg's
total mass; its split over hip, thigh, shank and foot follows the GO1's published link masses
scaled to 2 kg, and every inertia is that of the link's collision primitive at uniform density
(see ``docs/interpretations.md``).

Joint order everywhere: legs FR, FL, RR, RL; per leg abduction, hip (thigh), knee.
"""

from __future__ import annotations

import hashlib
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pybullet_data

from evogait.store import atomic_write

LEG_NAMES: tuple[str, ...] = ("FR", "FL", "RR", "RL")
"""Leg order used by every array in the package (Unitree convention)."""

JOINTS_PER_LEG = 3
NUM_JOINTS = JOINTS_PER_LEG * len(LEG_NAMES)


@dataclass(frozen=True)
class LegGeometry:
    """Kinematic dimensions shared by the four legs; right legs mirror the lateral offsets."""

    hip_x_m: float
    """Forward offset of the front abduction axes from the base origin (rear legs: negative)."""
    hip_y_m: float
    """Lateral offset of the left abduction axes from the base origin (right legs: negative)."""
    hip_length_m: float
    """Lateral offset from the abduction axis to the hip (thigh) joint: Table 2's hip length."""
    thigh_length_m: float
    """Hip joint to knee joint."""
    shank_length_m: float
    """Knee joint to the centre of the foot sphere."""
    foot_radius_m: float
    """Radius of the spherical foot."""
    knee_min_rad: float
    """The knee's most flexed angle (its lower joint limit)."""

    def hip_position_m(self, leg: int) -> np.ndarray:
        """Position of leg ``leg``'s abduction axis in the base frame."""
        name = LEG_NAMES[leg]
        x = self.hip_x_m if name[0] == "F" else -self.hip_x_m
        return np.array([x, self.hip_y_m * side_sign(leg), 0.0])


def side_sign(leg: int) -> int:
    """+1 for a left leg, -1 for a right leg (the sign of its lateral offsets)."""
    return 1 if LEG_NAMES[leg][1] == "L" else -1


@dataclass(frozen=True)
class RobotSpec:
    """Everything the simulator and the controller need to know about one body."""

    name: str
    """Catalogue name (``go1`` or ``a1``)."""
    legs: LegGeometry
    """Leg kinematics, used by the inverse kinematics of the reference generator."""
    joint_names: tuple[str, ...]
    """The 12 actuated joints in the package's joint order."""
    foot_link_names: tuple[str, ...]
    """The four foot links in leg order; contacts of any other link are unexpected."""
    kp: tuple[float, float, float]
    """PD stiffness for abduction, hip, knee [N·m/rad] (Table 2)."""
    kd: tuple[float, float, float]
    """PD damping for abduction, hip, knee [N·m·s/rad] (Table 2)."""
    torque_limit_nm: float
    """Motor torque limit [N·m] (Table 2)."""
    initial_base_height_m: float
    """Spawn height of the base above the terrain (Table 2: 0.26 m)."""
    initial_motor_angles_rad: tuple[float, float, float]
    """Standing pose per leg: abduction, hip, knee (Table 2)."""
    total_mass_kg: float
    """Mass of the whole body, for scaling contact forces."""

    def urdf_path(self) -> Path:
        """Path of the URDF file for this body (written on first use for the GO1-like body)."""
        if self.name == "a1":
            return Path(pybullet_data.getDataPath()) / "a1" / "a1.urdf"
        return write_go1_urdf(self)

    @property
    def kp_per_joint(self) -> np.ndarray:
        """The 12 PD stiffnesses in joint order."""
        return np.tile(np.asarray(self.kp, dtype=float), len(LEG_NAMES))

    @property
    def kd_per_joint(self) -> np.ndarray:
        """The 12 PD dampings in joint order."""
        return np.tile(np.asarray(self.kd, dtype=float), len(LEG_NAMES))

    @property
    def standing_pose_rad(self) -> np.ndarray:
        """The 12 initial motor angles in joint order."""
        return np.tile(np.asarray(self.initial_motor_angles_rad, dtype=float), len(LEG_NAMES))


# GO1 link masses (hip 0.68, thigh 1.01, calf 0.19, foot 0.06 kg) rescaled to Table 2's 2 kg leg.
GO1_LINK_MASSES_KG = {"hip": 0.70, "thigh": 1.00, "calf": 0.25, "foot": 0.05}
GO1_TRUNK_SIZE_M = (0.3762, 0.0935, 0.114)
GO1_JOINT_LIMITS_RAD = {
    "abduction": (-0.863, 0.863),
    "hip": (-0.686, 4.501),
    "knee": (-2.818, -0.888),
}
GO1_JOINT_VELOCITY_LIMIT_RAD_S = 30.0

TABLE2_COMMON: dict[str, Any] = dict(
    kp=(80.0, 120.0, 90.0),
    kd=(2.0, 4.0, 3.0),
    torque_limit_nm=33.5,
    initial_base_height_m=0.26,
    initial_motor_angles_rad=(0.0, 0.9, -1.8),
)

GO1 = RobotSpec(
    name="go1",
    legs=LegGeometry(
        hip_x_m=0.1881,
        hip_y_m=0.04675,
        hip_length_m=0.1,
        thigh_length_m=0.2,
        shank_length_m=0.2,
        foot_radius_m=0.02,
        knee_min_rad=GO1_JOINT_LIMITS_RAD["knee"][0],
    ),
    joint_names=tuple(
        f"{leg}_{j}_joint" for leg in LEG_NAMES for j in ("abduction", "hip", "knee")
    ),
    foot_link_names=tuple(f"{leg}_foot" for leg in LEG_NAMES),
    total_mass_kg=10.5 + 4 * sum(GO1_LINK_MASSES_KG.values()),
    **TABLE2_COMMON,
)

A1 = RobotSpec(
    name="a1",
    legs=LegGeometry(
        hip_x_m=0.183,
        hip_y_m=0.047,
        hip_length_m=0.08505,
        thigh_length_m=0.2,
        shank_length_m=0.2,
        foot_radius_m=0.02,
        knee_min_rad=-2.6965,  # the lower limit of the A1's knee in pybullet_data's URDF
    ),
    joint_names=tuple(f"{leg}_{j}_joint" for leg in LEG_NAMES for j in ("hip", "upper", "lower")),
    foot_link_names=tuple(f"{leg}_toe" for leg in LEG_NAMES),
    total_mass_kg=float("nan"),  # the URDF's own masses are used; the environment reads them
    **TABLE2_COMMON,
)

ROBOTS: dict[str, RobotSpec] = {"go1": GO1, "a1": A1}
"""The catalogue of bodies: the Table 2 GO1-like robot and the A1 as a second body size."""


def get_robot(name: str) -> RobotSpec:
    """The catalogue entry ``name``; an unknown name is an error listing the catalogue."""
    try:
        return ROBOTS[name]
    except KeyError:
        raise ValueError(f"unknown robot {name!r}; choose one of {sorted(ROBOTS)}") from None


def _box_inertia(mass: float, sx: float, sy: float, sz: float) -> tuple[float, float, float]:
    return (
        mass * (sy**2 + sz**2) / 12,
        mass * (sx**2 + sz**2) / 12,
        mass * (sx**2 + sy**2) / 12,
    )


def _link(name: str, mass: float, com: tuple, size: tuple | None, radius: float | None) -> str:
    """A URDF link whose collision, visual and inertia come from one primitive at ``com``."""
    if radius is not None:
        inertia = (0.4 * mass * radius**2,) * 3
        geometry = f'<sphere radius="{radius}"/>'
    else:
        assert size is not None, "a link is a sphere or a box"
        inertia = _box_inertia(mass, *size)
        geometry = f'<box size="{size[0]} {size[1]} {size[2]}"/>'
    origin = f'<origin xyz="{com[0]} {com[1]} {com[2]}" rpy="0 0 0"/>'
    ixx, iyy, izz = inertia
    return f"""
  <link name="{name}">
    <inertial>{origin}<mass value="{mass}"/>
      <inertia ixx="{ixx:.8g}" ixy="0" ixz="0" iyy="{iyy:.8g}" iyz="0" izz="{izz:.8g}"/>
    </inertial>
    <visual>{origin}<geometry>{geometry}</geometry></visual>
    <collision>{origin}<geometry>{geometry}</geometry></collision>
  </link>"""


def _joint(name: str, parent: str, child: str, xyz: tuple, axis: str, limits: tuple | None) -> str:
    kind = "fixed" if limits is None else "revolute"
    limit = (
        ""
        if limits is None
        else f'<limit lower="{limits[0]}" upper="{limits[1]}" effort="33.5" '
        f'velocity="{GO1_JOINT_VELOCITY_LIMIT_RAD_S}"/>'
    )
    return f"""
  <joint name="{name}" type="{kind}">
    <parent link="{parent}"/><child link="{child}"/>
    <origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="0 0 0"/>
    <axis xyz="{axis}"/>{limit}
  </joint>"""


def go1_urdf_text(spec: RobotSpec = GO1) -> str:
    """The GO1-like body of Table 2 as URDF text."""
    g = spec.legs
    m = GO1_LINK_MASSES_KG
    trunk_mass = spec.total_mass_kg - 4 * sum(m.values())
    parts = ['<?xml version="1.0"?>', '<robot name="evogait_go1">']
    parts.append(_link("trunk", trunk_mass, (0, 0, 0), GO1_TRUNK_SIZE_M, None))
    for leg, name in enumerate(LEG_NAMES):
        side = side_sign(leg)
        hip_xyz = tuple(g.hip_position_m(leg))
        lim = GO1_JOINT_LIMITS_RAD
        parts += [
            _joint(
                f"{name}_abduction_joint",
                "trunk",
                f"{name}_hip",
                hip_xyz,
                "1 0 0",
                lim["abduction"],
            ),
            _link(
                f"{name}_hip",
                m["hip"],
                (0, side * g.hip_length_m / 2, 0),
                (0.08, g.hip_length_m, 0.08),
                None,
            ),
            _joint(
                f"{name}_hip_joint",
                f"{name}_hip",
                f"{name}_thigh",
                (0, side * g.hip_length_m, 0),
                "0 1 0",
                lim["hip"],
            ),
            _link(
                f"{name}_thigh",
                m["thigh"],
                (0, 0, -g.thigh_length_m / 2),
                (0.04, 0.03, g.thigh_length_m),
                None,
            ),
            _joint(
                f"{name}_knee_joint",
                f"{name}_thigh",
                f"{name}_calf",
                (0, 0, -g.thigh_length_m),
                "0 1 0",
                lim["knee"],
            ),
            _link(
                f"{name}_calf",
                m["calf"],
                (0, 0, -g.shank_length_m / 2),
                (0.02, 0.02, g.shank_length_m - 2 * g.foot_radius_m),
                None,
            ),
            _joint(
                f"{name}_foot_fixed",
                f"{name}_calf",
                f"{name}_foot",
                (0, 0, -g.shank_length_m),
                "0 0 1",
                None,
            ),
            _link(f"{name}_foot", m["foot"], (0, 0, 0), None, g.foot_radius_m),
        ]
    parts.append("</robot>\n")
    return "\n".join(parts)


def write_go1_urdf(spec: RobotSpec = GO1) -> Path:
    """Write the GO1-like URDF once per content into the temp folder (atomically) and return it."""
    text = go1_urdf_text(spec)
    digest = hashlib.sha256(text.encode()).hexdigest()[:12]
    path = Path(tempfile.gettempdir()) / f"evogait_go1_{digest}.urdf"
    if not path.exists():
        atomic_write(path, lambda tmp: tmp.write_text(text))
    return path
