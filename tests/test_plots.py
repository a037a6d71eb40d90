"""The figure panels of ``study.plots`` draw what they promise; ``save_figure`` writes files."""

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from matplotlib.axes import Axes

from evogait.gait.reference import ReferenceGenerator
from evogait.sim.robot import GO1, NUM_JOINTS
from evogait.study import plots

pytestmark = pytest.mark.usefixtures("close_figures")


@pytest.fixture(scope="module")
def reference():
    return ReferenceGenerator.for_robot(GO1)


def test_foot_trajectory_draws_rbfn_curve_marker_curve_and_markers(reference):
    ax = plots.plot_foot_trajectory(reference, label="φ0")
    assert isinstance(ax, Axes)
    rbfn, curve, markers = ax.lines
    assert rbfn.get_label() == "φ0"
    assert curve.get_linestyle() == "--"
    assert markers.get_marker() == "o"
    np.testing.assert_allclose(np.column_stack(markers.get_data()), reference.markers())
    assert len({line.get_color() for line in ax.lines}) == 1


def test_foot_trajectory_without_markers_onto_given_axes(reference):
    _, ax = plt.subplots()
    assert plots.plot_foot_trajectory(reference, ax=ax, show_markers=False) is ax
    plots.plot_foot_trajectory(reference.with_parameters(np.full(12, 0.01)), ax=ax)
    assert len(ax.lines) == 4


def test_front_leg_joint_references_reference_only(reference):
    ax = plots.plot_front_leg_joint_references(reference, duration_s=1.0)
    assert isinstance(ax, Axes)
    assert len(ax.lines) == 4
    times = ax.lines[0].get_xdata()
    assert times[0] == 0.0 and times[-1] == pytest.approx(1.0)
    knee_fl = reference.joint_targets_at(times)[:, 5]
    np.testing.assert_allclose(ax.lines[3].get_ydata(), knee_fl)


def test_front_leg_joint_references_with_actual_motion(reference):
    time_s = np.linspace(0.0, 2.0, 101)
    actual = {"time_s": time_s, "joint_positions_rad": reference.joint_targets_at(time_s) + 0.05}
    _, ax = plt.subplots()
    assert plots.plot_front_leg_joint_references(reference, ax=ax, actual=actual) is ax
    assert len(ax.lines) == 8
    light, dark = ax.lines[0], ax.lines[1]
    assert light.get_color() == dark.get_color()
    assert light.get_alpha() < 1.0 and dark.get_alpha() is None


def test_front_leg_joint_references_rejects_misshapen_actual(reference):
    bad = {"time_s": np.zeros(5), "joint_positions_rad": np.zeros((5, NUM_JOINTS - 1))}
    with pytest.raises(ValueError, match="joint_positions_rad"):
        plots.plot_front_leg_joint_references(reference, actual=bad)


def test_save_figure_writes_png_and_svg(tmp_path, reference):
    ax = plots.plot_foot_trajectory(reference)
    folder = tmp_path / "figures"
    paths = plots.save_figure(ax.figure, "fig3", folder)
    assert paths == [folder / "fig3.png", folder / "fig3.svg"]
    assert paths[0].read_bytes().startswith(b"\x89PNG")
    assert "<svg" in paths[1].read_text()
    assert sorted(p.name for p in folder.iterdir()) == ["fig3.png", "fig3.svg"]


def test_an_unchanged_figure_is_saved_byte_for_byte_again(tmp_path, reference):
    first, second = (
        plots.save_figure(plots.plot_foot_trajectory(reference).figure, "fig3", tmp_path / d)
        for d in ("a", "b")
    )
    assert [p.read_bytes() for p in first] == [p.read_bytes() for p in second]


def test_save_figure_defaults_to_results_figures(tmp_path, monkeypatch, reference):
    monkeypatch.setenv("EVOGAIT_RESULTS", str(tmp_path))
    ax = plots.plot_foot_trajectory(reference)
    paths = plots.save_figure(ax.figure, "fig3")
    assert [p.parent for p in paths] == [tmp_path / "figures"] * 2
    assert all(p.is_file() for p in paths)


def test_episode_ends_stack_by_reason_and_mark_the_risers():
    import pandas as pd

    from evogait.sim.terrain import get_terrain

    episodes = pd.DataFrame(
        {
            "distance_m": [0.52, 0.53, 0.55, 2.4, 1.0],
            "termination_reason": ["fall", "fall", "tilt", "timeout", "cut"],
        }
    )
    terrain = get_terrain("up_downstairs")
    ax = plots.plot_episode_ends(episodes, terrain, bin_m=0.1)
    labels = ax.get_legend_handles_labels()[1]
    assert labels == ["fall", "tilt", "timeout"]
    falls = ax.containers[0]  # stacked first
    assert sum(bar.get_height() for bar in falls) == 2
    risers = [line.get_xdata()[0] for line in ax.lines]
    shown = [f.x_start_m for f in terrain.features() if f.x_start_m <= 2.5]
    assert risers == shown and 0.5 in risers


def test_swing_lifts_run_to_the_end_step_and_mark_kept_references():
    updates = pd.DataFrame(
        {"step": [0, 50, 100], "kept": [False, False, True], "swing_lift_m": [0.16, 0.11, 0.11]}
    )
    ax = plots.plot_swing_lifts({"flat": updates}, {"riser": 0.15, "half": 0.075}, 150)
    line, kept = ax.lines[:2]
    assert list(line.get_xdata()) == [0, 50, 100, 150]
    assert list(line.get_ydata()) == [0.16, 0.11, 0.11, 0.11]
    assert list(kept.get_xdata()) == [100]
    assert sorted(float(h.get_ydata()[0]) for h in ax.lines[2:]) == [0.075, 0.15]


def test_feet_at_the_riser_draw_each_sole_and_the_base_over_the_profile(riser_trace):
    from evogait.sim.terrain import get_terrain

    trace = riser_trace
    ax = plots.plot_feet_at_riser(trace, get_terrain("up_downstairs"), span_m=0.5)
    labels = ax.get_legend_handles_labels()[1]
    assert labels == ["terrain", "FR", "FL", "RR", "RL", "base"]
    fl = ax.lines[1].get_ydata()  # soles: centres less the foot radius
    assert np.allclose(fl, trace["foot_positions_m"][:, 1, 2] - 0.02)
    assert ax.get_xlim() == (0.0, 1.0)
    with pytest.raises(ValueError, match="no riser up"):
        plots.plot_feet_at_riser(trace, get_terrain("flat"))


def test_aggregates_draw_every_metric_and_a_profile_per_group():
    import pandas as pd

    table = pd.DataFrame(
        [
            {"metric": "IQM", "groups": "1", "value": 0.2, "low": 0.1, "high": 0.3},
            {"metric": "IQM", "groups": "2", "value": 0.5, "low": 0.4, "high": 0.6},
            {"metric": "P(improvement)", "groups": "2 over 1", "value": 0.9, "low": 0.7, "high": 1},
        ]
    )
    scores = {1: np.full((3, 7), 0.2), 2: np.full((3, 7), 0.5), 5: np.empty((0, 7))}
    left, right = plots.plot_aggregates(table, scores)
    assert [t.get_text() for t in left.get_yticklabels()] == [
        "IQM 1",
        "IQM 2",
        "P(improvement) 2 over 1",
    ]
    assert [line.get_label() for line in right.lines] == ["group 1", "group 2"]
    profile_2 = right.lines[1].get_ydata()
    assert profile_2[0] == 1.0 and profile_2[-1] == 0.0  # all runs above τ = 0, none above 1


def _curve(steps, mean, seeds=3):
    return pd.DataFrame(
        {"step": steps, "mean": mean, "low": np.asarray(mean) - 1, "high": np.asarray(mean) + 1}
    ).assign(seeds=seeds)


def test_group_comparison_draws_a_column_per_terrain_and_names_missing_groups():
    steps = [10.0, 20.0, 30.0]
    curves = {
        "flat": {1: _curve(steps, [1, 2, 3]), 2: _curve(steps, [2, 4, 6])},
        "slope_15": {1: _curve(steps, [0, 1, 1])},
        "up_downstairs": {},
    }
    fig = plots.plot_group_comparison(curves, (1, 2), "Fig. 5(c)")
    flat, slope, stairs = fig.axes
    assert [ax.get_title() for ax in fig.axes] == list(curves)
    assert [line.get_label() for line in flat.lines] == ["group 1", "group 2"]
    np.testing.assert_allclose(flat.lines[1].get_ydata(), [2, 4, 6])
    assert len(flat.collections) == 2  # a band per group over its seeds
    assert any("not yet run: group 2" in t.get_text() for t in slope.texts)
    assert not stairs.axison and "group 1" in stairs.texts[0].get_text()
    assert fig.get_suptitle() == "Fig. 5(c)"


def test_training_returns_draw_every_episode_and_every_term():
    episodes = pd.DataFrame(
        {
            "end_step": [100, 200, 300],
            "return": [1.0, 3.0, 5.0],
            "reward_velocity": [2.0, 4.0, 6.0],
            "reward_energy": [-1.0, -1.0, -1.0],
        }
    )
    left, right = plots.plot_training_returns(episodes, window=2)
    points, mean = left.lines
    np.testing.assert_allclose(points.get_ydata(), [1, 3, 5])
    np.testing.assert_allclose(mean.get_ydata(), [1, 2, 4])  # trailing mean over 2 episodes
    assert [line.get_label() for line in right.lines] == ["velocity", "energy"]
    np.testing.assert_allclose(right.lines[0].get_ydata(), [2, 3, 5])


def test_update_fitness_draws_each_phase_at_its_update_step():
    candidates = pd.DataFrame(
        {
            "step": [5, 5, 5, 5, 30],
            "phase": ["baseline", "search", "search", "reevaluation", "search"],
            "fitness": [1.0, 2.0, 3.0, 2.5, 4.0],
        }
    )
    ax = plots.plot_update_fitness(candidates)
    drawn = {line.get_label(): line for line in ax.lines}
    assert set(drawn) == {"search", "baseline", "reevaluation"}
    np.testing.assert_allclose(drawn["search"].get_xdata(), [5, 5, 30])
    np.testing.assert_allclose(drawn["search"].get_ydata(), [2, 3, 4])
    np.testing.assert_allclose(drawn["reevaluation"].get_ydata(), [2.5])
