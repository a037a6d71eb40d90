"""§4.6's measures (Eq. (12) power, WSM, speed), stored-run evaluation, the gait video, and the
walking notebooks against a store of smoke runs."""

import json
import math
import re
import shutil
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace

import numpy as np
import pytest
import torch
from PIL import Image

from evogait import paper
from evogait.__main__ import main
from evogait.learn.config import make_run_config
from evogait.learn.training import train
from evogait.sim.env import QuadrupedEnv
from evogait.sim.measures import (
    average_forward_speed,
    features_passed,
    first_riser_reach,
    foot_positions_in_hip_frames,
    power_w,
    walking_measures,
    wide_stability_margin_m,
)
from evogait.sim.robot import GO1
from evogait.sim.terrain import get_terrain
from evogait.store import CorruptRunError, RunFolder, write_report_table
from evogait.study import claims, data, evaluation
from evogait.study.data import study_data
from evogait.study.evaluation import evaluate_run, record_video, walking_test

# legs FR, FL, RR, RL: a 0.4 m × 0.2 m rectangle centred on the origin
SQUARE = np.array([[0.2, -0.1], [0.2, 0.1], [-0.2, -0.1], [-0.2, 0.1]])
ALL_DOWN = np.ones(4)


# -- WSM -----------------------------------------------------------------------------------------
def test_wsm_of_a_rectangle_is_the_distance_to_its_centre():
    assert wide_stability_margin_m([0.0, 0.0], SQUARE, ALL_DOWN) == pytest.approx(0.0, abs=1e-12)
    assert wide_stability_margin_m([0.03, 0.04], SQUARE, ALL_DOWN) == pytest.approx(0.05)
    shifted = SQUARE + [1.0, -2.0]
    assert wide_stability_margin_m([1.03, -1.96], shifted, ALL_DOWN) == pytest.approx(0.05)


def test_wsm_of_a_skewed_quadrilateral_uses_the_diagonals_intersection():
    # FR-RL: (0.3, -0.1) + t(-0.4, 0.2); FL-RR: the line y = x. They cross at t = 2/3,
    # (1/30, 1/30), which is not the mean of the feet (0.05, 0.0).
    feet = np.array([[0.3, -0.1], [0.2, 0.2], [-0.2, -0.2], [-0.1, 0.1]])
    assert wide_stability_margin_m([0.0, 0.0], feet, ALL_DOWN) == pytest.approx(math.sqrt(2) / 30)
    assert wide_stability_margin_m([1 / 30, 1 / 30], feet, ALL_DOWN) == pytest.approx(0, abs=1e-12)


def test_wsm_with_three_feet_is_the_distance_to_the_triangle_centroid():
    contacts = [1, 1, 1, 0]  # FR, FL, RR: centroid (0.2/3, -0.1/3)
    expected = math.hypot(0.2 / 3, 0.1 / 3)
    assert wide_stability_margin_m([0.0, 0.0], SQUARE, contacts) == pytest.approx(expected)


def test_wsm_with_two_feet_is_the_distance_to_the_segment_between_them():
    diagonal = [1, 0, 0, 1]  # FR-RL, the line y = -x/2 through the origin
    assert wide_stability_margin_m([0.0, 0.0], SQUARE, diagonal) == pytest.approx(0, abs=1e-12)
    assert wide_stability_margin_m([0.0, 0.1], SQUARE, diagonal) == pytest.approx(
        0.1 / math.hypot(1, 0.5)
    )
    # beyond the FR end of the segment: the distance to the FR foot
    assert wide_stability_margin_m([0.3, 0.0], SQUARE, diagonal) == pytest.approx(
        math.hypot(0.1, 0.1)
    )
    front = [1, 1, 0, 0]  # any pair uses the same rule: FR-FL is x = 0.2
    assert wide_stability_margin_m([0.0, 0.05], SQUARE, front) == pytest.approx(0.2)


@pytest.mark.parametrize(
    "feet, contacts, finite",
    [
        (np.zeros((4, 2)), ALL_DOWN, True),  # all feet at one point: zero-length diagonals
        (np.array([[0.2, 0], [0.1, 0], [-0.1, 0], [-0.2, 0]]), ALL_DOWN, True),  # collinear
        (np.array([[0.2, 0.1], [0.2, 0.1], [0, 0], [0, 0]]), [1, 1, 0, 0], True),  # same point
        (np.array([[0.2, 0], [0.1, 0], [-0.1, 0], [0, 0]]), [1, 1, 1, 0], True),  # flat triangle
        (SQUARE, [1, 0, 0, 0], False),  # one foot: no support polygon
        (SQUARE, np.zeros(4), False),  # flight phase
        (np.where(np.eye(4, 2, dtype=bool), np.nan, SQUARE), ALL_DOWN, False),  # unreadable foot
    ],
)
def test_wsm_of_degenerate_polygons_is_finite_or_nan_never_an_error(feet, contacts, finite):
    value = wide_stability_margin_m([0.01, 0.02], feet, contacts)
    assert isinstance(value, float)
    assert math.isfinite(value) == finite
    if finite:
        assert value >= 0


def test_wsm_of_parallel_diagonals_falls_back_to_the_feet_mean():
    collinear = np.array([[0.2, 0.0], [0.1, 0.0], [-0.1, 0.0], [-0.3, 0.0]])  # mean (-0.025, 0)
    assert wide_stability_margin_m([0.0, 0.0], collinear, ALL_DOWN) == pytest.approx(0.025)


# -- power, speed, frames --------------------------------------------------------------------------
def test_power_is_eq_12_over_legs_and_joints():
    tau = np.array([[1.0, -2.0, 3.0] * 4, [0.5] * 12])
    dq = np.array([[2.0, 1.0, -1.0] * 4, [-4.0] * 12])
    np.testing.assert_allclose(power_w(tau, dq), [4 * (2 + 2 + 3), 12 * 2.0])
    np.testing.assert_allclose(power_w(tau.reshape(2, 4, 3), dq.reshape(2, 4, 3)), [28.0, 24.0])
    assert power_w(tau[0], dq[0]) == pytest.approx(28.0)
    with pytest.raises(ValueError, match="differ in shape"):
        power_w(tau, dq[:, :6])
    with pytest.raises(ValueError, match="power needs"):
        power_w(np.ones(5), np.ones(5))


def synthetic_trace(speed_m_s=0.7, steps=100, dt=0.02):
    """A body moving at ``speed_m_s`` along +x with four feet down around its CoM."""
    t = dt * np.arange(1, steps + 1)
    start = np.array([0.5, 0.0, 0.26])
    base = start + np.outer(t, [speed_m_s, 0.0, 0.0])
    feet = np.concatenate([base[:, None, :2] + SQUARE, np.zeros((steps, 4, 1))], axis=2)
    return {
        "time_s": t,
        "base_position_m": base,
        "start_position_m": start,
        "roll_pitch_yaw_rad": np.zeros((steps, 3)),
        "foot_positions_m": feet,
        "contacts": np.ones((steps, 4)),
        "power_w": np.full(steps, 120.0),
        "termination_reason": np.array("timeout"),
    }


def test_speed_and_walking_measures_of_a_known_motion():
    trace = synthetic_trace(speed_m_s=0.7)
    assert average_forward_speed(trace) == pytest.approx(0.7)
    measures = walking_measures(trace)
    assert measures["average_speed_m_s"] == pytest.approx(0.7)
    assert measures["distance_m"] == pytest.approx(1.4)
    assert measures["duration_s"] == pytest.approx(2.0)
    assert measures["mean_power_w"] == pytest.approx(120.0)
    assert measures["mean_wsm_m"] == pytest.approx(0.0, abs=1e-12)  # the CoM over the centre
    assert measures["wsm_defined_fraction"] == 1.0
    assert measures["fell"] is False
    trace["termination_reason"] = np.array("tilt")
    trace["contacts"][:] = 0.0
    measures = walking_measures(trace)
    assert measures["fell"] is True and math.isnan(measures["mean_wsm_m"])
    json.dumps(measures)  # plain Python numbers


def test_features_passed_count_what_the_whole_body_got_past():
    terrain = get_terrain("up_downstairs")  # risers up at 0.5, 1.0 m, down at 1.5, 2.0 m
    trace = synthetic_trace(speed_m_s=0.7, steps=100)  # base from 0.5 to 1.9 m, feet ±0.2 m
    passed = features_passed(terrain, trace)  # rearmost foot at 1.7 m
    assert passed == {
        "steps_climbed": 2,
        "steps_descended": 1,
        "slopes_climbed": 0,
        "slopes_descended": 0,
    }
    trace["foot_positions_m"][-1, 2, 0] = 0.9  # a rear foot left behind on the first tread
    assert features_passed(terrain, trace)["steps_climbed"] == 1
    slopes = features_passed(get_terrain("up_downslope"), synthetic_trace(speed_m_s=1.5))
    assert slopes == {  # rearmost foot at 3.3 m: past the first ridge, short of the second
        "steps_climbed": 0,
        "steps_descended": 0,
        "slopes_climbed": 1,
        "slopes_descended": 1,
    }
    measures = walking_measures(synthetic_trace(), terrain)
    assert measures["steps_climbed"] == 2 and measures["termination_reason"] == "timeout"


def test_riser_reach_says_which_feet_got_over_and_how_high_each_lifted(riser_trace):
    reach = first_riser_reach(get_terrain("up_downstairs"), riser_trace)
    assert (reach["riser_x_m"], reach["rise_m"]) == (0.5, pytest.approx(0.15))
    assert reach["base_furthest_x_m"] == pytest.approx(0.45)
    assert (reach["FR_reached_over"], reach["FL_reached_over"]) == (True, True)
    assert (reach["RR_reached_over"], reach["RL_reached_over"]) == (False, False)
    assert reach["FR_highest_lift_m"] == pytest.approx(0.16)  # the tread it lands on is not lift
    assert reach["FL_highest_lift_m"] == pytest.approx(0.12)
    assert reach["RR_highest_lift_m"] == pytest.approx(0.0)  # its 0.30 m was 0.30 m from the riser
    assert reach["RL_highest_lift_m"] == pytest.approx(0.07)
    assert reach["RL_furthest_x_m"] == pytest.approx(0.48)


def test_riser_reach_is_none_without_a_riser_up_and_nan_for_a_foot_never_near(riser_trace):
    assert first_riser_reach(get_terrain("flat"), riser_trace) is None
    assert first_riser_reach(get_terrain("upslope_downstairs"), riser_trace) is None
    riser_trace["foot_positions_m"][:, :, 0] = 0.1
    reach = first_riser_reach(get_terrain("up_downstairs"), riser_trace)
    assert math.isnan(reach["FR_highest_lift_m"])


def test_feet_in_hip_frames_undo_the_base_pose():
    hips = np.stack([GO1.legs.hip_position_m(leg) for leg in range(4)])
    local = hips + np.array([0.03, 0.0, -0.25])  # each foot 3 cm ahead of, 25 cm below its hip
    yaw = math.pi / 2  # base turned to face +y
    rotation = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    base = np.array([1.0, 2.0, 0.3])
    trace = {
        "roll_pitch_yaw_rad": np.array([[0.0, 0.0, yaw]]),
        "base_position_m": base[None],
        "foot_positions_m": (base + local @ rotation.T)[None],
    }
    np.testing.assert_allclose(
        foot_positions_in_hip_frames(trace, "go1")[0],
        np.tile([0.03, 0.0, -0.25], (4, 1)),
        atol=1e-12,
    )


# -- stored runs (``smoke_store``: conftest) -------------------------------------------------------
def test_evaluate_run_returns_the_trace_with_wsm_and_power(smoke_store):
    root, config = smoke_store
    trace = evaluate_run(config, root, duration_s=0.4)
    n = len(trace["time_s"])
    assert 0 < n <= 20
    assert trace["time_s"][0] == pytest.approx(0.02)
    assert trace["wsm_m"].shape == trace["power_w"].shape == (n,)
    assert np.all(trace["power_w"] >= 0)
    assert np.all(np.isnan(trace["wsm_m"]) | (trace["wsm_m"] >= 0))
    assert np.isfinite(trace["wsm_m"][0])  # the robot starts on four feet
    np.testing.assert_array_equal(trace["terrain_height_m"], 0.0)
    assert trace["foot_positions_hip_m"].shape == (n, 4, 3)
    assert np.all(trace["foot_positions_hip_m"][:, :, 2] < -0.05)  # feet below the hips
    com, base = trace["com_position_m"], trace["base_position_m"]
    assert np.all(np.linalg.norm(com - base, axis=1) < 0.08)  # the trunk is most of the mass
    pushed = evaluate_run(config, root, pushes=True, duration_s=1.2)
    assert not np.any(trace["push_force_n"])
    assert np.any(pushed["push_force_n"][pushed["time_s"] > 1.0])


def test_the_reference_alone_is_walked_with_a_zero_residual_and_stored_apart(
    smoke_store, monkeypatch
):
    root, config = smoke_store
    alone = evaluation.walking_trace(config, root, duration_s=0.4, reference_only=True)
    reference = evaluation.load_reference(config, root)
    reference.reset()
    expected = []
    for _ in alone["time_s"]:  # Eq. (10) with Δq = 0: the joints are sent the reference itself
        expected.append(reference.joint_targets())
        reference.advance(config.env.control_period_s)
    np.testing.assert_allclose(alone["joint_targets_rad"], expected, atol=1e-12)
    policy = evaluation.walking_trace(config, root, duration_s=0.4)
    assert not np.allclose(policy["joint_targets_rad"], alone["joint_targets_rad"])
    folder = evaluation.walking_folder(config, root)
    names = sorted(p.name for p in folder.glob("trace-d0.4s-pushes_off*"))
    assert names == ["trace-d0.4s-pushes_off-reference_only.npz", "trace-d0.4s-pushes_off.npz"]

    def no_simulation(*args, **kwargs):
        raise AssertionError("simulated again")

    monkeypatch.setattr(evaluation, "evaluate_run", no_simulation)
    again = evaluation.walking_trace(config, root, duration_s=0.4, reference_only=True)
    np.testing.assert_array_equal(again["joint_targets_rad"], alone["joint_targets_rad"])
    final = RunFolder(root, config.run_id).file("reference.json")
    stored = final.read_text()
    moved = json.loads(stored)
    moved["parameters"] = [p + 0.01 for p in moved["parameters"]]
    final.write_text(json.dumps(moved))  # another final reference: its trace is stale
    try:
        with pytest.raises(AssertionError, match="simulated again"):
            evaluation.walking_trace(config, root, duration_s=0.4, reference_only=True)
    finally:
        final.write_text(stored)  # the module's other tests share the store


def test_reference_updates_start_at_phi0_and_follow_each_update(smoke_store):
    root, config = smoke_store  # group 2 on flat ground, complete
    updates = evaluation.reference_updates(config, root)
    stored = RunFolder(root, config.run_id).references()
    assert len(stored) > 0 and len(updates) == 1 + len(stored)
    assert list(updates["step"]) == [0, *(u["step"] for u in stored)]
    assert list(updates["kept"]) == [False, *(not u["accepted"] for u in stored)]
    phi0 = evaluation.base_reference(config)
    assert tuple(updates.loc[0, ["swing_apex_m", "swing_lift_m"]]) == phi0.swing_heights_m()
    final = evaluation.load_reference(config, root)  # reference.json: the last update's
    assert tuple(updates.iloc[-1][["swing_apex_m", "swing_lift_m"]]) == final.swing_heights_m()
    with pytest.raises(CorruptRunError, match="no run"):
        evaluation.reference_updates(make_run_config(2, "flat", 9, "smoke"), root)


def test_walking_test_meets_the_same_pushes_for_every_policy(smoke_store):
    root, config = smoke_store
    calm = walking_test(config, root, episodes=2, duration_s=0.6)
    pushed = walking_test(config, root, episodes=2, duration_s=1.6, pushes=True)
    assert (calm["pushes"], pushed["pushes"]) == (False, True)
    assert calm["episodes"] == len(calm["speeds_m_s"]) == 2
    reasons = [e["termination_reason"] for e in pushed["per_episode"]]
    assert pushed["falls"] == sum(r != "timeout" for r in reasons)
    assert calm["mean_power_w"] > 0 and calm["mean_wsm_m"] >= 0
    again = walking_test(config, root, episodes=2, duration_s=1.6, pushes=True)
    assert again == pushed  # deterministic policy, seeded pushes and start poses
    json.dumps(pushed)  # plain Python numbers


def test_video_has_a_frame_every_two_control_steps(smoke_store, tmp_path):
    root, config = smoke_store
    path = tmp_path / "videos" / f"{config.run_id}.gif"
    frames = record_video(config, root, path, duration_s=0.4)
    assert frames == 0.4 / 0.02 / evaluation.VIDEO_RENDER_EVERY_STEPS  # 10 (did not fall)
    with Image.open(path) as gif:
        assert gif.n_frames == frames
        assert gif.info["duration"] == 40
    assert [p.name for p in path.parent.iterdir()] == [path.name]  # no temporary left


def test_missing_and_incomplete_runs_are_clear_errors(tmp_path):
    config = make_run_config(2, "flat", 7, "smoke")
    with pytest.raises(CorruptRunError, match=f"no run {config.run_id}"):
        evaluate_run(config, tmp_path)
    with pytest.raises(CorruptRunError, match=config.run_id):
        record_video(config, tmp_path, tmp_path / "x.gif")
    RunFolder(tmp_path, config.run_id).create(config.to_dict(), "smoke", 7)
    with pytest.raises(CorruptRunError, match=f"run {config.run_id} is not complete"):
        evaluate_run(config, tmp_path)
    with pytest.raises(CorruptRunError, match=f"run {config.run_id} is not complete"):
        evaluation.load_reference(config, tmp_path)
    assert not (tmp_path / "x.gif").exists()


def test_walking_records_are_kept_in_the_store_and_reused(smoke_store, monkeypatch):
    root, config = smoke_store
    settings = evaluation.WalkingTestSettings(episodes=2, duration_s=0.4)
    assert evaluation.walking_record(config, root, settings, compute=False) is None
    record = evaluation.walking_record(config, root, settings)
    path = evaluation.walking_folder(config, root) / f"{settings.name(config)}.json"
    assert path.name == "test-e2-d0.4s-pushes_off.json" and path.exists()
    assert record["per_episode"][0].keys() >= {"fell", "mean_power_w", "mean_wsm_m"}
    trace = evaluation.walking_trace(config, root, duration_s=0.4)

    def no_simulation(*args, **kwargs):
        raise AssertionError("simulated again")

    monkeypatch.setattr(evaluation, "walking_test", no_simulation)
    monkeypatch.setattr(evaluation, "evaluate_run", no_simulation)
    assert evaluation.walking_record(config, root, settings, compute=False) == record
    again = evaluation.walking_trace(config, root, duration_s=0.4)
    assert set(again) == set(trace)
    np.testing.assert_array_equal(again["power_w"], trace["power_w"])
    assert str(again["termination_reason"]) == str(trace["termination_reason"])
    made = json.loads(path.read_text())
    assert made["terrain_sha256"] == config.env.terrain_profile().digest()
    for stale in ({"policy_sha256": "another policy"}, {"terrain_sha256": "another geometry"}):
        path.write_text(json.dumps({**made, **stale}))
        assert evaluation.walking_record(config, root, settings, compute=False) is None
        with pytest.raises(AssertionError, match="simulated again"):
            evaluation.walking_record(config, root, settings)
    with pytest.raises(ValueError, match="at least 1 episode"):
        evaluation.WalkingTestSettings(episodes=0)


def test_a_test_episode_returns_the_rewards_training_would_have_received(smoke_store):
    """Each episode's return is the sum of the environment's rewards to the same actions,
    stepped here by hand from the same perturbed start."""
    root, config = smoke_store
    record = walking_test(config, root, episodes=2, duration_s=0.4)
    model, reference = evaluation.load_policy(config, root)
    env_config = replace(
        config.env, initial_joint_noise_rad=evaluation.EVALUATION_JOINT_NOISE_RAD, episode_steps=20
    )
    for seed, episode in enumerate(record["per_episode"]):
        env = QuadrupedEnv(env_config, reference)
        obs, _ = env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            assert reward == pytest.approx(sum(info["reward_terms"].values()))  # Table 1's sum
            total, done = total + reward, terminated or truncated
        env.close()
        assert episode["return"] == pytest.approx(total, abs=1e-4)


def test_a_record_without_a_measure_the_caller_reads_is_made_again(smoke_store, tmp_path):
    """A mean-action test recorded before the test summed the rewards is read as it is by a
    caller that needs none, and made again, the same but for the return, by one that needs it."""
    store, config = smoke_store
    root = shutil.copytree(store, tmp_path / "results")
    settings = evaluation.MEAN_ACTION_TEST
    record = evaluation.walking_record(config, root, settings)
    path = evaluation.walking_folder(config, root) / f"{settings.name(config)}.json"
    older = json.loads(path.read_text())
    for episode in older["per_episode"]:
        del episode["return"]
    path.write_text(json.dumps(older))
    assert evaluation.walking_record(config, root, settings, compute=False) == older
    assert evaluation.walking_record(config, root, settings) == older  # not made again
    needs = {"measures": ("return",)}
    assert evaluation.walking_record(config, root, settings, compute=False, **needs) is None
    returns = [e["return"] for e in record["per_episode"]]
    assert data.mean_action_reward(config, root) == pytest.approx(np.mean(returns))
    assert json.loads(path.read_text())["per_episode"] == record["per_episode"]
    assert data.study_data("smoke", [0], root).runs["mean_action_reward"].tolist() == [
        pytest.approx(np.mean(returns))
    ]
    assert data.mean_action_reward(make_run_config(1, "flat", 0, "smoke"), root) is None


def test_the_walking_table_tests_every_seed_so_the_claims_read_them_all(two_seed_store):
    root, config, second = two_seed_store
    conditions = {
        "0.5 m/s": {"group": 2, "terrain": "flat"},
        "1.5 m/s": {"group": 2, "terrain": "flat", "desired_speed_m_s": 1.5},
    }
    table = evaluation.walking_table("smoke", [0, 1], conditions, root)
    assert list(zip(table["condition"], table["seed"], strict=True)) == [
        ("0.5 m/s", 0),
        ("1.5 m/s", 0),
        ("0.5 m/s", 1),
        ("1.5 m/s", 1),
    ]
    assert list(table["run_id"]) == [config.run_id, "not yet run", second.run_id, "not yet run"]
    assert table["mean_speed_m_s"].notna().tolist() == [True, False, True, False]
    for run in (config, second):  # recorded where the claims read them
        record = evaluation.walking_record(run, root, compute=False)
        assert record is not None and record["episodes"] == 10
    speed = claims.judge_speed_tracking(
        paper.claim("speed_tracking"), study_data("smoke", [0, 1], root)
    )
    assert [(p.label, p.seeds) for p in speed if p.outcome is not None] == [("0.5 m/s", 2)]


def test_a_walking_table_is_written_with_its_counts_as_integers(tmp_path):
    tested = {"run_id": "r", "episodes": 10, "duration_s": 6.0, "pushes": False, "falls": 2}
    tested |= {"mean_speed_m_s": 0.5, "mean_power_w": 100.0, "mean_wsm_m": 0.03}
    table = evaluation.walking_summary({"tested": {**tested, "per_episode": [{}]}, "not": None})
    write_report_table(tmp_path, "walking", table)
    lines = (tmp_path / "walking.csv").read_text().splitlines()
    assert lines[1].split(",")[3] == "2" and lines[2].split(",")[1:4] == ["not yet run", "", ""]


def test_a_test_with_sampled_actions_is_seeded_per_episode(smoke_store, tmp_path):
    store, config = smoke_store
    root = shutil.copytree(store, tmp_path / "results")
    sampled = evaluation.WalkingTestSettings(2, 0.4, sampled_actions=True)
    assert sampled.name(config) == "test-e2-d0.4s-pushes_off-sampled"
    torch.manual_seed(1)
    once = evaluation.walking_test(config, root, 2, 0.4, sampled_actions=True)
    torch.manual_seed(2)  # whatever torch's generator holds before
    again = evaluation.walking_test(config, root, 2, 0.4, sampled_actions=True)
    mean = evaluation.walking_test(config, root, 2, 0.4)
    assert once["per_episode"] == again["per_episode"] and once["sampled_actions"]
    assert once["per_episode"] != mean["per_episode"] and "sampled_actions" not in mean
    record = evaluation.walking_record(config, root, sampled)
    assert record["per_episode"] == once["per_episode"]


def test_two_callers_wanting_one_walking_test_at_once_run_it_once(smoke_store, monkeypatch):
    """As two analysis notebooks rendered side by side may: the second waits for the first's
    record instead of simulating it again."""
    root, config = smoke_store
    settings = evaluation.WalkingTestSettings(episodes=1, duration_s=0.3)
    simulate, calls = evaluation.walking_test, []

    def slow_walking_test(*args, **kwargs):
        calls.append(args)
        time.sleep(0.5)  # long enough for the other caller to arrive meanwhile
        return simulate(*args, **kwargs)

    monkeypatch.setattr(evaluation, "walking_test", slow_walking_test)
    with ThreadPoolExecutor(2) as pool:
        records = list(pool.map(lambda _: evaluation.walking_record(config, root, settings), "ab"))
    assert len(calls) == 1
    assert records[0] == records[1]


def test_the_evaluate_command_writes_only_when_asked(smoke_store, capsys):
    root, config = smoke_store
    record = evaluation.walking_folder(config, root) / "test-e1-d0.2s-pushes_off.json"
    args = ["evaluate", "--group", "2", "--results", str(root), "--episodes", "1"]
    assert main([*args, "--duration", "0.2"]) == 0
    assert not record.exists()
    assert json.loads(capsys.readouterr().out)["episodes"] == 1
    assert main([*args, "--duration", "0.2", "--record"]) == 0
    assert json.loads(record.read_text())["run_id"] == config.run_id


@pytest.mark.parametrize(
    "flag, value, message",
    [
        ("--seed", "-1", r"argument --seed: -1 is not an integer in \[0, 4294967295\]"),
        ("--desired-speed", "nan", r"argument --desired-speed: nan is not a speed in \(0, 5.0\]"),
        ("--desired-speed", "0", "argument --desired-speed: 0 is not a speed"),
        ("--episodes", "0", r"argument --episodes: 0 is not an integer in \[1, 10000\]"),
        ("--profile", "huge", "argument --profile: invalid choice: 'huge'"),
    ],
)
def test_bad_command_line_arguments_name_the_flag_and_make_nothing(
    tmp_path, capsys, flag, value, message
):
    with pytest.raises(SystemExit) as stop:
        main(["evaluate", "--group", "2", "--results", str(tmp_path), flag, value])
    assert stop.value.code == 2
    assert re.search(message, capsys.readouterr().err)
    assert list(tmp_path.iterdir()) == []


def test_a_policy_file_of_the_whole_policy_still_loads(tmp_path):
    """Runs write the actor alone; runs that saved the whole policy (critics and targets too)
    load to the same actor."""
    import torch

    config = make_run_config(1, "flat", 0, "smoke")
    folder = train(config, root=tmp_path, progress=False)
    model, _ = evaluation.load_policy(config, tmp_path)
    actor = {k: v.clone() for k, v in model.actor.state_dict().items()}
    assert torch.load(folder.file(RunFolder.POLICY), weights_only=True).keys() == actor.keys()
    torch.save(model.policy.state_dict(), folder.file(RunFolder.POLICY))
    again, _ = evaluation.load_policy(config, tmp_path)
    assert all(torch.equal(again.actor.state_dict()[k], v) for k, v in actor.items())
    torch.save({"mu.weight": torch.zeros(1)}, folder.file(RunFolder.POLICY))
    with pytest.raises(CorruptRunError, match="holds no actor of this run"):
        evaluation.load_policy(config, tmp_path)
