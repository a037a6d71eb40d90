"""What `make reproduce PROFILE=smoke` leaves in its store: the walking notebooks' table that the
claims notebook reads, and every Fig. 6-9 panel. `make test` runs these checks on the store its
smoke reproduce made (``EVOGAIT_SMOKE_STORE``), so no notebook runs twice for them; without that
variable they are skipped."""

import json
import os
from pathlib import Path

import pytest
from PIL import Image

from evogait.experiments import FIG5_TERRAINS

STORE = os.environ.get("EVOGAIT_SMOKE_STORE")
pytestmark = pytest.mark.skipif(not STORE, reason="needs EVOGAIT_SMOKE_STORE (make test sets it)")


@pytest.fixture(scope="module")
def walking():
    return json.loads((Path(STORE) / "tables" / "walking_smoke.json").read_text())


def test_the_walking_table_has_every_condition(walking):
    assert walking["walking_not_yet_run"] == []
    assert set(walking["speed_tracking"]) == {"0.5", "1.5", "2.5"}
    assert all(v > 0 for v in walking["speed_tracking"].values())
    assert set(walking["mean_power_w"]) == {"0.5", "1.5", "2.5", "pushes", "upslope_downstairs"}
    assert set(walking["mean_wsm_m"]) == set(walking["mean_power_w"])
    assert [r["paper"] for r in walking["speed_tracking_table"]] == [0.59, 1.64, 2.49]
    assert set(walking["push_test"]) == {"0.5", "pushes"}
    assert all(r["pushes"] and r["episodes"] == 10 for r in walking["push_test"].values())
    assert set(walking["terrain_mean_power_w"]) == set(FIG5_TERRAINS)
    assert walking["terrain_not_yet_run"] == []


def test_every_walking_panel_is_drawn():
    figures = {p.stem for p in (Path(STORE) / "figures").glob("*.png")}
    expected = {f"fig6{c}_flat_smoke" for c in "abcdefgh"}
    expected |= {f"fig6{c}_upslope_downstairs_smoke" for c in "ijklmn"}
    expected |= {"fig7_upslope_downstairs_smoke", "fig8_terrain_power_smoke"}
    expected |= {"fig9_terrain_wsm_smoke"}
    assert expected <= figures


def test_every_terrain_video_is_in_the_store(walking):
    assert set(walking["terrain_videos"]) == set(FIG5_TERRAINS)
    for terrain, video in walking["terrain_videos"].items():
        assert video["path"] == f"videos/{walking['terrain_runs'][terrain]}.gif"
        path = Path(STORE) / video["path"]  # relative to the store: the store can move
        with Image.open(path) as gif:
            assert gif.n_frames == video["frames"] > 0


def test_rendered_notebooks_say_smoke_is_not_a_result():
    for name in ("06_walking_performance_smoke.ipynb", "08_terrain_power_wsm_smoke.ipynb"):
        text = (Path(STORE) / "notebooks" / name).read_text()
        assert "smoke profile: not a result" in text
        assert '"output_type": "error"' not in text
