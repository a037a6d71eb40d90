"""The initial foot trajectory φ0 of Fig. 3, its markers, and the leg kinematics that turn a foot
position into joint angles.

φ0 is given by k = 6 markers, (x, z) offsets from the nominal (standing) foot position, each at a
fixed phase fraction of the gait cycle (Algorithm 1, line 3: "sample k points from φ"). The
marker layout, clearance ψ, step length sl and virtual ground penetration δ follow the
predecessor (ETG-RL); its times, given for T = 0.5 s, become phase fractions here. Between the
markers the trajectory is a periodic C1 cubic Hermite curve. The leg swings during phase
fraction [0, 0.4) and is in stance during [0.4, 1).

Kinematics (matching the URDF of ``sim.robot``): in the frame at a leg's abduction axis, with
abduction a, hip t1, knee t2 and side sign s, the foot centre is p = R_x(a)·(x', s·h, z') with
x' = −l1·sin t1 − l2·sin(t1 + t2) and z' = −l1·cos t1 − l2·cos(t1 + t2). The inverse kinematics
takes the knee-backward branch (t2 ≤ 0) and the foot-below-the-hip branch (z' ≤ 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from evogait.sim.robot import LegGeometry, RobotSpec

MARKER_NAMES: tuple[str, ...] = ("p1", "p2", "p3", "p4", "p5", "p6")
"""The markers of Fig. 3 in the order of the genome (2 numbers each: Δx, Δz)."""

MARKER_PHASES: tuple[float, ...] = (0.7, 0.0, 0.1, 0.2, 0.3, 0.4)
"""Phase fraction of each marker: the predecessor's times (0.35, 0, 0.05 ... 0.2 s) over T."""

STANCE_WINDOW: tuple[float, float] = (0.4, 1.0)
"""Phase fractions [start, end) during which the reference foot is on the ground."""


@dataclass(frozen=True)
class TrajectoryParams:
    """Shape of φ0 (Fig. 3).

    The step length is chosen for the desired speed: stance lasts 60 % of T = 0.4 s, i.e. 0.24 s,
    and moves the foot from +sl to −sl, 2·sl = 0.15 m: a nominal 0.625 m/s, which the PD lag of
    the Table 2 gains turns into 0.39 m/s of open-loop walking, near V_d = 0.5 m/s. The clearance
    is the stairs' riser, 0.15 m: the predecessor's ψ/h = 1.25 would ask 0.19 m, beyond the
    0.184 m a GO1 foot can rise at the knee limit (``max_foot_lift_m``); open loop on flat
    ground, ψ from 0.06 to 0.18 m all walk 10 s without a fall or a body contact.
    """

    step_length_m: float = 0.075
    """sl: half the stance stroke; the swing apexes reach ±1.5·sl."""
    clearance_m: float = 0.15
    """ψ: height of the swing apex above the nominal foot."""
    penetration_m: float = 0.01
    """δ: virtual ground penetration at mid-stance, so the PD loop presses the foot down."""


def initial_markers(params: TrajectoryParams | None = None) -> np.ndarray:
    """The k = 6 markers P_I of φ0 (Fig. 3) as (x, z) offsets [m], shape (6, 2), order p1..p6."""
    p = params if params is not None else TrajectoryParams()
    sl, psi, delta = p.step_length_m, p.clearance_m, p.penetration_m
    return np.array(
        [
            [0.0, -delta],  # p1, mid-stance
            [-sl, -delta / 2],  # p2, lift-off
            [-1.5 * sl, 0.6 * psi],  # p3
            [0.0, psi],  # p4, swing apex
            [1.5 * sl, 0.6 * psi],  # p5
            [sl, -delta / 2],  # p6, touch-down
        ]
    )


def in_stance(phase_fraction: float | np.ndarray) -> np.ndarray:
    """Whether phase fraction(s) fall in the stance window (the C_d schedule of reward R_c)."""
    f = np.mod(np.asarray(phase_fraction, dtype=float), 1.0)
    return (f >= STANCE_WINDOW[0]) & (f < STANCE_WINDOW[1])


def sample(
    markers: np.ndarray,
    phases: np.ndarray,
    marker_phases: tuple[float, ...] | np.ndarray = MARKER_PHASES,
) -> np.ndarray:
    """The periodic C1 curve through ``markers`` (k, 2) at ``marker_phases``, at ``phases`` (n,).

    Cubic Hermite interpolation over the non-uniform periodic knots; the tangent at a marker is
    the mean of the secant slopes of its two neighbouring intervals. Phases are fractions of
    the period (taken modulo 1). Returns (n, 2).
    """
    pts = np.asarray(markers, dtype=float)
    knots = np.asarray(marker_phases, dtype=float)
    k = len(knots)
    if pts.shape != (k, 2):
        raise ValueError(f"markers must have shape ({k}, 2), got {pts.shape}")
    if np.any((knots < 0) | (knots >= 1)) or len(np.unique(knots)) != k:
        raise ValueError(f"marker phases must be distinct fractions in [0, 1), got {knots}")
    order = np.argsort(knots)
    t, p = knots[order], pts[order]
    # Periodic extension: one knot before the first and one after the last.
    t_ext = np.concatenate([[t[-1] - 1.0], t, [t[0] + 1.0]])
    p_ext = np.concatenate([p[-1:], p, p[:1]])
    secants = np.diff(p_ext, axis=0) / np.diff(t_ext)[:, None]  # k + 1 intervals
    tangents = 0.5 * (secants[:-1] + secants[1:])  # at the k markers
    m_ext = np.concatenate([tangents[-1:], tangents, tangents[:1]])

    u = np.mod(np.asarray(phases, dtype=float), 1.0)
    i = np.clip(np.searchsorted(t_ext, u, side="right") - 1, 0, k)
    h = (t_ext[i + 1] - t_ext[i])[:, None]
    s = (u - t_ext[i])[:, None] / h
    s2, s3 = s * s, s * s * s
    return (
        (2 * s3 - 3 * s2 + 1) * p_ext[i]
        + (s3 - 2 * s2 + s) * h * m_ext[i]
        + (-2 * s3 + 3 * s2) * p_ext[i + 1]
        + (s3 - s2) * h * m_ext[i + 1]
    )


def leg_fk(angles: np.ndarray, geometry: LegGeometry, side: int | np.ndarray) -> np.ndarray:
    """Foot centre (..., 3) in the abduction-axis frame from joint angles (..., 3)."""
    q = np.asarray(angles, dtype=float)
    a, t1, t2 = q[..., 0], q[..., 1], q[..., 2]
    l1, l2 = geometry.thigh_length_m, geometry.shank_length_m
    x = -l1 * np.sin(t1) - l2 * np.sin(t1 + t2)
    z = -l1 * np.cos(t1) - l2 * np.cos(t1 + t2)
    y = np.asarray(side, dtype=float) * geometry.hip_length_m
    ca, sa = np.cos(a), np.sin(a)
    return np.stack(np.broadcast_arrays(x, ca * y - sa * z, sa * y + ca * z), axis=-1)


def leg_ik(foot_xyz: np.ndarray, geometry: LegGeometry, side: int | np.ndarray) -> np.ndarray:
    """Joint angles (..., 3): abduction, hip, knee putting the foot centre at ``foot_xyz`` (..., 3).

    Targets outside the workspace are moved to the nearest reachable point first: in the plane of
    (x, ρ) with ρ the distance from the abduction axis, the workspace is ρ ≥ h (outside the
    hip-length cylinder) and |l1 − l2| ≤ √(x² + ρ² − h²) ≤ l1 + l2. Never returns NaN.
    """
    p = np.asarray(foot_xyz, dtype=float)
    s = np.asarray(side, dtype=float)
    h, l1, l2 = geometry.hip_length_m, geometry.thigh_length_m, geometry.shank_length_m
    x, py, pz = p[..., 0], p[..., 1], p[..., 2]

    rho_raw = np.hypot(py, pz)
    # Direction of the foot around the abduction axis; on the axis itself, take a = 0's.
    beta = np.where(rho_raw > 0, np.arctan2(pz, py), np.arctan2(0.0, s))
    rho = np.maximum(rho_raw, h)
    r = np.hypot(x, rho)
    r_in, r_out = np.hypot(abs(l1 - l2), h), np.hypot(l1 + l2, h)
    scale = np.clip(r, r_in, r_out) / np.maximum(r, 1e-12)
    x, rho = x * scale, rho * scale
    # Shrinking onto the outer sphere can cross into the cylinder: the nearest point is its rim.
    inside = rho < h
    x = np.where(inside, np.copysign(np.sqrt(max(r_out**2 - h**2, 0.0)), x), x)
    rho = np.where(inside, h, rho)

    z = -np.sqrt(np.maximum(rho**2 - h**2, 0.0))
    abduction = _wrap(beta - np.arctan2(z, s * h))
    cos_knee = np.clip((x * x + z * z - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1.0, 1.0)
    knee = -np.arccos(cos_knee)
    hip = _wrap(np.arctan2(-x, -z) - np.arctan2(l2 * np.sin(knee), l1 + l2 * np.cos(knee)))
    return np.stack(np.broadcast_arrays(abduction, hip, knee), axis=-1)


def nominal_foot_position(
    geometry: LegGeometry, side: int, standing_angles: tuple[float, float, float]
) -> np.ndarray:
    """The foot centre (3,) in the abduction-axis frame at the standing pose: φ0's origin."""
    return leg_fk(np.asarray(standing_angles, dtype=float), geometry, side)


def max_foot_lift_m(spec: RobotSpec) -> float:
    """How far a foot can rise straight above its standing position, the body at standing
    height: the hip-to-foot distance of the standing pose minus that with the knee at its limit
    (GO1: 0.249 − 0.064 = 0.185 m)."""
    g = spec.legs
    _, hip, knee = spec.initial_motor_angles_rad
    standing = -leg_fk(np.array([0.0, hip, knee]), g, 1)[2]
    folded = math.sqrt(
        g.thigh_length_m**2
        + g.shank_length_m**2
        + 2 * g.thigh_length_m * g.shank_length_m * math.cos(g.knee_min_rad)
    )
    return float(standing - folded)


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped to [−π, π)."""
    return np.mod(angle + np.pi, 2 * np.pi) - np.pi
