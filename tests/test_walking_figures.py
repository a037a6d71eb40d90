"""``walking_figures.WalkingFigures``: the Fig. 6-7 panels of notebook 06, from a store."""

import matplotlib.pyplot as plt
import pytest

from evogait.learn.config import make_run_config
from evogait.study import plots
from evogait.study.walking_figures import WalkingFigures

pytestmark = pytest.mark.usefixtures("close_figures")


def test_panels_of_a_stored_run_are_drawn_and_saved(smoke_store):
    root, config = smoke_store
    figures = WalkingFigures("smoke", 0, root, duration_s=1.0)
    trace = figures.trace_of(config)
    assert trace is not None and trace["time_s"][-1] == pytest.approx(1.0)
    figures.joint_panel(config, trace, "fig6a_flat", "joints")
    figures.evolution_panel(config, "fig6d_flat", "evolution")
    figures.foot_path_panel(config, trace, "fig6e_flat", "feet")
    figures.series_panel(plots.plot_power, {"0.5 m/s": trace}, [config], "fig6f_flat", "power")
    saved = {p.name for p in (root / "figures").iterdir()}
    for name in ("fig6a_flat", "fig6d_flat", "fig6e_flat", "fig6f_flat"):
        assert {f"{name}_smoke.png", f"{name}_smoke.svg"} <= saved
    assert figures.missing == []
    assert "smoke profile: not a result" in figures.tag


def test_a_run_not_yet_in_the_store_is_named_once_and_drawn_empty(tmp_path):
    figures = WalkingFigures("quick", 0, tmp_path, save=False)
    config = make_run_config(2, "upslope_downstairs", 0, "quick")
    assert figures.trace_of(config) is None
    figures.joint_panel(config, None, "fig6i", "joints")
    figures.series_panel(plots.plot_wsm, {"0.5 m/s": None}, [config], "fig6n", "WSM")
    assert figures.missing == [config.run_id]
    assert not (tmp_path / "figures").exists()
    texts = [t.get_text() for fig in map(plt.figure, plt.get_fignums()) for t in fig.texts]
    assert any("quick profile, seed 0" in t for t in texts)
