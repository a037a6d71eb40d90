"""``study.data``, the study's reader of the store: the final window, Fig. 11's window and
Fig. 5's curves per group and terrain."""

import shutil
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from evogait.learn.config import make_run_config
from evogait.sim.rewards import RewardWeights
from evogait.store import RunFolder, write_json, write_table
from evogait.study import data, evaluation


def test_final_window_keeps_late_uncut_episodes():
    episodes = pd.DataFrame(
        {
            "end_step": [100, 850, 900, 1000],
            "termination_reason": ["timeout", "cut", "fall", "timeout"],
            "return": [1.0, 2.0, 3.0, 4.0],
        }
    )
    window = data.final_window(episodes, total_steps=1000)
    assert list(window["return"]) == [3.0, 4.0]


def test_the_late_rise_is_the_final_window_over_the_one_before_it():
    """A quick run: 150k steps, windows of 30k; the ceiling 675 (500 steps at 0.5 m/s)."""
    config = make_run_config(2, "flat", 0, "quick")
    episodes = pd.DataFrame(
        {
            "end_step": [60_000, 100_000, 110_000, 130_000, 140_000, 150_000],
            "termination_reason": ["timeout", "timeout", "cut", "fall", "timeout", "timeout"],
            "return": [0.0, 100.0, 999.0, 200.0, 300.0, 400.0],
        }
    )
    before = data.final_window(episodes, config.schedule.total_steps, earlier=1)
    assert list(before["return"]) == [100.0]  # (90k, 120k], the cut episode left out
    assert data._late_rise(episodes, config) == pytest.approx((300.0 - 100.0) / 675)


def test_late_rises_rank_the_kinds_of_run_still_learning_first():
    kinds = {"h_reading": "riser", "algorithm": "sac", "desired_speed_m_s": 0.5, "pushes": False}
    runs = pd.DataFrame(
        [
            {"group": 1, "terrain": "flat", "seed": 0, "late_rise": 0.01, **kinds},
            {"group": 1, "terrain": "flat", "seed": 1, "late_rise": 0.03, **kinds},
            {"group": 1, "terrain": "up_downslope", "seed": 0, "late_rise": 0.12, **kinds},
        ]
    )
    rises = data.late_rises(runs)
    assert list(rises["terrain"]) == ["up_downslope", "flat"]
    assert rises.iloc[1][["seeds", "mean_late_rise", "max_late_rise"]].tolist() == pytest.approx(
        [2, 0.02, 0.03]
    )
    assert data.late_rises(runs.iloc[:0]).empty


def test_fig11_reads_the_first_fifth_of_the_steps():
    """Fig. 11's data are "the first 200,000 training steps" of 1M: 30,000 of a quick run."""
    config = make_run_config(2, "flat", 0, "quick")
    assert data.fig11_steps(config) == 30_000
    episodes = pd.DataFrame(
        {
            "end_step": [1_000, 29_000, 31_000, 150_000],
            "reward_velocity": [0.0, 1.0, 5.0, 5.0],
            "reward_unexpected_contact": [-3.0, -1.0, 0.0, 0.0],
        }
    )
    shares = data._constituent_shares(episodes, data.fig11_steps(config), bins=2)
    assert list(shares.index) == [7_500, 22_500]
    assert shares.loc[7_500].to_dict() == {"velocity": 0.0, "unexpected_contact": 1.0}
    assert shares.loc[22_500].to_dict() == {"velocity": 0.5, "unexpected_contact": 0.5}


def test_fig11_shares_are_the_mean_over_the_seeds_in_the_store(two_seed_store):
    root, first, second = two_seed_store
    missing = make_run_config(2, "flat", 2, "smoke")
    assert data.reward_constituents([missing], root) == (None, [])
    shares, averaged = data.reward_constituents([first, second, missing], root)
    assert averaged == [0, 1]
    a, b = (data.reward_constituents([c], root)[0] for c in (first, second))
    both = a.index.intersection(b.index)
    assert len(both) and shares.loc[both].to_numpy() == pytest.approx((a + b).loc[both] / 2)
    assert shares.sum(axis=1).to_numpy() == pytest.approx(1.0)


def test_success_is_read_again_on_the_runs_walking_test(smoke_store, tmp_path, monkeypatch):
    store, config = smoke_store
    root = shutil.copytree(store, tmp_path / "results")  # a walking test is recorded into it
    short = evaluation.WalkingTestSettings(episodes=2, duration_s=1.0)
    monkeypatch.setattr(evaluation, "RUN_WALKING_TEST", short)
    assert data.tested_success(config, root) is None
    assert data.study_data("smoke", [0], root).runs["tested_success"].isna().all()
    record = evaluation.walking_record(config, root, short)
    stood = 1 - record["falls"] / record["episodes"]
    expected = stood >= data.SUCCESS_SURVIVAL and record["mean_speed_m_s"] >= 0.5 * 0.5
    assert data.tested_success(config, root) is expected
    assert data.study_data("smoke", [0], root).runs["tested_success"].tolist() == [expected]
    assert data.runs_table("smoke", [0], root)["tested_success"].tolist() == [expected]


def test_action_readings_set_the_final_window_beside_sampled_and_mean_actions(
    smoke_store, tmp_path
):
    store, config = smoke_store  # group 2 on flat ground, seed 0: the one run of the table
    root = shutil.copytree(store, tmp_path / "results")
    readings = data.action_readings("smoke", [0, 1], root)
    assert list(readings["run_id"]) == [config.run_id]
    window = data.final_window(data.run_episodes(config, root), config.schedule.total_steps)
    row = readings.iloc[0]
    assert row["training_m"] == pytest.approx(window["distance_m"].mean(), abs=1e-3)
    for test, column in (
        (evaluation.SAMPLED_ACTION_TEST, "sampled_m"),
        (evaluation.MEAN_ACTION_TEST, "mean_action_m"),
    ):
        record = evaluation.walking_record(config, root, test, compute=False)  # recorded
        distances = [e["distance_m"] for e in record["per_episode"]]
        assert record["duration_s"] == 10.0
        assert row[column] == pytest.approx(np.mean(distances), abs=1e-3)
    (studied,) = data.study_data("smoke", [0], root).runs["success"]
    assert row["success"] == studied and pd.isna(row["tested_success"])


def test_group_curves_hold_each_terrains_complete_groups(smoke_store):
    root, config = smoke_store  # group 2 on flat ground, complete
    curves = data.group_curves((1, 2), ("flat", "slope_15"), "smoke", [config.seed], root)
    assert list(curves) == ["flat", "slope_15"]
    assert list(curves["flat"]) == [2] and curves["slope_15"] == {}
    curve = curves["flat"][2]
    assert curve.equals(data.training_curve([config], root))
    assert (curve["seeds"] == 1).all() and curve["step"].is_monotonic_increasing


def test_training_curves_leave_out_cut_episodes(smoke_store):
    root, config = smoke_store
    episodes = data.run_episodes(config, root)
    ended = episodes[episodes["termination_reason"] != "cut"]
    assert 0 < len(ended) < len(episodes)
    curve = data.training_curve([config], root, bins=1)
    assert curve["mean"].iloc[0] == pytest.approx(ended["return"].mean())


def _updated_run(tmp_path, selection: str, accepted: bool) -> RunFolder:
    """A run folder whose one update searched (best search episode 9.0 against a baseline of
    2.0) and, under ``paired``, looked again at the kept reference (-1) and two candidates."""
    folder = RunFolder(tmp_path / selection / str(accepted), "g2-flat-sac-s0-quick-0")
    folder.path.mkdir(parents=True)
    update = {"update": 1, "selection": selection, "accepted": accepted}
    update |= {"baseline_fitness": 2.0, "best_fitness": 9.0}
    write_json(folder.file(RunFolder.REFERENCES), [update])
    rows = [(1, "baseline", -1, 2.0), (1, "search", 0, 9.0), (1, "search", 1, 5.0)]
    rows += [(1, "reevaluation", c, f) for c, f in ((-1, 3.0), (-1, 4.0), (0, 6.0), (0, 7.0))]
    rows += [(1, "reevaluation", 1, f) for f in (5.0, 7.0)]
    columns = ("update", "phase", "candidate", "fitness")
    write_table(
        folder.file(RunFolder.CANDIDATES), [dict(zip(columns, r, strict=True)) for r in rows]
    )
    return folder


@pytest.mark.parametrize(
    ("selection", "accepted", "fitness"),
    [
        ("paired", True, 6.5),  # the accepted candidate's re-evaluation mean (the best mean)
        ("paired", False, 3.5),  # the kept reference's re-evaluation mean
        ("paper", True, 9.0),  # the best search episode that beat the baseline
        ("paper", False, 2.0),  # the baseline episode
    ],
)
def test_final_fitness_is_the_fitness_of_the_reference_in_force(
    tmp_path, selection, accepted, fitness
):
    assert data.final_fitness(_updated_run(tmp_path, selection, accepted)) == fitness


def test_the_runs_table_lists_each_complete_run_with_its_provenance_and_walking_test(smoke_store):
    from evogait.study import evaluation

    root, config = smoke_store  # group 2 on flat ground, complete; no other run
    untested = data.runs_table("smoke", (0, 1), root)
    assert list(untested["run_id"]) == [config.run_id]
    row = untested.iloc[0]
    commit = RunFolder(root, config.run_id).provenance()["sessions"][0]["commit"]
    assert row["trained_at"] == commit[:7] and row["seed"] == 0 and row["h_reading"] == "riser"
    assert row["final_reward"] == pytest.approx(data.final_reward(config, root), abs=1e-3)
    assert "test" not in untested  # no walking test recorded yet
    record = evaluation.walking_record(config, root, evaluation.RUN_WALKING_TEST)
    tested = data.runs_table("smoke", (0,), root).iloc[0]
    assert tested["test"] == "10 × 20 s" and tested["falls"] == record["falls"]
    low, high = (float(d) for d in tested["distance_m"].split("–"))
    distances = [e["distance_m"] for e in record["per_episode"]]
    assert (low, high) == (round(min(distances), 2), round(max(distances), 2))


def test_the_reward_ceiling_is_the_runs_own():
    config = make_run_config(2, "flat", 0, "quick")
    assert data.reward_ceiling(config) == pytest.approx(500 * (1.5 * 0.5 + 0.6))
    weights = RewardWeights(velocity=3.0, base_motion=0.2)
    reweighted = replace(config, env=replace(config.env, reward_weights=weights))
    assert data.reward_ceiling(reweighted) == pytest.approx(500 * (3.0 * 0.5 + 0.2))


def test_the_study_under_a_reading_adds_the_default_runs_where_h_shapes_nothing():
    read = [
        ("flat", "riser"),
        ("slope_20", "riser"),
        ("up_downslope", "riser"),
        ("up_downstairs", "riser"),
        ("up_downstairs", "flight"),
    ]
    runs = pd.DataFrame([{"group": 2, "terrain": t, "seed": 0, "h_reading": h} for t, h in read])
    flight = data.StudyData("quick", runs).of_h_reading("flight")
    assert list(flight.runs["terrain"]) == ["flat", "slope_20", "up_downstairs"]
    assert set(flight.runs["h_reading"]) == {"riser"}  # labelled so the judges select them
    assert flight.walks.empty and "h_reading" in flight.walks
    assert len(data.StudyData("quick", runs).of_h_reading("riser").runs) == 4


def test_fig5e_is_read_again_with_the_mean_action_of_every_complete_fig5_run(monkeypatch):
    complete = {(1, "flat", "riser", 0): 283.0, (2, "up_downstairs", "flight", 1): 220.0}
    monkeypatch.setattr(
        data,
        "final_reward",
        lambda c, root=None: complete.get((c.group, c.terrain, c.h_reading, c.seed)),
    )
    monkeypatch.setattr(data, "mean_action_reward", lambda c, root=None: 400.0 + c.group)
    table = data.mean_action_rewards("quick", [0, 1])
    keys = ["group", "terrain", "h_reading", "seed", "final_reward", "mean_action_reward"]
    assert table[keys].values.tolist() == [
        [1, "flat", "riser", 0, 283.0, 401.0],
        [2, "up_downstairs", "flight", 1, 220.0, 402.0],
    ]
    assert table["reward_ceiling"].tolist() == [675.0, 675.0]


def test_budget_pairs_set_each_run_trained_under_both_budgets_side_by_side(monkeypatch):
    quick, paper = (make_run_config(2, "upslope_downstairs", 0, p) for p in ("quick", "paper"))
    alone = make_run_config(1, "flat", 0, "quick")  # no paper twin: left out
    tables = {
        "quick": pd.DataFrame(
            [
                {"run_id": quick.run_id, "final_reward": 221.4, "late_rise": 0.03, "falls": 0},
                {"run_id": alone.run_id, "final_reward": 286.2, "late_rise": 0.01, "falls": 0},
            ]
        ),
        "paper": pd.DataFrame([{"run_id": paper.run_id, "final_reward": 300.0, "falls": 1}]),
    }
    monkeypatch.setattr(data, "runs_table", lambda profile, seeds, root=None: tables[profile])
    pairs = data.budget_pairs((0,))
    assert len(pairs) == 1
    row = pairs.iloc[0]
    assert (row["group"], row["terrain"], row["seed"]) == (2, "upslope_downstairs", 0)
    assert (row["quick_final_reward"], row["paper_final_reward"]) == (221.4, 300.0)
    assert (row["quick_falls"], row["paper_falls"]) == (0, 1)
    assert row["quick_late_rise"] == 0.03 and pd.isna(row["paper_late_rise"])  # not recorded


def test_table5_is_the_mean_over_the_seeds_each_algorithm_has(monkeypatch):
    """Table 5's row per algorithm: our means over the complete runs, read from the training
    episodes and from the mean action, beside the paper's value, rounded as the study's other
    tables are; an algorithm without runs is an empty cell."""
    rewards = {("ddpg", 0): 337.715573, ("ddpg", 2): 300.0, ("sac", 1): 370.123456}
    monkeypatch.setattr(
        data, "final_reward", lambda config, root=None: rewards.get((config.algorithm, config.seed))
    )
    returns = {("ddpg", 0): 460.0, ("ddpg", 2): 570.0004, ("sac", 1): 592.5}
    monkeypatch.setattr(
        data,
        "mean_action_reward",
        lambda config, root=None: returns.get((config.algorithm, config.seed)),
    )
    table = data.table5("quick", [0, 1, 2]).set_index("algorithm")
    assert table.loc["DDPG", "our_reward"] == 318.858
    assert table.loc["SAC", "our_reward"] == 370.123
    assert table.loc["DDPG", "our_mean_action_reward"] == 515.0
    assert table.loc["SAC", "our_mean_action_reward"] == 592.5
    assert pd.isna(table.loc["TD3", "our_reward"])
    assert pd.isna(table.loc["TD3", "our_mean_action_reward"])
    assert table["seeds"].to_dict() == {"DDPG": 2, "TD3": 0, "SAC": 1}
    assert table.loc["TD3", "paper_reward"] == 7.11
