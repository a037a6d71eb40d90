"""§4.6: what a simulation is measured by, from its traces: the power of Eq. (12), the wide
stability margin (WSM), the average speed and the terrain features passed, and how the feet met
a stair's first riser.

Centre of gravity: ``study.evaluation.rollout`` records the whole body's centre of mass
(``com_position_m``); traces without it (hand-made ones) fall back to the base position, which is
the trunk's centre of mass.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from evogait.sim.robot import JOINTS_PER_LEG, LEG_NAMES, NUM_JOINTS, get_robot
from evogait.sim.terrain import Terrain

DIAGONALS: tuple[tuple[int, int], tuple[int, int]] = (
    (LEG_NAMES.index("FR"), LEG_NAMES.index("RL")),
    (LEG_NAMES.index("FL"), LEG_NAMES.index("RR")),
)
"""The support polygon's two diagonals, FR–RL and FL–RR, as leg indices."""


# -- §4.6's measures ---------------------------------------------------------------------------
def power_w(torques_nm: np.ndarray, joint_velocities_rad_s: np.ndarray) -> np.ndarray:
    """Eq. (12): p_w = Σ_legs Σ_joints |τ_ij·q̇_ij| [W], over the trailing joint axes.

    Both arrays have shape (..., 12) (joint order) or (..., 4, 3) (leg, joint); the result has
    the leading shape (a scalar for one instant, (n,) for a time series).
    """
    tau = np.asarray(torques_nm, dtype=float)
    dq = np.asarray(joint_velocities_rad_s, dtype=float)
    if tau.shape != dq.shape:
        raise ValueError(f"torques {tau.shape} and joint velocities {dq.shape} differ in shape")
    if tau.shape[-2:] == (len(LEG_NAMES), JOINTS_PER_LEG):
        axes: int | tuple[int, int] = (-2, -1)
    elif tau.ndim >= 1 and tau.shape[-1] == NUM_JOINTS:
        axes = -1
    else:
        raise ValueError(
            f"power needs (..., {NUM_JOINTS}) or (..., {len(LEG_NAMES)}, {JOINTS_PER_LEG}) "
            f"arrays, got {tau.shape}"
        )
    return np.sum(np.abs(tau * dq), axis=axes)


def _diagonal_intersection(feet: np.ndarray) -> np.ndarray:
    """Where the lines FR–RL and FL–RR cross; the mean of the feet when they are parallel."""
    (a, c), (b, d) = DIAGONALS
    p, r = feet[a], feet[c] - feet[a]
    q, s = feet[b], feet[d] - feet[b]
    cross = r[0] * s[1] - r[1] * s[0]
    if abs(cross) <= 1e-9 * max(float(np.linalg.norm(r) * np.linalg.norm(s)), 1e-12):
        return feet.mean(axis=0)
    qp = q - p
    return p + (qp[0] * s[1] - qp[1] * s[0]) / cross * r


def wide_stability_margin_m(com_xy: np.ndarray, foot_xy: np.ndarray, contacts: np.ndarray) -> float:
    """§4.6's wide stability margin d [m]: the horizontal distance from the projection of the
    centre of gravity ``com_xy`` (2,) to the centre of the support polygon of the feet
    ``foot_xy`` (4, 2) (world x, y; legs FR, FL, RR, RL) that are down (``contacts`` (4,) > 0.5).
    Smaller is more stable.

    The paper defines d for a support polygon with two diagonals, i.e. four feet down. With fewer
    feet this reproduction uses:
    - 4 feet: the intersection of the diagonals FR–RL and FL–RR (taken as lines, so a non-convex
      quadrilateral has one too); parallel or zero-length diagonals: the mean of the four feet;
    - 3 feet: the centroid of the support triangle;
    - 2 feet (a trot's diagonal pair, or any other pair): the closest point of the segment
      between them, so d is the distance to the support line, 0 on it;
    - 1 or 0 feet (no support polygon), or a non-finite input: NaN.
    Degenerate polygons never raise.
    """
    com = np.asarray(com_xy, dtype=float).reshape(2)
    feet = np.asarray(foot_xy, dtype=float).reshape(len(LEG_NAMES), 2)
    down = np.asarray(contacts, dtype=float).reshape(len(LEG_NAMES)) > 0.5
    n = int(down.sum())
    if n < 2 or not (np.all(np.isfinite(com)) and np.all(np.isfinite(feet[down]))):
        return math.nan
    if n == 4:
        centre = _diagonal_intersection(feet)
    elif n == 3:
        centre = feet[down].mean(axis=0)
    else:
        a, b = feet[down]
        ab = b - a
        length2 = float(ab @ ab)
        t = 0.0 if length2 == 0.0 else float(np.clip((com - a) @ ab / length2, 0.0, 1.0))
        centre = a + t * ab
    return float(np.linalg.norm(com - centre))


def centre_of_mass_m(trace: Mapping[str, np.ndarray]) -> np.ndarray:
    """(n, 3) the body's centre of mass per step: ``com_position_m``, else the base position."""
    return np.asarray(trace.get("com_position_m", trace["base_position_m"]), dtype=float)


def wsm_trace_m(trace: Mapping[str, np.ndarray]) -> np.ndarray:
    """(n,) the WSM of every step of a trace (NaN where fewer than two feet are down)."""
    com = centre_of_mass_m(trace)
    feet = np.asarray(trace["foot_positions_m"], dtype=float)
    contacts = np.asarray(trace["contacts"], dtype=float)
    return np.array(
        [
            wide_stability_margin_m(c[:2], f[:, :2], k)
            for c, f, k in zip(com, feet, contacts, strict=True)
        ]
    )


def average_forward_speed(trace: Mapping[str, np.ndarray]) -> float:
    """Distance travelled along +x divided by the time taken [m/s]."""
    distance = trace["base_position_m"][-1, 0] - trace["start_position_m"][0]
    return float(distance / trace["time_s"][-1])


FEATURE_COUNTS = {
    "steps_climbed": "step_up",
    "steps_descended": "step_down",
    "slopes_climbed": "slope_up",
    "slopes_descended": "slope_down",
}
"""Walking-test counts of terrain features passed, by the feature kind they count."""


def features_passed(terrain: Terrain, trace: Mapping[str, np.ndarray]) -> dict[str, int]:
    """How many risers and slopes of each kind the whole robot got past: those that end behind
    its rearmost foot at the end of the episode (a robot that fell keeps what it passed)."""
    rearmost_x = float(np.min(np.asarray(trace["foot_positions_m"])[-1, :, 0]))
    passed = [f.kind for f in terrain.features() if f.x_end_m < rearmost_x]
    return {name: passed.count(kind) for name, kind in FEATURE_COUNTS.items()}


APPROACH_M = 0.25
"""How far before a riser a foot's lift counts as its approach to it (half a tread)."""


def first_riser_x_m(terrain: Terrain) -> float | None:
    """Where the terrain's first riser up stands along x; None if it has none."""
    return next((f.x_start_m for f in terrain.features() if f.kind == "step_up"), None)


def first_riser_reach(
    terrain: Terrain, trace: Mapping[str, np.ndarray], robot: str = "go1"
) -> dict[str, Any] | None:
    """How the robot met the terrain's first riser up, or None on a terrain without one: the
    riser's x and rise, how far the base got, and per leg (``FR_…``, ``FL_…``, …) how far its
    foot got, the highest its sole rose above the ground under it while within ``APPROACH_M``
    before the riser (NaN if it never came that close), and whether it reached over the riser
    (the whole foot beyond its face). What stops a climb shows here: feet that never lift as
    high as the riser, or front feet over it and hind feet not."""
    riser_x = first_riser_x_m(terrain)
    if riser_x is None:
        return None
    radius = get_robot(robot).legs.foot_radius_m
    feet = np.asarray(trace["foot_positions_m"], dtype=float)
    below, above = terrain.height_m([riser_x - 1e-6, riser_x + 1e-6])
    reach: dict[str, Any] = {
        "riser_x_m": riser_x,
        "rise_m": float(above - below),
        "base_furthest_x_m": float(np.max(np.asarray(trace["base_position_m"])[:, 0])),
    }
    for leg, name in enumerate(LEG_NAMES):
        x, z = feet[:, leg, 0], feet[:, leg, 2]
        near = (x >= riser_x - APPROACH_M) & (x < riser_x)
        lift = z[near] - radius - terrain.height_m(x[near])
        reach[f"{name}_furthest_x_m"] = float(x.max())
        reach[f"{name}_highest_lift_m"] = float(lift.max()) if near.any() else math.nan
        reach[f"{name}_reached_over"] = bool(x.max() > riser_x + radius)
    return reach


def walking_measures(
    trace: Mapping[str, np.ndarray], terrain: Terrain | None = None
) -> dict[str, Any]:
    """§4.6's numbers of one trace: duration, distance along +x, average speed, mean power
    (Eq. (12), per-step values), mean WSM over the steps where it is defined, whether it fell and
    why, and, given its ``terrain``, the features it passed (``features_passed``)."""
    wsm = np.asarray(trace["wsm_m"]) if "wsm_m" in trace else wsm_trace_m(trace)
    defined = np.isfinite(wsm)
    reason = str(trace["termination_reason"])
    return {
        "duration_s": float(trace["time_s"][-1]),
        "distance_m": float(trace["base_position_m"][-1, 0] - trace["start_position_m"][0]),
        "average_speed_m_s": average_forward_speed(trace),
        "mean_power_w": float(np.mean(trace["power_w"])),
        "mean_wsm_m": float(np.mean(wsm[defined])) if defined.any() else math.nan,
        "wsm_defined_fraction": float(np.mean(defined)),
        "fell": reason not in ("timeout", ""),
        "termination_reason": reason,
        **({} if terrain is None else features_passed(terrain, trace)),
    }


def _rotation_from_rpy(rpy: np.ndarray) -> np.ndarray:
    """(n, 3, 3) base → world rotations from PyBullet's (roll, pitch, yaw): Rz·Ry·Rx."""
    roll, pitch, yaw = (np.asarray(rpy, dtype=float)[:, i] for i in range(3))
    cr, sr, cp, sp, cy, sy = (f(a) for a in (roll, pitch, yaw) for f in (np.cos, np.sin))
    return np.stack(
        [
            np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], axis=-1),
            np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], axis=-1),
            np.stack([-sp, cp * sr, cp * cr], axis=-1),
        ],
        axis=-2,
    )


def foot_positions_in_hip_frames(trace: Mapping[str, np.ndarray], robot: str = "go1") -> np.ndarray:
    """(n, 4, 3) each foot relative to its leg's abduction axis, in the base frame (the frame of
    the reference's foot offsets, Fig. 6(e)): x forward, z up."""
    rotation = _rotation_from_rpy(trace["roll_pitch_yaw_rad"])
    feet = np.asarray(trace["foot_positions_m"], dtype=float)
    base = np.asarray(trace["base_position_m"], dtype=float)
    in_base = np.einsum("nji,nkj->nki", rotation, feet - base[:, None, :])
    legs = get_robot(robot).legs
    hips = np.stack([legs.hip_position_m(leg) for leg in range(len(LEG_NAMES))])
    return in_base - hips
