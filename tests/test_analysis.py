"""Study-level analysis: final reward, success, bootstrap intervals, the claims table."""

import numpy as np
import pandas as pd
import pytest

from evogait import analysis
from evogait.experiments import make_run_config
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
    assert analysis.final_reward(make_run_config(2, "flat", 0, "smoke"), tmp_path) == pytest.approx(
        float(row["ours"].split("(")[1].split(" vs")[0]), abs=0.05
    )
    assert analysis.final_reward(make_run_config(0, "flat", 0, "smoke"), tmp_path) is None
