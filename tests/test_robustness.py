"""The robustness map (``study.robustness``): its factors, its plan within a budget, its cells
recorded in the store, the limits each policy survives, and its heat map."""

import shutil

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from evogait.learn.config import make_run_config
from evogait.sim.env import EnvConfig
from evogait.store import RunFolder, write_json
from evogait.study import plots, robustness
from evogait.study.robustness import FACTORS, factor

pytestmark = pytest.mark.usefixtures("close_figures")


def test_every_level_of_every_factor_is_a_valid_environment():
    for f in FACTORS:
        for level in f.levels:
            EnvConfig().varied(**dict(f.conditions(level)))
    assert dict(factor("slope").conditions(20)) == {"terrain": "slope_20"}
    assert dict(factor("riser").conditions(0.2)) == {"terrain": "stairs_up", "riser_m": 0.2}
    push = dict(factor("push").conditions(150))
    assert push == {"pushes": True, "push_direction": "lateral", "push_force_range_n": (150, 150)}
    with pytest.raises(ValueError, match="unknown factor 'gravity'; choose one of"):
        factor("gravity")


def test_the_default_plan_gives_flat_policies_every_factor_and_the_others_their_terrains():
    configs = [make_run_config(g, t, 0, "quick") for t in ("up_downstairs", "flat") for g in (1, 2)]
    kept, left = robustness.plan(configs)
    flat = [f.name for c, f in kept if c.terrain == "flat" and c.group == 2]
    assert flat == list(robustness.FACTOR_NAMES)
    assert [f.name for c, f in kept if c.terrain == "up_downstairs"] == ["riser", "riser"]
    assert kept[0][0].terrain == "flat" and left == []
    bounded, left = robustness.plan(configs, budget_episodes=100, episodes=10)
    assert robustness.cost_s(bounded, 10, 1.0) <= 100 and left
    assert len(robustness.plan(configs, full=True)[0]) == 4 * len(FACTORS)


def test_the_map_takes_each_stored_policy_of_groups_1_and_2_under_both_readings_of_h(
    smoke_store, tmp_path
):
    store, config = smoke_store  # group 2 on flat ground, complete
    root = shutil.copytree(store, tmp_path / "results")
    flight = make_run_config(1, "up_downstairs", 0, "smoke", h_reading="flight")
    assert robustness.policies("smoke", [0], root) == [config]
    shutil.copytree(RunFolder(root, config.run_id).path, RunFolder(root, flight.run_id).path)
    write_json(RunFolder(root, flight.run_id).file(RunFolder.CONFIG), flight.to_dict())
    assert robustness.policies("smoke", [0], root) == [config, flight]
    kept, _ = robustness.plan(robustness.policies("smoke", [0], root))
    assert [f.name for c, f in kept if c.h_reading == "flight"] == ["riser"]


def test_survival_limits_stop_at_the_first_level_not_survived():
    table = pd.DataFrame(
        {
            "run_id": ["a"] * 5 + ["b"],
            "factor": ["slope"] * 5 + ["friction"],
            "label": ["slope"] * 5 + ["friction"],
            "level": [5, 10, 15, 20, 25, 1.2],
            "survival": [1.0, 0.9, 0.5, 0.9, 0.0, 0.7],
            "mean_distance_m": [12.0, 9.0, 4.0, 3.0, 1.0, 2.0],
        }
    )
    limits = robustness.survival_limits(table).set_index("run_id")
    assert limits.loc["a", "survived_up_to"] == 10  # 20 passes, but 15 did not
    assert limits.loc["a", "distance_there_m"] == 9.0  # how far it walked at 10°
    assert pd.isna(limits.loc["b", "survived_up_to"])  # not even the mildest level
    assert pd.isna(limits.loc["b", "distance_there_m"])


def test_cells_are_recorded_in_the_store_and_read_back(smoke_store):
    root, config = smoke_store
    pairs = [(config, factor("friction")), (config, factor("push"))]
    table = robustness.robustness_map(pairs, episodes=2, duration_s=0.4, root=root)
    assert list(table["factor"]) == ["friction"] * 4 + ["push"] * 5
    assert set(table["episodes"]) == {2} and table["survival"].between(0, 1).all()
    again = robustness.robustness_map(pairs, episodes=2, duration_s=0.4, root=root, compute=False)
    pd.testing.assert_frame_equal(table, again)
    other = robustness.robustness_map(pairs, episodes=3, duration_s=0.4, root=root, compute=False)
    assert other.empty  # a cell of other settings is not recorded


def test_the_heat_map_draws_a_row_per_factor_and_names_each_level():
    cells = pd.DataFrame(
        {
            "factor": ["slope", "slope", "heavier"],
            "label": ["upward slope [°]", "upward slope [°]", "base mass ×"],
            "level": [5, 10, 1.2],
            "survival": [1.0, 0.5, 0.8],
            "mean_distance_m": [9.0, 4.0, 8.0],
        }
    )
    survival, distance = plots.plot_robustness_map(cells)
    grid = survival.get_images()[0].get_array()
    np.testing.assert_allclose(grid.filled(np.nan), [[1.0, 0.5], [0.8, np.nan]])
    assert [t.get_text() for t in survival.texts] == ["5\n1", "10\n0.5", "1.2\n0.8"]
    assert distance.get_images()[0].get_array()[0, 0] == 9.0
    plt.close("all")
