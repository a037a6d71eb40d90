"""Table 2: the GO1-like body's numbers, its standing height, and the A1 as a second size."""

import numpy as np
import pytest

from evogait.sim.env import connect_direct
from evogait.sim.robot import A1, GO1, get_robot


def _load(spec):
    c = connect_direct()
    body = c.loadURDF(str(spec.urdf_path()), flags=c.URDF_USE_INERTIA_FROM_FILE)
    return c, body


def _links(c, body):
    return {c.getJointInfo(body, i)[12].decode(): i for i in range(c.getNumJoints(body))}


def test_go1_masses_match_table2():
    c, body = _load(GO1)
    assert c.getDynamicsInfo(body, -1)[0] == pytest.approx(10.5)
    links = _links(c, body)
    for leg in ("FR", "FL", "RR", "RL"):
        leg_mass = sum(
            c.getDynamicsInfo(body, i)[0] for name, i in links.items() if name.startswith(leg)
        )
        assert leg_mass == pytest.approx(2.0)
    total = sum(c.getDynamicsInfo(body, i)[0] for i in range(-1, c.getNumJoints(body)))
    assert total == pytest.approx(18.5)
    assert GO1.total_mass_kg == pytest.approx(18.5)
    c.disconnect()


def test_go1_link_lengths_match_table2():
    """With every joint at zero the leg hangs straight: hip 0.1 m out, thigh and shank 0.2 m."""
    c, body = _load(GO1)
    links = _links(c, body)
    frame = {n: np.array(c.getLinkState(body, i)[4]) for n, i in links.items()}
    for leg, side in (("FR", -1), ("FL", 1), ("RR", -1), ("RL", 1)):
        np.testing.assert_allclose(
            frame[f"{leg}_thigh"] - frame[f"{leg}_hip"], [0, side * 0.1, 0], atol=1e-9
        )
        np.testing.assert_allclose(
            frame[f"{leg}_calf"] - frame[f"{leg}_thigh"], [0, 0, -0.2], atol=1e-9
        )
        np.testing.assert_allclose(
            frame[f"{leg}_foot"] - frame[f"{leg}_calf"], [0, 0, -0.2], atol=1e-9
        )
    for j in range(c.getNumJoints(body)):
        info = c.getJointInfo(body, j)
        if info[2] == c.JOINT_REVOLUTE:
            assert info[10] == pytest.approx(33.5)  # URDF effort limit
    c.disconnect()


def test_table2_gains_and_pose():
    assert GO1.kp == (80.0, 120.0, 90.0) and GO1.kd == (2.0, 4.0, 3.0)
    assert GO1.torque_limit_nm == 33.5
    assert GO1.initial_base_height_m == 0.26
    np.testing.assert_allclose(GO1.standing_pose_rad[:3], [0.0, 0.9, -1.8])


@pytest.mark.parametrize("spec", [GO1, A1], ids=["go1", "a1"])
def test_standing_height_after_settling(make_quadruped, spec):
    env = make_quadruped(robot=spec.name)
    env.reset(seed=0)
    for _ in range(100):  # 2 s in the standing pose
        _, _, terminated, _, info = env.step(np.zeros(12))
        assert not terminated
    height = info["base_position_m"][2]
    assert abs(height - 0.26) < 0.015, height
    assert info["contacts"].sum() == 4


def test_unknown_robot_lists_catalogue():
    with pytest.raises(ValueError, match=r"unknown robot 'go2'.*\['a1', 'go1'\]"):
        get_robot("go2")
