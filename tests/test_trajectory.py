"""Fig. 3 markers, the periodic marker curve, and the analytic leg kinematics."""

import numpy as np
import pytest

from evogait.gait.cpg import GAIT_PERIOD_S
from evogait.gait.trajectory import (
    MARKER_PHASES,
    STANCE_WINDOW,
    TrajectoryParams,
    in_stance,
    initial_markers,
    leg_fk,
    leg_ik,
    nominal_foot_position,
    sample,
)
from evogait.sim.robot import A1, GO1

GEOMETRIES = [GO1.legs, A1.legs]


def workspace_grid(geometry, side):
    """Feet from a grid of joint angles that covers the knee-backward workspace."""
    a, t1, t2 = np.meshgrid(
        np.linspace(-0.8, 0.8, 7), np.linspace(-1.2, 2.5, 9), np.linspace(-2.7, -0.3, 9)
    )
    angles = np.stack([a.ravel(), t1.ravel(), t2.ravel()], axis=-1)
    return leg_fk(angles, geometry, side)


@pytest.mark.parametrize("geometry", GEOMETRIES, ids=["go1", "a1"])
@pytest.mark.parametrize("side", [1, -1], ids=["left", "right"])
def test_fk_of_ik_round_trips_over_workspace(geometry, side):
    feet = workspace_grid(geometry, side)
    angles = leg_ik(feet, geometry, side)
    assert np.all(angles[..., 2] <= 0)  # knee backward
    np.testing.assert_allclose(leg_fk(angles, geometry, side), feet, atol=1e-6)


def test_ik_accepts_per_leg_sides():
    sides = np.array([-1, 1, -1, 1])
    feet = np.stack([nominal_foot_position(GO1.legs, s, (0.1, 0.9, -1.8)) for s in sides])
    angles = leg_ik(feet, GO1.legs, sides)
    np.testing.assert_allclose(angles, np.tile([0.1, 0.9, -1.8], (4, 1)), atol=1e-9)


def test_standing_pose_puts_foot_below_thigh_joint():
    for side in (1, -1):
        foot = nominal_foot_position(GO1.legs, side, GO1.initial_motor_angles_rad)
        np.testing.assert_allclose(foot, [0.0, side * 0.1, -0.2486], atol=1e-4)


@pytest.mark.parametrize("geometry", GEOMETRIES, ids=["go1", "a1"])
def test_unreachable_targets_are_clamped_to_reachable_points(geometry):
    h = geometry.hip_length_m
    reach = geometry.thigh_length_m + geometry.shank_length_m
    targets = np.array(
        [
            [0.0, 0.0, -1.0],  # too far below
            [0.5, 0.3, 0.2],  # too far, diagonal
            [0.0, 0.0, 0.0],  # on the abduction axis (inside the hip cylinder)
            [0.05, 0.3 * h, -0.2 * h],  # inside the hip cylinder
            [0.0, h, 0.0],  # foot at the thigh joint: too close
            [np.sqrt(reach**2 + h**2), 0.0, 0.0],  # on the outer sphere, inside the cylinder
        ]
    )
    for side in (1, -1):
        angles = leg_ik(targets, geometry, side)
        assert np.all(np.isfinite(angles))
        reached = leg_fk(angles, geometry, side)
        # The reached foot is itself reachable: IK of it reproduces it.
        np.testing.assert_allclose(
            leg_fk(leg_ik(reached, geometry, side), geometry, side), reached, atol=1e-9
        )
        assert np.all(np.hypot(reached[:, 1], reached[:, 2]) >= h - 1e-9)
    # Too far: shrunk towards the abduction-axis origin onto the outer sphere (the nearest point).
    for target in targets[:2]:
        foot = leg_fk(leg_ik(target, geometry, 1), geometry, 1)
        np.testing.assert_allclose(
            foot, target * np.hypot(reach, h) / np.linalg.norm(target), atol=1e-9
        )


def test_markers_follow_fig3():
    p = TrajectoryParams()
    m = initial_markers(p)
    assert m.shape == (6, 2)
    sl, psi, delta = p.step_length_m, p.clearance_m, p.penetration_m
    np.testing.assert_allclose(m[0], [0, -delta])
    np.testing.assert_allclose(m[3], [0, psi])  # apex
    np.testing.assert_allclose(m[[1, 5], 0], [-sl, sl])
    assert MARKER_PHASES == (0.7, 0.0, 0.1, 0.2, 0.3, 0.4)


def test_stance_window():
    assert STANCE_WINDOW == (0.4, 1.0)
    np.testing.assert_array_equal(
        in_stance(np.array([0.0, 0.39, 0.4, 0.7, 0.999, 1.2])),
        [False, False, True, True, True, False],
    )


def test_curve_passes_through_markers_and_closes_without_a_jump():
    m = initial_markers()
    np.testing.assert_allclose(sample(m, np.array(MARKER_PHASES)), m, atol=1e-12)
    # the last interval (p1 at 0.7 back to p2 at 0.0) ends where the first begins
    before_wrap = sample(m, np.array([1.0 - 1e-9]))
    np.testing.assert_allclose(before_wrap, sample(m, np.array([0.0])), atol=1e-6)


def test_curve_is_c1_at_the_knots():
    rng = np.random.default_rng(0)
    m = initial_markers() + rng.normal(0, 0.02, (6, 2))
    eps = 1e-7
    for t in MARKER_PHASES:
        left = (sample(m, np.array([t])) - sample(m, np.array([t - eps]))) / eps
        right = (sample(m, np.array([t + eps])) - sample(m, np.array([t]))) / eps
        np.testing.assert_allclose(left, right, atol=1e-4 * max(1.0, np.abs(left).max()))


def test_stance_moves_foot_backwards_at_the_nominal_speed():
    """2·sl = 0.15 m of stance in 60 % of T = 0.4 s: 0.625 m/s (``TrajectoryParams``)."""
    stroke = sample(initial_markers(TrajectoryParams()), np.array([0.4, 0.99999]))
    duration_s = (STANCE_WINDOW[1] - STANCE_WINDOW[0]) * GAIT_PERIOD_S
    assert (stroke[0, 0] - stroke[1, 0]) / duration_s == pytest.approx(0.625, rel=1e-3)


def test_sample_rejects_bad_markers():
    with pytest.raises(ValueError):
        sample(np.zeros((5, 2)), np.array([0.0]))
    with pytest.raises(ValueError):
        sample(np.zeros((2, 2)), np.array([0.0]), marker_phases=(0.1, 0.1))
