"""Reference Action Generator (Algorithm 1): joint targets, stance schedule, parameters."""

import numpy as np
import pytest

from evogait.gait.cpg import GAIT_PERIOD_S
from evogait.gait.reference import NUM_MARKER_PARAMETERS, ReferenceConfig, ReferenceGenerator
from evogait.gait.trajectory import initial_markers
from evogait.sim.robot import A1, GO1, GO1_JOINT_LIMITS_RAD

PERIOD_S = GAIT_PERIOD_S


@pytest.fixture(scope="module")
def go1_reference():
    return ReferenceGenerator.for_robot(GO1)


def test_diagonal_legs_move_together_and_the_pairs_half_a_period_apart(go1_reference):
    """A trot: FR and RL share a phase, FL and RR lag them by T/2 (hip and knee; abduction is
    mirrored across the sides)."""
    t = np.linspace(0, PERIOD_S, 40)
    now = go1_reference.joint_targets_at(t).reshape(40, 4, 3)
    later = go1_reference.joint_targets_at(t + PERIOD_S / 2).reshape(40, 4, 3)
    np.testing.assert_allclose(now[:, 0, 1:], now[:, 3, 1:], atol=1e-9)  # FR with RL
    np.testing.assert_allclose(now[:, 0, 1:], later[:, 1, 1:], atol=1e-9)  # FL = FR, T/2 later
    np.testing.assert_allclose(now[:, 0, 1:], later[:, 2, 1:], atol=1e-9)  # RR = FR, T/2 later
    assert np.ptp(now[:, 0, 2]) > 0.3  # the knee swings
    assert go1_reference.foot_offsets_at(t).shape == (40, 4, 2)


def test_zero_offsets_stay_within_joint_limits(go1_reference):
    q = go1_reference.joint_targets_at(np.linspace(0, PERIOD_S, 201)).reshape(-1, 4, 3)
    for j, name in enumerate(("abduction", "hip", "knee")):
        low, high = GO1_JOINT_LIMITS_RAD[name]
        assert np.all((q[..., j] > low) & (q[..., j] < high)), name


def test_stance_schedule_is_a_trot():
    ref = ReferenceGenerator.for_robot(GO1)
    ref.reset()
    schedule = []
    steps = round(2 * PERIOD_S / 0.02)  # two whole periods
    for _ in range(steps):
        ref.advance(0.02)
        schedule.append(ref.stance())
    s = np.array(schedule)
    assert s.shape == (steps, 4) and s.dtype == bool
    np.testing.assert_array_equal(s[:, 0], s[:, 3])  # FR with RL
    np.testing.assert_array_equal(s[:, 1], s[:, 2])  # FL with RR
    assert np.mean(s[:, 0] != s[:, 1]) > 0.6  # the pairs differ most of the time
    assert np.mean(s[:, 0]) == pytest.approx(0.6, abs=0.05)  # stance is 60 % of the cycle


def test_advance_one_period_returns_to_start():
    ref = ReferenceGenerator.for_robot(A1, ReferenceConfig(startup_s=0.0))
    ref.reset()
    start = ref.joint_targets()
    assert start.shape == (12,)
    np.testing.assert_allclose(start, ref.joint_targets_at(0.0), atol=1e-9)
    for _ in range(round(PERIOD_S / 0.02)):
        ref.advance(0.02)
    np.testing.assert_allclose(ref.joint_targets(), start, atol=1e-5)


def test_startup_blends_from_the_standing_pose():
    ref = ReferenceGenerator.for_robot(GO1)
    ref.reset()
    np.testing.assert_allclose(ref.joint_targets(), GO1.standing_pose_rad, atol=1e-9)
    steps = round(ref.startup_s / 0.02)
    for _ in range(steps):
        ref.advance(0.02)
    np.testing.assert_allclose(ref.joint_targets(), ref.joint_targets_at(steps * 0.02), atol=1e-5)


def test_reset_restarts_the_cycle(go1_reference):
    go1_reference.reset()
    start = go1_reference.joint_targets()
    go1_reference.advance(0.13)
    assert not np.allclose(go1_reference.joint_targets(), start)
    go1_reference.reset()
    np.testing.assert_array_equal(go1_reference.joint_targets(), start)


def test_with_parameters_changes_targets(go1_reference):
    assert go1_reference.parameter_vector.shape == (NUM_MARKER_PARAMETERS,) == (12,)
    np.testing.assert_array_equal(go1_reference.parameter_vector, 0.0)
    v = np.random.default_rng(0).normal(0, 0.02, 12)
    other = go1_reference.with_parameters(v)
    np.testing.assert_array_equal(other.parameter_vector, v)
    np.testing.assert_allclose(other.markers(), initial_markers() + v.reshape(6, 2))
    t = np.linspace(0, PERIOD_S, 20)
    assert np.abs(other.joint_targets_at(t) - go1_reference.joint_targets_at(t)).max() > 0.01
    np.testing.assert_array_equal(go1_reference.parameter_vector, 0.0)  # original untouched


def test_feet_follow_the_markers(go1_reference):
    # FR at time 0 is at phase 0, i.e. marker p2.
    np.testing.assert_allclose(
        go1_reference.foot_offsets_at(0.0)[0], go1_reference.markers()[1], atol=0.005
    )


def test_the_swing_is_psi_above_the_standing_foot_and_more_above_the_stance(go1_reference):
    shape = go1_reference.trajectory
    apex, lift = go1_reference.swing_heights_m()
    assert apex == pytest.approx(shape.clearance_m, abs=0.003)  # the RBFN's fit of φ0
    z = go1_reference.foot_offsets_at(np.linspace(0, PERIOD_S, 400))[:, 2, 1]  # any leg
    assert lift == pytest.approx(z.max() - z.min(), abs=0.002)
    assert lift >= shape.clearance_m + shape.penetration_m  # stance dips to −δ or below
    lower = np.zeros(12)
    lower[7] = -0.04  # p4, the apex marker, 4 cm down
    lowered = go1_reference.with_parameters(lower).swing_heights_m()
    np.testing.assert_allclose(lowered, (apex - 0.04, lift - 0.04), atol=0.005)


def test_bad_parameter_vector_rejected(go1_reference):
    with pytest.raises(ValueError):
        go1_reference.with_parameters(np.zeros(11))
    with pytest.raises(ValueError):
        go1_reference.with_parameters(np.full(12, np.nan))


def test_reference_config_read_back_names_a_bad_key_and_the_fields():
    config = ReferenceConfig(period_s=0.4)
    assert ReferenceConfig.from_dict(config.to_dict()) == config
    with pytest.raises(ValueError, match=r"malformed ReferenceConfig: unknown keys \['period'\]"):
        ReferenceConfig.from_dict({"period": 0.4})
    with pytest.raises(ValueError, match=r"malformed TrajectoryParams: unknown keys \['psi'\].*"):
        ReferenceConfig.from_dict({"trajectory": {"psi": 0.1}})
