"""Table 1: each term on hand-made states with known answers, and the weights' bookkeeping."""

import math
from dataclasses import fields

import numpy as np
import pytest

from evogait.sim import rewards as R


def test_every_weight_has_a_term_and_every_term_a_weight():
    names = {f.name for f in fields(R.RewardWeights)}
    assert names == set(R.REWARD_TERMS)
    assert list(R.RewardWeights().as_dict().values()) == [1.5, 0.07, 0.6, 0.3, 0.1, 0.1]
    assert list(R.RewardWeights().as_dict()) == list(R.REWARD_TERMS)
    for name, fn in R.REWARD_TERMS.items():
        assert fn.__name__ == f"reward_{name}"


def test_curriculum_factor():
    assert R.curriculum_factor(0.5, 0.5) == 1.0
    assert R.curriculum_factor(0.9, 0.5) == 1.0  # faster than desired: no reduction
    assert R.curriculum_factor(0.0, 0.5) == pytest.approx(1 - math.tanh(4.5 * 0.25))


def test_velocity_is_capped_at_desired():
    assert R.reward_velocity(0.3, 0.5) == 0.3
    assert R.reward_velocity(0.8, 0.5) == 0.5
    assert R.reward_velocity(-0.2, 0.5) == -0.2


def test_energy_is_work_over_the_step():
    tau = np.array([[10.0, -5.0], [10.0, -5.0]])
    dq = np.array([[2.0, 2.0], [-2.0, 2.0]])
    # |20| + |-10| + |-20| + |-10| = 60 W over substeps of 1 ms -> 0.06 J, times c_k = 0.5
    assert R.reward_energy(tau, dq, 0.001, 0.5) == pytest.approx(-0.03)


def test_base_motion_bonus_is_one_when_level():
    assert R.reward_base_motion(np.zeros(2), 1.0, 4.0) == 1.0
    assert R.reward_base_motion(np.array([0.3, 0.4]), 0.5, 4.0) == pytest.approx(
        0.5 * (1 - math.tanh(4.0 * 0.25))
    )
    # more rocking, smaller bonus (Table 1's printed sign would reward it)
    assert R.reward_base_motion(np.array([2.0, 0.0]), 1.0, 4.0) < 0.01


def test_foot_slip_counts_only_stance_feet_and_horizontal_speed():
    v = np.array([[0.2, 0.0, 0.0], [0.0, 0.0, 5.0], [1.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
    contacts = np.array([1, 1, 0, 1])
    assert R.reward_foot_slip(v, contacts, 2.5) == pytest.approx(-math.tanh(2.5 * 0.04))


def test_foot_contact_penalises_extra_feet_only():
    assert R.reward_foot_contact(np.array([1, 1, 1, 1]), np.array([1, 0, 0, 1])) == -2
    assert R.reward_foot_contact(np.array([1, 0, 0, 0]), np.array([1, 0, 0, 1])) == 0


def test_unexpected_contact():
    assert R.reward_unexpected_contact(3) == -3


def test_weighted_terms_sum():
    m = R.StepMeasurements(
        forward_velocity_m_s=0.5,
        torques_nm=np.ones((10, 12)),
        joint_velocities_rad_s=np.ones((10, 12)),
        substep_s=0.002,
        roll_pitch_rad=np.zeros(2),
        angular_velocity_xy_rad_s=np.zeros(2),
        foot_velocities_m_s=np.zeros((4, 3)),
        contacts=np.array([1, 1, 1, 1]),
        desired_stance=np.array([1, 0, 0, 1]),
        unexpected_contacts=1,
    )
    terms = R.weighted_reward_terms(m, 0.5, R.RewardWeights(), R.RewardShape())
    expected = {
        "velocity": 1.5 * 0.5,
        "energy": -0.07 * 120 * 0.002,
        "base_motion": 0.6,
        "foot_slip": 0.0,
        "foot_contact": -0.2,
        "unexpected_contact": -0.1,
    }
    assert terms == pytest.approx(expected)


@pytest.mark.parametrize("measure", R.BASE_MOTION_MEASURES)
def test_base_motion_reads_the_chosen_measure(measure):
    """Row 10 of the interpretations: R_b penalises the tilt (roll, pitch) or its rate."""
    m = R.StepMeasurements(
        forward_velocity_m_s=0.5,
        torques_nm=np.zeros((10, 12)),
        joint_velocities_rad_s=np.zeros((10, 12)),
        substep_s=0.002,
        roll_pitch_rad=np.array([0.3, 0.0]),  # tilted but still
        angular_velocity_xy_rad_s=np.array([0.0, 2.0]),  # level but rocking
        foot_velocities_m_s=np.zeros((4, 3)),
        contacts=np.zeros(4),
        desired_stance=np.zeros(4),
        unexpected_contacts=0,
    )
    shape = R.RewardShape(base_motion_measure=measure)
    base_motion = R.weighted_reward_terms(m, 0.5, R.RewardWeights(), shape)["base_motion"]
    read = 0.3**2 if measure == "tilt" else 2.0**2
    assert base_motion == pytest.approx(0.6 * (1 - np.tanh(4.0 * read)))


def test_an_unknown_base_motion_measure_names_the_choices():
    with pytest.raises(ValueError, match="choose one of \\('tilt', 'rate'\\)"):
        R.RewardShape(base_motion_measure="angle")
