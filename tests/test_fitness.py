"""Algorithm 2's fitness episode: N_EC_step rewards, whatever happens in them."""

import numpy as np
import pytest

from evogait.learn.fitness import run_episode
from evogait.sim.env import StandingReference
from evogait.sim.rewards import RewardWeights
from evogait.sim.robot import GO1

STEPS = 150


class _TrotStance(StandingReference):
    """The standing pose with a trot's stance (two feet down): standing costs R_c = −0.2."""

    def stance(self):
        return np.array([True, False, False, True])


class _CollapseAt(_TrotStance):
    """Stands, then from ``collapse_s`` on folds every leg as far as the knee allows."""

    def __init__(self, robot, collapse_s: float):
        super().__init__(robot)
        self.collapse_s, self.time_s = collapse_s, 0.0

    def reset(self):
        self.time_s = 0.0

    def advance(self, dt_s):
        self.time_s += dt_s

    def joint_targets(self):
        if self.time_s < self.collapse_s:
            return super().joint_targets()
        return np.tile([0.0, 2.0, -2.8], 4)


def _still(obs):
    return np.zeros(12)


@pytest.fixture
def penalty_only_env(make_quadruped):
    """Only the penalties of Table 1 (R_e, R_f, R_c, R_u), with a reference whose stance asks
    for two feet down: the reward is below zero at every step, as for a robot held at an
    obstacle, where a fitness that stopped at a fall would make falling soonest pay."""
    weights = RewardWeights(velocity=0.0, base_motion=0.0)
    return make_quadruped(episode_steps=STEPS, reward_weights=weights)


def test_a_candidate_that_falls_scores_below_one_that_stands(penalty_only_env):
    env = penalty_only_env
    stands = run_episode(env, _TrotStance(GO1), _still, start_seed=0)
    falls = run_episode(env, _CollapseAt(GO1, collapse_s=1.0), _still, start_seed=0)
    assert stands.steps == falls.steps == STEPS
    assert stands.terminated_at == -1 and stands.transitions == STEPS
    assert 50 < falls.terminated_at < STEPS
    assert falls.fitness < stands.fitness
    # what the buffer gets ends at the fall, flagged terminal, as a training episode would
    assert falls.transitions == falls.terminated_at == len(falls.rewards)
    assert falls.terminated[-1] and not falls.terminated[:-1].any()
    assert falls.rewards.sum() > stands.fitness  # the cut sum alone would have won
    assert stands.truncated[-1] and not stands.terminated.any()
