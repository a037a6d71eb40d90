"""What `make reproduce PROFILE=smoke` leaves in its store: the walking tests and traces that
the walking notebooks recorded through the library, every Fig. 5-11 panel, the gait videos, and
a claims table whose every link points at a file of the store. `make test` runs these checks on
the store its smoke reproduce made (``EVOGAIT_SMOKE_STORE``), so no notebook runs twice for
them; without that variable they are skipped."""

import itertools
import json
import os
from pathlib import Path

import pandas as pd
import pytest
from PIL import Image

from evogait.learn.config import make_run_config
from evogait.paper import FIG5_TERRAINS
from evogait.study import evaluation
from evogait.study.experiments import H_READING_TERRAINS, study_grid
from evogait.study.site import read_csv

STORE = os.environ.get("EVOGAIT_SMOKE_STORE")
pytestmark = pytest.mark.skipif(not STORE, reason="needs EVOGAIT_SMOKE_STORE (make test sets it)")


def _table(name: str) -> pd.DataFrame:
    return pd.read_csv(Path(STORE) / "tables" / f"{name}.csv")


def test_the_walking_tables_have_every_condition():
    walking = _table("walking_smoke").set_index("condition")
    conditions = {"0.5 m/s", "1.5 m/s", "2.5 m/s", "0.5 m/s, pushes", "upslope_downstairs"}
    assert set(walking.index) == conditions
    assert "not yet run" not in set(walking["run_id"])
    assert (walking["mean_speed_m_s"] > 0).all()
    assert walking.loc["0.5 m/s, pushes", "test"] == "10 × 6 s, pushes"
    terrains = _table("terrain_walking_smoke")
    flight = {f"{t} (h read as a flight)" for t in H_READING_TERRAINS}
    assert set(terrains["condition"]) == set(FIG5_TERRAINS) | flight
    assert (terrains["run_id"] != "not yet run").all()
    risers = _table("riser_reach_smoke")  # groups 1, 2 on both stairs ascents, both h readings
    assert len(risers) == 16 and set(risers["test"]) == {"6 s"}
    walkers = risers.groupby("walker")["run_id"].apply(sorted)  # each run's policy and reference
    assert list(walkers.index) == ["policy", "reference alone"]
    assert walkers["policy"] == walkers["reference alone"]
    assert set(risers["rise_m"]) == {0.15, 0.075} and risers["base_furthest_x_m"].notna().all()


def test_walking_records_are_in_the_store_for_the_claims():
    for terrain in FIG5_TERRAINS:
        config = make_run_config(2, terrain, 0, "smoke")
        record = evaluation.walking_record(config, STORE, compute=False)
        assert record is not None and record["episodes"] == 10 and record["duration_s"] == 6.0
    plain = make_run_config(2, "flat", 0, "smoke")
    pushed = evaluation.walking_record(plain, STORE, evaluation.STUDY_PUSH_TEST, compute=False)
    assert pushed is not None and pushed["pushes"]


def test_every_figure_panel_is_drawn():
    figures = {p.stem for p in (Path(STORE) / "figures").glob("*.png")}
    expected = {f"fig6{c}_flat_smoke" for c in "abcdefgh"}
    expected |= {f"fig6{c}_upslope_downstairs_smoke" for c in "ijklmn"}
    expected |= {"fig7_upslope_downstairs_smoke", "fig8_terrain_power_smoke"}
    expected |= {"fig9_terrain_wsm_smoke", "fig11_smoke", "riser_reach_smoke", "swing_lift_smoke"}
    expected |= {f"fig5{c}_smoke" for c in "bcdef"}
    assert expected <= figures


def test_every_terrain_video_of_groups_1_and_2_is_in_the_store():
    for group, terrain in itertools.product((1, 2), FIG5_TERRAINS):
        config = make_run_config(group, terrain, 0, "smoke")
        note = json.loads((evaluation.walking_folder(config, STORE) / "video.json").read_text())
        with Image.open(Path(STORE) / "videos" / f"{config.run_id}.gif") as gif:
            assert gif.n_frames == note["frames"] > 0


def test_the_runs_table_lists_every_run_of_the_grid():
    runs = read_csv(Path(STORE) / "tables" / "runs_smoke.csv")  # text: a commit can be digits
    assert list(runs["run_id"]) == [c.run_id for c in study_grid("smoke", (0,))]
    assert runs["trained_at"].str.fullmatch(r"[0-9a-f]{7}(, [0-9a-f]{7})*").all()


def test_every_claim_links_to_files_of_the_store():
    claims = _table("claims_smoke")
    assert set(claims["verdict"]) <= {"smoke profile: not a result", "not yet run"}
    for row in claims.itertuples():
        links = [] if pd.isna(row.shown_in) else row.shown_in.split(";")
        assert links, row.key
        for link in links:
            assert (Path(STORE) / link).exists(), f"{row.key}: {link}"


def test_rendered_notebooks_say_smoke_is_not_a_result():
    for name in ("06_walking_performance_smoke.ipynb", "08_terrain_power_wsm_smoke.ipynb"):
        text = (Path(STORE) / "notebooks" / name).read_text()
        assert "smoke profile: not a result" in text
        assert '"output_type": "error"' not in text
