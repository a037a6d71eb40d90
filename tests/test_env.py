"""§3's environment: registration, check_env, the observation layout, determinism, pushes."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import evogait  # noqa: F401  (registers the environment)
from evogait.sim.env import (
    OBSERVATION_LAYOUT,
    EnvConfig,
    QuadrupedEnv,
    StandingReference,
    Variation,
)
from evogait.sim.rewards import RewardWeights
from evogait.sim.robot import GO1
from evogait.sim.terrain import WIDTH_M


def test_gym_make_takes_config_fields_as_keywords():
    env = gym.make("evogait/Quadruped-v0", terrain="up_downstairs", observation_dim=37)
    assert env.unwrapped.config.terrain == "up_downstairs" and env.observation_space.shape == (37,)
    env.close()
    with pytest.raises(
        ValueError, match=r"malformed EnvConfig: unknown keys \['terain'\].*its fields: .*'terrain'"
    ):
        gym.make("evogait/Quadruped-v0", terain="flat")


def test_registered_and_passes_check_env():
    env = gym.make("evogait/Quadruped-v0", config=EnvConfig(episode_steps=50))
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("dim", [49, 37])
def test_observation_dimensions(make_quadruped, dim):
    env = make_quadruped(observation_dim=dim)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (dim,) and env.observation_space.shape == (dim,)
    assert sum(n for _, n, _ in OBSERVATION_LAYOUT) == 49
    assert sum(n for name, n, _ in OBSERVATION_LAYOUT if name != "foot_positions") == 37


def _blocks(obs):
    out, start = {}, 0
    for name, size, scale in OBSERVATION_LAYOUT:
        out[name] = obs[start : start + size] / scale
        start += size
    return out


def test_observation_layout_of_a_standing_robot(make_quadruped):
    env = make_quadruped()
    env.reset(seed=0)
    for _ in range(50):
        obs, *_ = env.step(np.zeros(12))
    b = _blocks(obs)
    np.testing.assert_allclose(b["base_linear_velocity"], 0, atol=0.01)
    np.testing.assert_allclose(b["joint_velocities"], 0, atol=0.05)
    np.testing.assert_allclose(b["roll_pitch_yaw"], 0, atol=0.02)
    np.testing.assert_array_equal(b["foot_contacts"], 1)
    forces = b["foot_contact_forces"].reshape(4, 3)
    assert forces[:, 2].sum() == pytest.approx(1.0, abs=0.02)  # the feet carry the weight m·g
    feet = b["foot_positions"].reshape(4, 3)
    np.testing.assert_allclose(feet[:, 2], -0.25, atol=0.02)  # below the base
    assert feet[0, 0] > 0 and feet[2, 0] < 0  # FR in front, RR behind
    assert feet[0, 1] < 0 and feet[1, 1] > 0  # FR on the right, FL on the left


def test_reward_terms_reported_and_summed(make_quadruped):
    env = make_quadruped()
    env.reset(seed=0)
    _, reward, _, _, info = env.step(env.action_space.sample())
    assert set(info["reward_terms"]) == set(RewardWeights().as_dict())
    assert reward == pytest.approx(sum(info["reward_terms"].values()))


def _rollout(env, seed, steps=60):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(123)
    trace = [obs]
    rewards = []
    for _ in range(steps):
        obs, r, term, trunc, _ = env.step(rng.uniform(-1, 1, 12))
        trace.append(obs)
        rewards.append(r)
        if term or trunc:
            break
    return np.array(trace), np.array(rewards)


def test_seeded_resets_are_deterministic(make_quadruped):
    env = make_quadruped(pushes=True)
    a = _rollout(env, seed=7, steps=120)
    b = _rollout(env, seed=7, steps=120)
    other = make_quadruped(pushes=True)
    c = _rollout(other, seed=7, steps=120)
    for x, y in ((a, b), (a, c)):
        np.testing.assert_array_equal(x[0], y[0])
        np.testing.assert_array_equal(x[1], y[1])


def test_pushes_follow_the_schedule(make_quadruped):
    env = make_quadruped(pushes=True)
    env.reset(seed=3)
    forces = []
    for _ in range(150):
        *_, info = env.step(np.zeros(12))
        forces.append(np.linalg.norm(info["push_force_n"]))
    forces = np.array(forces)
    # step k simulates [0.02k, 0.02(k+1)): off in the first second, on in the second, off again
    assert np.all(forces[:49] == 0)
    assert np.all((forces[50:99] >= 20) & (forces[50:99] <= 50))
    assert np.all(forces[100:149] == 0)


def test_truncation_at_episode_length(make_quadruped):
    env = make_quadruped(episode_steps=5)
    env.reset(seed=0)
    for _ in range(4):
        _, _, term, trunc, _ = env.step(np.zeros(12))
        assert not (term or trunc)
    _, _, term, trunc, info = env.step(np.zeros(12))
    assert trunc and not term and info["termination_reason"] == "timeout"


class _Crouch(StandingReference):
    """Folds every leg as far as the knee allows: the body drops onto the ground."""

    def joint_targets(self):
        return np.tile([0.0, 2.0, -2.8], 4)


def test_falling_over_terminates_with_a_reason(make_quadruped):
    env = make_quadruped(reference=_Crouch(GO1))
    env.reset(seed=0)
    for _ in range(200):
        _, _, term, _, info = env.step(np.zeros(12))
        if term:
            break
    assert term and info["termination_reason"] in ("fall", "tilt")


def _placed(env, x_m: float, z_m: float, roll_rad: float = 0.0):
    """The termination reason of the robot's state with its base put at (x, 0, z), rolled by
    ``roll_rad`` (a static placement: no step is simulated)."""
    c = env._client
    c.resetBasePositionAndOrientation(
        env._body, [x_m, 0.0, z_m], c.getQuaternionFromEuler([roll_rad, 0, 0])
    )
    return env._termination_reason(env._read_state())


@pytest.mark.parametrize("terrain", ["stairs_up", "stairs_down"])
def test_a_body_carried_over_a_riser_at_standing_height_has_not_fallen(make_quadruped, terrain):
    """Row 15 of the interpretations: the clearance is read above the lowest terrain under the
    trunk, so the base centre crossing a riser at standing height (0.25 m over the lower tread,
    0.10 m over the upper) does not end the episode; lying on a tread or on its back does."""
    env = make_quadruped(terrain=terrain)
    env.reset(seed=0)
    riser = env.terrain.features()[0].x_start_m
    below = float(env.terrain.height_m(riser - 0.25))
    above = float(env.terrain.height_m(riser + 0.25))
    lower, upper = min(below, above), max(below, above)
    assert upper - lower == pytest.approx(0.15)
    standing = lower + 0.25 if terrain == "stairs_up" else upper + 0.25
    assert _placed(env, riser, standing) is None
    assert _placed(env, riser + 0.05, standing) is None
    assert _placed(env, riser + 0.25, above + 0.06) == "fall"  # lying on the tread beyond
    assert _placed(env, riser - 0.4, below + 0.06) == "fall"  # lying on the tread before
    assert _placed(env, riser - 0.4, lower + 0.25, roll_rad=3.0) == "tilt"  # on its back


def test_a_robot_beyond_the_side_edge_standing_on_the_plane_has_not_fallen(make_quadruped):
    """Interpretation 63: beyond the terrain's side edge the fall test reads the plane, not the
    tread that is not there (set-up 3 ended every such episode as a fall)."""
    env = make_quadruped(terrain="up_downstairs")
    env.reset(seed=0)
    x_on_tread = env.terrain.features()[0].x_start_m + 0.1
    y_beyond = WIDTH_M / 2 + 0.5
    c = env._client
    c.resetBasePositionAndOrientation(env._body, [x_on_tread, y_beyond, 0.26], [0, 0, 0, 1])
    assert env._termination_reason(env._read_state()) is None
    c.resetBasePositionAndOrientation(env._body, [x_on_tread, y_beyond, 0.06], [0, 0, 0, 1])
    assert env._termination_reason(env._read_state()) == "fall"


class _Kneel(StandingReference):
    """Folds the rear legs only: the rear knees and thighs go down, the front legs stand."""

    def joint_targets(self):
        return np.array([0.0, 0.9, -1.8] * 2 + [0.0, 1.6, -2.8] * 2)


def test_a_body_contact_is_counted_and_does_not_end_the_episode(make_quadruped):
    """§5: early in training the robot "is mainly in a fall or self-collision state", so such
    states last: a non-foot link on the ground costs R_u every step and the episode goes on."""
    env = make_quadruped(reference=_Kneel(GO1))
    env.reset(seed=0)
    counts = []
    for _ in range(100):
        _, _, term, trunc, info = env.step(np.zeros(12))
        assert not (term or trunc), info["termination_reason"]
        counts.append(-info["reward_terms"]["unexpected_contact"] / 0.1)
    assert min(counts[-20:]) >= 2  # both rear legs touch the ground with more than the feet
    assert info["base_position_m"][2] > 0.12


class _Scissor(StandingReference):
    """Swings each front leg inwards (abduction) until the two front legs touch each other."""

    def joint_targets(self):
        pose = np.array([0.0, 0.9, -1.8] * 4)
        pose[0], pose[3] = 0.8, -0.8  # FR abducts left, FL abducts right
        return pose


def test_self_collision_is_on_and_counted_as_unexpected(make_quadruped):
    env = make_quadruped(reference=_Scissor(GO1))
    env.reset(seed=0)
    body = env._body
    touched = False
    for _ in range(50):
        _, _, term, _, info = env.step(np.zeros(12))
        self_contacts = env._client.getContactPoints(bodyA=body, bodyB=body)
        if self_contacts:
            touched = True
            assert info["reward_terms"]["unexpected_contact"] <= -0.1 * 2  # both links count
            break
    assert touched, "the front legs never touched each other"


def test_links_that_overlap_in_the_standing_pose_are_not_self_collisions(make_quadruped):
    """The A1's shoulder covers its thigh by construction: standing still is no collision."""
    env = make_quadruped(robot="a1")
    env.reset(seed=0)
    for _ in range(50):
        _, _, _, _, info = env.step(np.zeros(12))
    assert info["reward_terms"]["unexpected_contact"] == 0.0


class _Recorder(StandingReference):
    def __init__(self):
        super().__init__(GO1)
        self.calls = []

    def reset(self):
        self.calls.append("reset")

    def advance(self, dt_s):
        self.calls.append(dt_s)


def test_reference_interface_is_driven_by_the_env(make_quadruped):
    ref = _Recorder()
    env = make_quadruped(reference=ref)
    env.reset(seed=0)
    env.step(np.zeros(12))
    env.step(np.zeros(12))
    assert ref.calls == ["reset", 0.02, 0.02]


@pytest.mark.parametrize(
    "overrides, message",
    [
        ({"observation_dim": 40}, "observation_dim must be one of"),
        ({"terrain": "lava"}, "unknown terrain 'lava'"),
        ({"robot": "spot"}, "unknown robot 'spot'"),
        ({"substeps": 0}, "substeps must be positive"),
        ({"push_force_range_n": (50.0, 20.0)}, "push_force_range_n"),
    ],
)
def test_bad_parameters_are_clear_errors(overrides, message):
    with pytest.raises(ValueError, match=message):
        EnvConfig(**overrides)


def test_config_round_trip_and_unknown_keys():
    cfg = EnvConfig(terrain="slope_15", pushes=True)
    assert EnvConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ValueError, match=r"malformed EnvConfig: unknown keys \['speed'\]"):
        EnvConfig.from_dict({"speed": 1.0})
    with pytest.raises(ValueError, match=r"malformed RewardWeights: unknown keys \['velcity'\]"):
        EnvConfig.from_dict({"reward_weights": {"velcity": 1.0}})


def test_bad_action_shape(make_quadruped):
    env = make_quadruped()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must have shape \(12,\)"):
        env.step(np.zeros(3))


def test_render_rgb_array():
    env = QuadrupedEnv(EnvConfig(), render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8 and frame.std() > 0
    env.close()


def _after(env, steps: int, action: float = 0.0) -> dict:
    env.reset(seed=0)
    for _ in range(steps):
        *_, info = env.step(np.full(12, action))
    return info


def test_variations_change_the_simulated_body(make_quadruped):
    """Each ``Variation`` acts on what it names; at its default the environment is the
    training's, and the config keeps the runs' ids (it is left out of ``to_dict``)."""
    standing = _after(make_quadruped(), 50)["base_position_m"][2]
    sagging = _after(make_quadruped(variation=Variation(pd_gain_scale=0.5)), 50)
    assert sagging["base_position_m"][2] < standing - 0.01  # softer joints give way
    weak = _after(make_quadruped(variation=Variation(torque_limit_scale=0.3)), 1, action=1.0)
    assert np.max(np.abs(weak["torques_nm"])) == pytest.approx(0.3 * GO1.torque_limit_nm)
    heavy = make_quadruped(variation=Variation(base_mass_scale=1.2))
    heavy.reset(seed=0)
    plain = make_quadruped()
    plain.reset(seed=0)
    assert heavy._link_masses[0] == pytest.approx(1.2 * plain._link_masses[0])
    assert "variation" not in EnvConfig().to_dict()
    assert EnvConfig(variation=Variation(riser_m=0.1)).to_dict()["variation"]["riser_m"] == 0.1


def test_low_friction_lets_a_push_slide_the_standing_robot(make_quadruped):
    slid = []
    for friction in (1.0, 0.2):
        variation = Variation(ground_friction=friction, push_direction="lateral")
        env = make_quadruped(pushes=True, push_force_range_n=(60.0, 60.0), variation=variation)
        slid.append(abs(_after(env, 100)["base_position_m"][1]))
    assert slid[0] < 0.1 < 0.5 < slid[1]


def test_lateral_pushes_point_across_the_robot(make_quadruped):
    env = make_quadruped(
        pushes=True,
        push_force_range_n=(120.0, 120.0),
        variation=Variation(push_direction="lateral"),
    )
    env.reset(seed=3)
    for _ in range(60):
        *_, info = env.step(np.zeros(12))
    assert info["push_force_n"][0] == 0.0 and abs(info["push_force_n"][1]) == 120.0


def test_a_riser_of_another_height_builds_the_stairs_with_it(make_quadruped):
    env = make_quadruped(terrain="stairs_up", variation=Variation(riser_m=0.05))
    (first, *_) = env.terrain.features()
    assert env.terrain.height_m(first.x_start_m + 0.01) == pytest.approx(0.05)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"ground_friction": 5.0}, r"ground_friction must be in \[0.1, 2.0\]"),
        ({"riser_m": 0.5}, r"riser_m must be in \[0.02, 0.25\] m"),
        ({"push_direction": "up"}, "unknown push_direction 'up'; choose one of"),
        ({"gravity": 1.0}, "unknown conditions \\['gravity'\\]; EnvConfig fields"),
    ],
)
def test_bad_variations_are_clear_errors(changes, message):
    with pytest.raises(ValueError, match=message):
        EnvConfig().varied(**changes)
