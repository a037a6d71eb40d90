"""The §4.6 panels of ``study.plots`` (Fig. 6, Fig. 7, Fig. 8, Fig. 9) draw what they promise from
traces."""

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.colors import to_rgb

from evogait.gait.reference import ReferenceGenerator
from evogait.sim.robot import GO1
from evogait.study import plots

pytestmark = pytest.mark.usefixtures("close_figures")


def trace(steps=100, seed=0):
    rng = np.random.default_rng(seed)
    t = 0.02 * np.arange(1, steps + 1)
    wsm = rng.uniform(0, 0.1, steps)
    wsm[::7] = np.nan
    return {
        "time_s": t,
        "roll_pitch_yaw_rad": rng.normal(0, 0.05, (steps, 3)),
        "base_position_m": np.column_stack([0.5 * t, np.zeros(steps), np.full(steps, 0.26)]),
        "com_position_m": np.column_stack([0.5 * t, np.zeros(steps), np.full(steps, 0.25)]),
        "power_w": rng.uniform(50, 150, steps),
        "wsm_m": wsm,
        "push_force_n": np.where((t % 2 >= 1)[:, None], [30.0, 40.0, 0.0], 0.0),
        "terrain_height_m": np.maximum(0.0, t - 1.0) * 0.1,
        "foot_positions_hip_m": np.tile([0.0, -0.1, -0.25], (steps, 4, 1)),
    }


def test_trailing_mean():
    np.testing.assert_allclose(plots.trailing_mean([1, 2, 3, 4], 2), [1, 1.5, 2.5, 3.5])
    np.testing.assert_allclose(plots.trailing_mean([1, 2, 3], 1), [1, 2, 3])


def test_body_state_draws_roll_pitch_and_com_height_per_condition():
    axes = plots.plot_body_state({"a": trace(), "b": trace(seed=1)})
    assert len(axes) == 3 and all(len(ax.lines) == 2 for ax in axes)
    np.testing.assert_allclose(axes[2].lines[0].get_ydata(), 0.25)  # the CoM, not the base
    np.testing.assert_allclose(
        axes[1].lines[0].get_ydata(), np.degrees(trace()["roll_pitch_yaw_rad"][:, 1])
    )


def test_speed_tracking_puts_the_paper_beside_ours_and_marks_missing_runs():
    ax = plots.plot_speed_tracking([0.5, 1.5, 2.5], [0.55, np.nan, 2.4], [0.59, 1.64, 2.49])
    assert isinstance(ax, Axes)
    heights = sorted(round(p.get_height(), 2) for p in ax.patches)
    assert heights == [0.55, 0.59, 1.64, 2.4, 2.49]
    assert any(t.get_text() == "not run" for t in ax.texts)
    with pytest.raises(ValueError, match="differ"):
        plots.plot_speed_tracking([0.5, 1.5], [0.5])


def test_reference_evolution_goes_from_light_to_dark():
    initial = ReferenceGenerator.for_robot(GO1)
    ax = plots.plot_reference_evolution(initial, [np.full(12, 0.005), np.full(12, 0.01)])
    assert len(ax.lines) == 3
    brightness = [sum(to_rgb(line.get_color())) for line in ax.lines]
    assert brightness == sorted(brightness, reverse=True)
    assert [line.get_label() for line in ax.lines] == ["φ0", "update 1", "update 2"]


def test_foot_paths_from_start_s_with_the_reference():
    tr = trace()
    ax = plots.plot_foot_paths(
        tr["foot_positions_hip_m"],
        tr["time_s"],
        start_s=1.0,
        reference=ReferenceGenerator.for_robot(GO1),
    )
    assert len(ax.lines) == 5
    assert len(ax.lines[0].get_xdata()) == np.sum(tr["time_s"] >= 1.0)
    with pytest.raises(ValueError, match="feet_m"):
        plots.plot_foot_paths(np.zeros((5, 4, 2)))


def test_power_wsm_push_and_terrain_panels():
    traces = {"flat": trace(), "slope_15": trace(seed=2)}
    ax = plots.plot_power(traces)
    assert len(ax.lines) == 2
    raw = plots.plot_power(traces, window_s=0)
    np.testing.assert_allclose(raw.lines[0].get_ydata(), traces["flat"]["power_w"])
    assert len(plots.plot_terrain_power(traces).lines) == 2
    wsm = plots.plot_terrain_wsm(traces)
    assert np.isnan(wsm.lines[0].get_ydata()).any()  # gaps stay gaps
    push = plots.plot_push_force(traces["flat"])
    np.testing.assert_allclose(push.lines[0].get_ydata().max(), 50.0)


def test_walk_detail_has_pitch_roll_height_with_terrain_and_power():
    axes = plots.plot_walk_detail(trace())
    assert len(axes) == 4
    assert [len(ax.lines) for ax in axes] == [1, 1, 2, 1]
    assert axes[0].figure is axes[3].figure
    _, given = plt.subplots(4, 1)
    assert plots.plot_walk_detail(trace(), axes=given)[0] is given[0]
    with pytest.raises(ValueError, match="need 4 Axes"):
        plots.plot_walk_detail(trace(), axes=given[:2])
