"""Study-level analysis: final reward, success, bootstrap intervals, the claims table."""

import json

import numpy as np
import pandas as pd
import pytest

from evogait import analysis
from evogait.experiments import FIG5_TERRAINS, make_run_config
from evogait.store import RunFolder
from evogait.training import train


def test_bootstrap_interval_brackets_the_mean():
    values = np.random.default_rng(0).normal(10.0, 1.0, 50)
    low, high = analysis.bootstrap_interval(values)
    assert low < values.mean() < high and high - low < 1.0
    assert np.isnan(analysis.bootstrap_interval(np.array([1.0]))).all()


def test_final_window_keeps_late_uncut_episodes():
    episodes = pd.DataFrame(
        {
            "end_step": [100, 850, 900, 1000],
            "termination_reason": ["timeout", "cut", "fall", "timeout"],
            "return": [1.0, 2.0, 3.0, 4.0],
        }
    )
    window = analysis.final_window(episodes, total_steps=1000)
    assert list(window["return"]) == [3.0, 4.0]


def test_claims_on_an_empty_store_are_not_yet_run(tmp_path):
    table = analysis.claims_table("quick", [0], tmp_path)
    assert len(table) >= 15
    assert set(table["verdict"]) == {"not yet run"}
    assert {"claim", "where", "paper", "ours", "profile", "seeds", "verdict"} == set(table)


def test_claims_from_smoke_runs_are_labelled_not_a_result(tmp_path):
    for group in (1, 2):
        train(make_run_config(group, "flat", 0, "smoke"), root=tmp_path, progress=False)
    table = analysis.claims_table("smoke", [0], tmp_path)
    row = table[table["where"] == "§4.3"].iloc[0]
    assert row["ours"] is not None and row["verdict"] == "smoke profile: not a result"
    episodes = RunFolder(tmp_path, make_run_config(2, "flat", 0, "smoke").run_id).episodes()
    late = episodes[(episodes["end_step"] > 0.8 * 300) & (episodes["termination_reason"] != "cut")]
    expected = late["return"].mean()  # interpretation 38, computed here from the episodes
    assert analysis.final_reward(make_run_config(2, "flat", 0, "smoke"), tmp_path) == pytest.approx(
        expected
    )
    assert f"{expected:.1f}" in row["ours"]
    assert analysis.final_reward(make_run_config(0, "flat", 0, "smoke"), tmp_path) is None


def _walking_claims(tmp_path, numbers: dict) -> pd.DataFrame:
    """The claims table's §4.6 and Figs. 8-9 rows, from a hand-written walking table."""
    path = analysis.walking_table_path("quick", tmp_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(numbers))
    table = analysis.claims_table("quick", [0], tmp_path)
    return table[table["where"].str.startswith(("§4.6", "Figs. 8-9"))].set_index("claim")


def _pushed(wsm_m: float, power_w: float, falls: int = 0) -> dict:
    return {"mean_wsm_m": wsm_m, "mean_power_w": power_w, "falls": falls, "episodes": 10}


@pytest.mark.parametrize(
    ("trained_with", "verdict"),
    [
        (_pushed(0.03, 110.0), "reproduced"),  # stabler, power +10 %
        (_pushed(0.03, 150.0), "partly"),  # stabler, power +50 %
        (_pushed(0.05, 100.0), "not reproduced"),  # less stable
    ],
)
def test_push_claim_compares_both_policies_under_the_same_pushes(tmp_path, trained_with, verdict):
    rows = _walking_claims(
        tmp_path, {"push_test": {"0.5": _pushed(0.04, 100.0, 2), "pushes": trained_with}}
    )
    row = rows.loc["Training with pushes gives a smaller WSM under pushes at similar power"]
    assert row["verdict"] == verdict
    assert "falls 0 vs 2 of 10" in row["ours"]


def test_speed_trends_and_the_terrain_claim_wait_for_all_their_runs(tmp_path):
    some = {t: 100.0 for t in ("flat", "upslope_downstairs")}
    every = {t: 100.0 for t in FIG5_TERRAINS} | {"up_downstairs": 300.0}
    rows = _walking_claims(
        tmp_path,
        {
            "mean_power_w": {"0.5": 100.0, "1.5": 300.0, "2.5": 600.0},
            "mean_wsm_m": {"0.5": 0.04, "1.5": 0.03},
            "terrain_mean_power_w": some,
            "terrain_mean_wsm_m": some,
        },
    )
    assert rows.loc["Power rises with speed", "verdict"] == "reproduced"
    assert rows.loc["Stability falls with speed (WSM rises)", "verdict"] == "not yet run"
    terrain = rows.loc["Upstairs is the costliest terrain (power and WSM)"]
    assert terrain["verdict"] == "incomplete: some runs missing"
    assert "2 of 7 terrains" in terrain["ours"]

    rows = _walking_claims(
        tmp_path,
        {
            "terrain_mean_power_w": every,
            "terrain_mean_wsm_m": {**every, "flat": 999.0},
            "terrain_measures": {t: {"fell": t == "up_downstairs"} for t in FIG5_TERRAINS},
        },
    )
    terrain = rows.loc["Upstairs is the costliest terrain (power and WSM)"]
    assert terrain["verdict"] == "partly"  # power is largest upstairs, the WSM on flat ground
    assert terrain["ours"].startswith("largest power: up_downstairs (300 W); largest WSM: flat")
    assert terrain["ours"].endswith("; fell within the test: up_downstairs")
