"""``study.claims``: one judge per kind of claim on hand-made tables, the aggregates beside the
claims, and the claims table of a store."""

import numpy as np
import pandas as pd
import pytest

from evogait import paper
from evogait.learn.config import make_run_config
from evogait.learn.training import train
from evogait.paper import FIG5_TERRAINS
from evogait.store import RunFolder
from evogait.study import claims, data
from evogait.study.data import StudyData


def test_claims_on_an_empty_store_are_not_yet_run(tmp_path):
    table = claims.claims_table("quick", [0], tmp_path)
    flight = claims.h_reading_claims()
    assert len(table) == len(paper.CLAIMS) + len(flight)
    terrains = {c.key: c.terrains for c in flight}
    assert terrains == {
        "reference_gain_everywhere_hflight": paper.UPSTAIRS_TERRAINS,
        "group2_succeeds_complex_hflight": paper.UPSTAIRS_TERRAINS,
        "upstairs_costliest_hflight": ("flat", "slope_15", "slope_20", *paper.UPSTAIRS_TERRAINS),
    }
    assert list(table["h_reading"]) == ["riser"] * len(paper.CLAIMS) + ["flight"] * len(flight)
    assert set(table["verdict"]) == {"not yet run"}
    columns = {"claim", "where", "paper", "ours", "profile", "seeds", "verdict", "shown_in", "key"}
    columns |= {"h_reading", "aggregate", "interpretations", "second_reading", "still_learning"}
    assert columns == set(table)
    riser = slice(len(paper.CLAIMS))
    read_twice = [paper.claim(k).kind in claims.SECOND_READINGS for k in table["key"][riser]]
    assert table["second_reading"].notna().tolist()[riser] == read_twice
    second = table.set_index("key")["second_reading"]
    assert second["group2_succeeds_complex"] == "success read on the walking test — not yet run"
    assert second["algorithm_order"] == "reward read with the mean action — not yet run"
    assert second["reference_gain_flat"] == "reward read with the mean action — not yet run"
    assert table["still_learning"].isna().all()
    row = table.set_index("key").loc["observation_gain_flat"]
    assert row["shown_in"] == "figures/fig5b_quick.png;notebooks/05_training_rewards_quick.ipynb"
    assert row["interpretations"] == "8;38;40"


def test_claims_from_smoke_runs_are_labelled_not_a_result(tmp_path):
    for group in (1, 2):
        train(make_run_config(group, "flat", 0, "smoke"), root=tmp_path, progress=False)
    table = claims.claims_table("smoke", [0], tmp_path)
    row = table.set_index("key").loc["reference_gain_flat"]
    assert row["ours"] is not None and row["verdict"] == "smoke profile: not a result"
    episodes = RunFolder(tmp_path, make_run_config(2, "flat", 0, "smoke").run_id).episodes()
    late = episodes[(episodes["end_step"] > 0.8 * 300) & (episodes["termination_reason"] != "cut")]
    expected = late["return"].mean()  # interpretation 38, computed here from the episodes
    assert data.final_reward(make_run_config(2, "flat", 0, "smoke"), tmp_path) == pytest.approx(
        expected
    )
    assert f"{expected:.1f}" in row["ours"]
    assert data.final_reward(make_run_config(0, "flat", 0, "smoke"), tmp_path) is None


# -- verdict rules on hand-made tables (docs/claims.md) ----------------------------------------
def _run(group, terrain, seed, **values):
    return {
        "group": group,
        "terrain": terrain,
        "algorithm": "sac",
        "desired_speed_m_s": 0.5,
        "pushes": False,
        "seed": seed,
        "reward_ceiling": 675.0,
        "fitness_ceiling": 270.0,
        "success": False,
        "final_fitness": np.nan,
        "early_largest": "unexpected_contact",
        "late_top_two": "base_motion,velocity",
        **values,
    }


def _judge(key, runs=(), walks=(), parallel=None):
    data = StudyData("quick", pd.DataFrame(list(runs)), pd.DataFrame(list(walks)), parallel or {})
    return claims.judge(paper.claim(key), data)


def _read_twice(key, runs):
    """A claim's verdict on hand-made runs and its second reading (``claims.second_reading``)."""
    c, data = paper.claim(key), StudyData("quick", pd.DataFrame(list(runs)))
    return claims.judge(c, data)["verdict"], claims.second_reading(c, data)


def test_a_claim_names_the_runs_behind_it_still_learning_when_their_budget_ran_out():
    """``claims.still_learning``: the kinds of run its judge reads whose late rise (the mean over
    their seeds) reaches the minimum effect, with what differs from Fig. 5's runs."""
    runs = [_run(1, "up_downslope", s, late_rise=r) for s, r in enumerate((0.10, 0.12, 0.14))]
    runs += [_run(2, "up_downslope", s, late_rise=0.01) for s in range(3)]
    runs += [_run(2, "flat", s, late_rise=0.0) for s in range(3)]
    runs += [_run(2, "flat", s, algorithm="ddpg", late_rise=0.2) for s in range(3)]
    runs += [_run(2, "upslope_downstairs", s, late_rise=0.09) for s in range(3)]
    runs += [_run(2, "flat", s, desired_speed_m_s=2.5, late_rise=0.07) for s in range(3)]
    runs += [_run(2, "flat", s, pushes=True, late_rise=0.06) for s in range(3)]
    study = StudyData("quick", pd.DataFrame(runs))
    after = ": of the reward ceiling, over the last fifth of training"
    everywhere = claims.still_learning(paper.claim("reference_gain_everywhere"), study)
    rising = "group 1 on up_downslope +0.120 (3 seeds); group 2 on upslope_downstairs +0.090"
    assert everywhere == f"{rising} (3 seeds){after}"  # the kinds still rising most first
    assert claims.still_learning(paper.claim("reference_gain_flat"), study) is None
    order = claims.still_learning(paper.claim("algorithm_order"), study)
    assert order == f"group 2 on flat, DDPG +0.200 (3 seeds){after}"
    walks = claims.still_learning(paper.claim("walks_upslope_downstairs"), study)
    assert walks == f"group 2 on upslope_downstairs +0.090 (3 seeds){after}"
    speeds = claims.still_learning(paper.claim("speed_tracking"), study)
    assert speeds == f"group 2 on flat, 2.5 m/s +0.070 (3 seeds){after}"
    pushes = claims.still_learning(paper.claim("pushes_stabler"), study)
    assert pushes == f"group 2 on flat, with pushes +0.060 (3 seeds){after}"
    assert claims.still_learning(paper.claim("reward_constituents"), study) is None  # early shares


def _rewards(key_groups, terrain, new, old, **extra):
    g_new, g_old = key_groups
    return [_run(g_new, terrain, s, final_reward=v, **extra) for s, v in enumerate(new)] + [
        _run(g_old, terrain, s, final_reward=v, **extra) for s, v in enumerate(old)
    ]


@pytest.mark.parametrize(
    ("new", "old", "verdict"),
    [
        ([300, 310, 305], [150, 160, 155], "reproduced"),  # +97 %, paper +67 %
        ([90, 95, 93], [-30, -33, -31], "reproduced"),  # baseline near 0: no relative gain
        ([200, 201, 202], [160, 161, 162], "partly"),  # +0.06 of the ceiling, but +25 % < 33 %
        ([150, 170, 140], [160, 150, 150], "not reproduced"),
        ([100, 101, 102], [200, 201, 202], "contradicted"),
        ([300], [150], "reproduced (1 seed: indicative)"),
    ],
)
def test_reward_gain_is_paired_over_seeds_against_the_ceiling(new, old, verdict):
    row = _judge("observation_gain_flat", _rewards((1, 0), "flat", new, old))
    assert row["verdict"] == verdict
    assert row["seeds"] == len(new)


def test_a_gain_over_a_baseline_near_zero_does_not_explode():
    row = _judge("observation_gain_flat", _rewards((1, 0), "flat", [10.0, 11.0, 12.0], [1, 1, 1]))
    assert row["verdict"] == "partly"  # +0.015 of the ceiling: ten times the reward, little gain
    assert "relative gain undefined" in row["ours"]


def test_reward_gain_on_every_terrain_is_incomplete_until_each_is_run():
    runs = _rewards((2, 1), "flat", [300, 310, 305], [150, 160, 155])
    assert _judge("reference_gain_everywhere", runs)["verdict"].startswith("incomplete: 6 of 7")
    everywhere = [r for t in FIG5_TERRAINS for r in _rewards((2, 1), t, [300] * 3, [100] * 3)]
    assert _judge("reference_gain_everywhere", everywhere)["verdict"] == "reproduced"
    one_seed_on_flat = [r for r in everywhere if r["terrain"] != "flat" or r["seed"] == 0]
    row = _judge("reference_gain_everywhere", one_seed_on_flat)
    assert row["verdict"] == "reproduced (1 seed: indicative)" and row["seeds"] == 1


def test_a_reward_gain_is_read_again_on_the_mean_action_return():
    """Sampling its actions group 2 ends 30 % above group 1, short of the paper's +147 %;
    taking their mean it ends 160 % above: the size depends on the reading."""
    runs = [
        _run(g, "flat", s, final_reward=trained + s, mean_action_reward=mean + s)
        for g, trained, mean in ((2, 370, 600), (1, 285, 230))
        for s in range(3)
    ]
    verdict, second = _read_twice("reference_gain_flat", runs)
    assert verdict == "partly"
    assert second.startswith("reward read with the mean action — reproduced: flat: 601.0 vs 231.0")
    assert second.endswith("+160% (paper +147%)")


@pytest.mark.parametrize(
    ("successes", "verdict"),
    [
        ({t: [True] * 3 for t in paper.COMPLEX_TERRAINS}, "reproduced"),
        ({t: [False] * 3 for t in paper.COMPLEX_TERRAINS}, "contradicted"),
        ({t: [True, False, True] for t in paper.COMPLEX_TERRAINS}, "partly"),
        ({"up_downstairs": [True] * 3}, "incomplete: 5 of 6 parts not yet run"),
    ],
)
def test_success_on_every_complex_terrain(successes, verdict):
    runs = [_run(2, t, s, success=v) for t, vs in successes.items() for s, v in enumerate(vs)]
    assert _judge("group2_succeeds_complex", runs)["verdict"] == verdict


def test_success_is_read_again_on_the_walking_test_of_each_run_tested():
    """Trained to succeed in the training episodes, the policy falls in its walking test on
    every complex terrain: the two readings disagree; a run not yet tested is left out."""
    runs = [
        _run(2, t, s, success=True, tested_success=False)
        for t in paper.COMPLEX_TERRAINS
        for s in range(3)
    ]
    runs[-1]["tested_success"] = None
    verdict, tested = _read_twice("group2_succeeds_complex", runs)
    assert verdict == "reproduced"
    assert tested.startswith(
        "success read on the walking test — contradicted (2 seeds: indicative): slope_15: 0/3"
    )
    assert tested.endswith("upstairs_downslope: 0/2 seeds succeed")
    study = StudyData("quick", pd.DataFrame(runs))
    assert claims.second_reading(paper.claim("walks_upslope_downstairs"), study) is None


def test_a_claimed_failure_is_reproduced_by_failing():
    runs = [_run(0, t, s, success=False) for t in paper.COMPLEX_TERRAINS for s in range(3)]
    assert _judge("group0_fails_complex", runs)["verdict"] == "reproduced"
    runs = [_run(0, "flat", s, success=True) for s in range(3)]
    assert _judge("group0_walks_on_flat", runs)["verdict"] == "reproduced"


@pytest.mark.parametrize(
    ("uniform", "ga", "verdict"),
    [
        ([False] * 3, [True] * 3, "reproduced"),
        ([False] * 3, [False] * 3, "partly"),  # both fail: the failure alone is not the claim
        ([True] * 3, [True] * 3, "contradicted"),
        ([True, False, False], [True] * 3, "partly"),
        ([False] * 3, [], "incomplete: 1 of 1 parts not yet run"),
    ],
)
def test_uniform_updates_fail_where_the_ga_succeeds(uniform, ga, verdict):
    runs = [_run(3, "up_downslope", s, success=v) for s, v in enumerate(uniform)]
    runs += [_run(2, "up_downslope", s, success=v) for s, v in enumerate(ga)]
    assert _judge("uniform_fails_up_downslope", runs)["verdict"] == verdict


@pytest.mark.parametrize(
    ("ga", "uniform", "verdict"),
    [
        ([120, 125, 130], [60, 62, 64], "reproduced"),
        ([60, 62, 64], [120, 125, 130], "contradicted"),
        ([100, 90, 110], [100, 105, 95], "not reproduced"),
        ([64, 66, 68], [60, 62, 64], "partly"),  # +4 every seed: 0.015 of the ceiling 270
    ],
)
def test_ga_fitness_beats_uniform_updates(ga, uniform, verdict):
    runs = []
    for t in ("flat", "up_downslope"):
        runs += [_run(2, t, s, final_fitness=v, final_reward=0.0) for s, v in enumerate(ga)]
        runs += [_run(3, t, s, final_fitness=v, final_reward=0.0) for s, v in enumerate(uniform)]
    assert _judge("ga_fitness_vs_uniform", runs)["verdict"] == verdict
    flat_only = [r for r in runs if r["terrain"] == "flat"]
    assert _judge("ga_fitness_vs_uniform", flat_only)["verdict"].startswith("incomplete: 1 of 2")


@pytest.mark.parametrize(
    ("won_by_5", "won_by_0", "verdict"),
    [
        (5, 1, "reproduced"),
        (2, 2, "not reproduced"),
        (1, 4, "contradicted"),
    ],
)
def test_success_count_compares_terrains_won_per_seed(won_by_5, won_by_0, verdict):
    runs = [
        _run(g, t, s, success=i < won)
        for g, won in ((5, won_by_5), (0, won_by_0))
        for i, t in enumerate(FIG5_TERRAINS)
        for s in range(3)
    ]
    assert _judge("ga_helps_37d", runs)["verdict"] == verdict
    assert _judge("ga_helps_37d", runs[1:])["seeds"] == 2  # seed 0 of group 5 lacks a terrain


def test_one_terrain_gained_in_every_seed_is_the_minimum_effect_exactly():
    runs = [
        _run(g, t, s, success=i < won)
        for g, won in ((5, 2), (0, 1))
        for i, t in enumerate(FIG5_TERRAINS)
        for s in range(6)
    ]
    assert _judge("ga_helps_37d", runs)["verdict"] == "reproduced"


def _walk(terrain="flat", speed=0.5, pushes=False, test_pushes=False, seed=0, episode=0, **m):
    return {
        "group": 2,
        "terrain": terrain,
        "algorithm": "sac",
        "desired_speed_m_s": speed,
        "pushes": pushes,
        "seed": seed,
        "test_pushes": test_pushes,
        "episode": episode,
        "fell": False,
        "average_speed_m_s": speed,
        "mean_power_w": 100.0,
        "mean_wsm_m": 0.04,
        "steps_climbed": 0,
        "steps_descended": 0,
        "slopes_climbed": 0,
        "slopes_descended": 0,
        **m,
    }


def _episodes(n=10, noise=0.01, **kw):
    """``n`` walking episodes whose measures vary by a small relative ``noise``."""
    jitter = 1 + noise * np.sin(np.arange(n))
    rows = []
    for i in range(n):
        row = _walk(episode=i, **kw)
        for k in ("mean_power_w", "mean_wsm_m", "average_speed_m_s"):
            row[k] = row[k] * jitter[i]
        rows.append(row)
    return rows


@pytest.mark.parametrize(
    ("speeds", "verdict"),
    [
        ({0.5: 0.55, 1.5: 1.6, 2.5: 2.4}, "reproduced (1 seed: indicative)"),
        ({0.5: 0.55, 1.5: 1.0, 2.5: 2.4}, "partly (1 seed: indicative)"),
        ({0.5: 0.2, 1.5: 0.5, 2.5: 0.9}, "contradicted (1 seed: indicative)"),
        ({0.5: 0.55}, "incomplete: 2 of 3 parts not yet run"),
    ],
)
def test_speed_tracking_against_the_paper_speeds(speeds, verdict):
    walks = [w for v, s in speeds.items() for w in _episodes(speed=v, average_speed_m_s=s / v)]
    for w in walks:  # _episodes scales the given speed: undo it to get s per episode
        w["average_speed_m_s"] *= w["desired_speed_m_s"]
    assert _judge("speed_tracking", walks=walks)["verdict"] == verdict


@pytest.mark.parametrize(
    ("powers", "verdict"),
    [
        ((100, 200, 300), "reproduced"),
        ((100, 200, 190), "partly"),
        ((300, 200, 100), "contradicted"),
        ((100, 100, 100), "not reproduced"),
        ((100, 101, 102), "partly"),  # a steady rise, but below RELATIVE_EFFECT
        ((100, 200), "incomplete"),
    ],
)
def test_power_rises_with_speed_paired_over_episodes(powers, verdict):
    if len(powers) < 3:  # the 2.5 m/s run not yet tested
        verdict = "incomplete: 1 of 2 parts not yet run"
    walks = [
        w
        for v, p in zip(paper.AVERAGE_SPEEDS_M_S, powers, strict=False)
        for s in range(3)
        for w in _episodes(speed=v, seed=s, mean_power_w=p)
    ]
    assert _judge("power_rises_with_speed", walks=walks)["verdict"] == verdict


def test_a_speed_whose_every_episode_fell_still_counts_its_seeds():
    walks = [
        w
        for v, p in zip(paper.AVERAGE_SPEEDS_M_S, (100, 200, 300), strict=True)
        for s in range(3)
        for w in _episodes(speed=v, seed=s, mean_power_w=p, fell=v > 2)
    ]
    assert _judge("power_rises_with_speed", walks=walks)["verdict"] == "partly"


@pytest.mark.parametrize(
    ("wsm", "power", "verdict"),
    [
        (0.03, 110.0, "reproduced (1 seed: indicative)"),
        (0.03, 150.0, "partly (1 seed: indicative)"),  # stabler at +50 % power
        (0.05, 100.0, "contradicted (1 seed: indicative)"),
        (0.0402, 100.0, "not reproduced (1 seed: indicative)"),
    ],
)
def test_push_claim_compares_both_policies_under_the_same_pushes(wsm, power, verdict):
    walks = _episodes(pushes=False, test_pushes=True)
    walks += _episodes(pushes=True, test_pushes=True, mean_wsm_m=wsm / 0.04, mean_power_w=power)
    for w in walks:
        w["mean_wsm_m"] *= 0.04 if w["pushes"] else 1.0
        w["mean_power_w"] *= 1.0 if w["pushes"] else 1.0
    row = _judge("pushes_stabler", walks=walks)
    assert row["verdict"] == verdict
    assert "falls 0 vs 0 of 10" in row["ours"]


def test_push_claim_reads_power_over_the_episodes_it_reads_wsm_over():
    walks = _episodes(pushes=False, test_pushes=True)
    walks += _episodes(pushes=True, test_pushes=True, mean_wsm_m=0.03)
    walks[-1] |= {"fell": True, "mean_power_w": 2000.0}  # a fall's transient, left out of both
    row = _judge("pushes_stabler", walks=walks)
    assert row["verdict"] == "reproduced (1 seed: indicative)"
    assert "falls 1 vs 0 of 10" in row["ours"]


@pytest.mark.parametrize(
    ("through", "falls", "verdict"),
    [(9, 1, "reproduced"), (5, 0, "partly"), (0, 10, "contradicted")],
)
def test_walking_through_the_combined_terrain(through, falls, verdict):
    walks = [
        _walk(
            "upslope_downstairs",
            seed=i % 3,
            episode=i,
            fell=i >= 10 - falls,
            slopes_climbed=1,
            steps_descended=3 if i < through else 0,
        )
        for i in range(10)
    ]
    assert _judge("walks_upslope_downstairs", walks=walks)["verdict"] == verdict


def _terrain_walks(power, wsm, fell=()):
    return [
        w
        for t in FIG5_TERRAINS
        for w in _episodes(terrain=t, mean_power_w=power.get(t, 100.0), fell=t in fell)
        for w in [{**w, "mean_wsm_m": w["mean_wsm_m"] * wsm.get(t, 1.0)}]
    ]


@pytest.mark.parametrize(
    ("power", "wsm", "fell", "verdict"),
    [
        ({"up_downstairs": 300}, {"upstairs_downslope": 2.0}, (), "reproduced"),
        ({"up_downstairs": 300}, {"flat": 2.0}, (), "partly"),
        ({"flat": 300}, {"slope_20": 2.0}, (), "contradicted"),
        # the highest power and WSM come from a fall: left out, nothing upstairs is left
        (
            {"up_downstairs": 900, "upstairs_downslope": 900},
            {"up_downstairs": 9.0, "upstairs_downslope": 9.0},
            ("up_downstairs", "upstairs_downslope"),
            "not reproduced (1 seed: indicative)",
        ),
    ],
)
def test_upstairs_costliest_leaves_out_falls(power, wsm, fell, verdict):
    row = _judge("upstairs_costliest", walks=_terrain_walks(power, wsm, fell))
    assert row["verdict"].split(" (")[0] == verdict.split(" (")[0]
    if fell:
        assert "left out (falls): up_downstairs, upstairs_downslope" in row["ours"]


def test_upstairs_costliest_keeps_a_terrain_with_falls_in_half_its_episodes():
    walks = _terrain_walks({"up_downstairs": 300}, {"up_downstairs": 2.0})
    for w in walks:
        if w["terrain"] == "up_downstairs" and w["episode"] < 5:
            w["fell"] = True
    row = _judge("upstairs_costliest", walks=walks)
    assert row["verdict"].startswith("reproduced") and "left out" not in row["ours"]


def test_upstairs_costliest_counts_the_seeds_of_the_terrains_it_compares():
    walks = _terrain_walks({"up_downstairs": 300}, {"up_downstairs": 2.0})
    walks += [
        {**w, "seed": s}
        for s in (1, 2)
        for w in _terrain_walks({"up_downstairs": 300}, {"up_downstairs": 2.0})
        if w["terrain"] != "up_downstairs"
    ]
    row = _judge("upstairs_costliest", walks=walks)
    assert row["verdict"] == "reproduced (1 seed: indicative)"


def test_upstairs_costliest_compares_the_terrains_over_the_seeds_tested_on_all():
    walks = _terrain_walks({"up_downstairs": 300}, {"up_downstairs": 2.0})
    walks += [  # seed 1: the 20° slope costs the most, but upstairs waits for its test
        {**w, "seed": 1}
        for w in _terrain_walks({"slope_20": 900}, {"slope_20": 9.0})
        if w["terrain"] not in paper.UPSTAIRS_TERRAINS
    ]
    row = _judge("upstairs_costliest", walks=walks)
    assert row["verdict"] == "reproduced (1 seed: indicative)"
    assert row["ours"].startswith("power: up_downstairs 301 vs")
    assert "seed 1 not yet tested on every terrain" in row["ours"]


def test_upstairs_costliest_waits_for_every_terrain():
    walks = [w for w in _terrain_walks({}, {}) if w["terrain"] != "slope_20"]
    row = _judge("upstairs_costliest", walks=walks)
    assert row["verdict"] == "incomplete: 2 of 2 parts not yet run"
    assert "1 of 7 terrains not yet tested" in row["ours"]


def test_upstairs_costliest_under_the_flight_reading_meets_flat_ground_and_the_slopes():
    """Under h read as a flight's rise the stairs' walks are set against those of the terrains
    h does not shape, trained under either reading; the terrains h shapes but the study trains
    under the riser reading only (up-downslope here, the costliest) stay out."""
    riser = [
        {**w, "h_reading": "riser"}
        for w in _terrain_walks({"up_downslope": 900}, {"up_downslope": 9.0})
    ]
    flight = [
        {**w, "h_reading": "flight"}
        for w in _terrain_walks({"up_downstairs": 300}, {"upstairs_downslope": 2.0})
        if w["terrain"] in paper.UPSTAIRS_TERRAINS
    ]
    data = StudyData("quick", pd.DataFrame(), pd.DataFrame(riser + flight))
    under_flight = {c.key: c for c in claims.h_reading_claims()}["upstairs_costliest_hflight"]
    row = claims.judge(under_flight, data.of_h_reading("flight"))
    assert row["verdict"] == "reproduced (1 seed: indicative)"
    assert (
        row["ours"].startswith("power: up_downstairs 301 vs flat")
        and "up_downslope" not in row["ours"]
    )
    assert claims.judge(paper.claim("upstairs_costliest"), data)["verdict"].startswith(
        "contradicted"
    )


@pytest.mark.parametrize(
    ("rewards", "verdict"),
    [
        ({"sac": 500, "ddpg": 300, "td3": 10}, "reproduced"),
        ({"sac": 500, "ddpg": 10, "td3": 300}, "partly"),
        ({"sac": 10, "ddpg": 300, "td3": 500}, "contradicted"),
        ({"sac": 300, "ddpg": 300, "td3": 300}, "not reproduced"),
        ({"sac": 500, "ddpg": 300}, "incomplete: 1 of 2 parts not yet run"),
    ],
)
def test_algorithm_order(rewards, verdict):
    runs = [
        _run(2, "flat", s, algorithm=a, final_reward=r + s)
        for a, r in rewards.items()
        for s in range(3)
    ]
    assert _judge("algorithm_order", runs)["verdict"] == verdict


def test_a_gain_with_one_side_run_names_the_side_it_waits_for():
    """Group 2's runs are in and group 1's are not: the claim is incomplete, not "not yet
    run", and says which group it waits for; so does Table 5's order with SAC's runs alone."""
    row = _judge("reference_gain_flat", [_run(2, "flat", s, final_reward=300.0) for s in range(3)])
    assert row["verdict"] == "incomplete: 1 of 1 parts not yet run"
    assert row["ours"] == "flat: group 1 not yet run"
    sac = [_run(2, "flat", s, final_reward=500.0) for s in range(3)]
    row = _judge("algorithm_order", sac)
    assert row["verdict"] == "incomplete: 2 of 2 parts not yet run"
    assert row["ours"] == "SAC > DDPG: DDPG not yet run"
    other_seed = [*sac, _run(2, "flat", 5, algorithm="ddpg", final_reward=300.0)]
    assert _judge("algorithm_order", other_seed)["ours"].startswith(
        "SAC > DDPG: no seed with both sides' final_reward"
    )


def test_the_algorithm_order_is_read_again_on_the_mean_action_return():
    """SAC's training episodes sample its actions and lose to DDPG's and TD3's; taking each
    final policy's mean action SAC comes first: the two readings disagree. A run whose
    mean-action test is not recorded is left out of the second reading."""
    trained = {"sac": 370, "ddpg": 450, "td3": 560}
    mean_action = {"sac": 590, "ddpg": 470, "td3": 300}
    runs = [
        _run(2, "flat", s, algorithm=a, final_reward=r + s, mean_action_reward=mean_action[a] + s)
        for a, r in trained.items()
        for s in range(3)
    ]
    runs[-1]["mean_action_reward"] = None
    verdict, second = _read_twice("algorithm_order", runs)
    assert verdict == "contradicted"
    assert second.startswith("reward read with the mean action — reproduced (2 seeds: indicative)")
    assert "SAC > DDPG: 591.0 vs 471.0; gain ÷ ceiling 675: +0.178" in second
    assert second.endswith("DDPG > TD3: 470.5 vs 300.5; gain ÷ ceiling 675: +0.252, n=2")


@pytest.mark.parametrize(
    ("ratios", "verdict"),
    [
        ({"flat": 0.5, "upslope_downstairs": 0.45}, "reproduced"),
        ({"flat": 0.5, "upslope_downstairs": 0.8}, "partly"),
        ({"flat": 1.0, "upslope_downstairs": 0.97}, "contradicted"),
        ({"flat": 0.5}, "incomplete: 1 of 2 parts not yet run"),
    ],
)
def test_parallel_speedup(ratios, verdict):
    measured = {
        t: {"single_s": 100.0, "parallel_s": 100.0 * r, "agents": 2, "seeds": 3}
        for t, r in ratios.items()
    }
    assert _judge("parallel_halves_time", parallel=measured)["verdict"] == verdict


def test_a_parallel_measurement_whose_agents_shared_one_stream_says_so():
    measured = {"single_s": 100.0, "parallel_s": 55.0, "agents": 2, "seeds": 1}
    row = _judge(
        "parallel_halves_time", parallel={"flat": {**measured, "independent_agents": False}}
    )
    assert "repeated one stream of experience" in row["ours"]
    assert "repeated" not in _judge("parallel_halves_time", parallel={"flat": measured})["ours"]


def test_a_parallel_measurement_names_its_seed_where_recorded():
    measured = {"single_s": 100.0, "parallel_s": 55.0, "agents": 2, "seeds": 1}
    named = _judge("parallel_halves_time", parallel={"flat": {**measured, "seed": 2}})["ours"]
    assert named.startswith("flat (seed 2): 2 agents take 0.55")
    assert _judge("parallel_halves_time", parallel={"flat": measured})["ours"].startswith("flat: ")


@pytest.mark.parametrize(
    ("early", "verdict"),
    [
        (["unexpected_contact"] * 3, "reproduced"),
        (["unexpected_contact", "energy", "unexpected_contact"], "partly"),
        (["energy"] * 3, "not reproduced"),
    ],
)
def test_reward_constituents_over_seeds(early, verdict):
    runs = [
        _run(2, t, s, early_largest=e, final_reward=0.0)
        for t in ("flat", "upslope_downstairs")
        for s, e in enumerate(early)
    ]
    assert _judge("reward_constituents", runs)["verdict"] == verdict


def test_every_kind_of_claim_has_a_judge_and_every_claim_a_known_kind_and_section():
    assert set(claims.JUDGES) == set(paper.CLAIM_KINDS)
    assert len({c.key for c in paper.CLAIMS}) == len(paper.CLAIMS)
    with pytest.raises(ValueError, match="unknown kind"):
        paper.Claim("x", "x", "§4.2", "x", "guess")
    with pytest.raises(ValueError, match=r"'§3, Fig. 2' names no section of \['§4.2'"):
        paper.Claim("x", "x", "§3, Fig. 2", "x", "success")
    assert {c.section for c in paper.CLAIMS} == set(paper.RESULT_SECTIONS)
    assert paper.claim("group2_succeeds_complex").section == "§4.3"  # "§4.3, §6, Fig. 5(c)"
    with pytest.raises(KeyError, match="observation_gain_flat"):
        paper.claim("nonexistent")


def test_the_claims_command_prints_every_claim_and_writes_nothing(tmp_path, capsys):
    from evogait.__main__ import main

    assert main(["claims", "--profile", "quick", "--results", str(tmp_path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == len(paper.CLAIMS) + len(claims.h_reading_claims())
    assert all(line.startswith("not yet run") for line in lines)
    assert list(tmp_path.iterdir()) == []


def test_aggregates_over_the_fig5_terrains_from_a_runs_table():
    runs = [
        _run(g, t, s, final_reward=reward * 100.0, reward_ceiling=100.0)
        for s in range(3)
        for t in FIG5_TERRAINS
        for g, reward in ((0, 0.1), (1, 0.2), (2, 0.5), (5, 0.3))
    ]
    runs.append(_run(2, "flat", 3, final_reward=90.0, reward_ceiling=100.0))  # seed 3: flat only
    data = StudyData("quick", pd.DataFrame(runs))
    assert claims.normalised_scores(data.runs, 2, FIG5_TERRAINS).shape == (3, 7)
    table = claims.aggregates(data).set_index(["metric", "groups"])
    assert table.loc[("IQM", "2"), "value"] == pytest.approx(0.5)
    assert table.loc[("P(improvement)", "2 over 1"), "value"] == 1.0
    assert table.loc[("P(improvement)", "5 over 0"), "seeds"] == 3
    notes = claims.aggregate_notes(claims.aggregates(data))
    assert notes["reference_gain_everywhere"].startswith("P(group 2 > group 1) = 1.00 [1.00, 1.00]")
    two_seeds = StudyData("quick", data.runs[data.runs["seed"] < 2])
    note = claims.aggregate_notes(claims.aggregates(two_seeds))["reference_gain_everywhere"]
    assert "(no interval below 3 seeds)" in note and "nan" not in note
