"""The physical sanity check: the reference gait alone (zero residual) walks the Table 2 robot."""

import numpy as np
import pytest

from evogait.gait.reference import ReferenceGenerator
from evogait.sim.robot import get_robot


@pytest.mark.parametrize("robot", ["go1", pytest.param("a1", marks=pytest.mark.slow)])
def test_reference_alone_walks_upright_in_a_trot(make_quadruped, robot):
    env = make_quadruped(
        reference=ReferenceGenerator.for_robot(get_robot(robot)), robot=robot, episode_steps=500
    )
    env.reset(seed=0)
    agreement = []
    for _ in range(500):  # 10 s
        _, _, terminated, truncated, info = env.step(np.zeros(12))
        assert not terminated, info["termination_reason"]
        agreement.append(np.mean(info["contacts"] == info["desired_stance"]))
    assert truncated
    assert abs(info["roll_pitch_yaw_rad"][:2]).max() < 0.3
    assert info["base_position_m"][0] > 1.5  # it steps forward, not in place
    assert np.mean(agreement) > 0.75  # the feet follow the trot schedule most of the time
