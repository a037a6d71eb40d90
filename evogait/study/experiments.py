"""The study's grid: which runs of Table 3's groups, on which terrains, each claim of the paper
needs, in the order a campaign trains them."""

from __future__ import annotations

from collections.abc import Callable

import pandas as pd

from evogait.learn.config import RunConfig, make_run_config
from evogait.paper import FIG5_TERRAINS
from evogait.sim.terrain import DEFAULT_H_READING
from evogait.store import list_runs

STUDY_SEEDS = (0, 1, 2)
"""The seeds the study trains and judges its claims over (``stats.MIN_SEEDS`` of them)."""


UPDATE_RULE_TERRAINS = ("flat", "up_downslope")
"""§4.4 compares the update rules (groups 2, 3, 4) on these two terrains."""


SPEED_TRACKING_SPEEDS_M_S = (0.5, 1.5, 2.5)
"""§4.6's desired speeds."""


H_READING_TERRAINS = ("up_downstairs", "upstairs_downslope")
"""The ascents of stairs on which groups 1 and 2 are trained again with Fig. 4's h read as a
flight's rise (``terrain.H_READINGS``)."""


TERRAIN_READINGS = (
    *((t, DEFAULT_H_READING) for t in FIG5_TERRAINS),
    *((t, "flight") for t in H_READING_TERRAINS),
)
"""Every (terrain, h reading) on which the study trains groups 1 and 2 (``study_grid``'s first
two blocks): each Fig. 5 terrain with h read as one riser, the ascents of stairs again with h
read as a flight's rise."""


def _grid_blocks(profile: str) -> list[Callable[[int], list[RunConfig]]]:
    """``study_grid``'s blocks, each a seed's runs of one claim or figure; the first
    ``FIG5_BLOCKS`` are Fig. 5(b)-(e)'s."""
    return [
        lambda s: [make_run_config(g, t, s, profile) for g in (1, 2) for t in FIG5_TERRAINS],
        lambda s: [
            make_run_config(g, t, s, profile, h_reading="flight")
            for g in (1, 2)
            for t in H_READING_TERRAINS
        ],
        lambda s: [make_run_config(g, t, s, profile) for g in (0, 5) for t in FIG5_TERRAINS],
        lambda s: [make_run_config(g, t, s, profile) for g in (3, 4) for t in UPDATE_RULE_TERRAINS],
        lambda s: [make_run_config(2, "flat", s, profile, a) for a in ("ddpg", "td3")],
        lambda s: [
            *(
                make_run_config(2, "flat", s, profile, desired_speed_m_s=v)
                for v in SPEED_TRACKING_SPEEDS_M_S[1:]
            ),
            make_run_config(2, "flat", s, profile, pushes=True),
        ],
    ]


FIG5_BLOCKS = 3
"""Groups 1 and 2 on the Fig. 5 terrains, again on the stairs with h read as a flight's rise,
and groups 0 and 5 on the Fig. 5 terrains: the runs of Fig. 5(b)-(e)."""


def study_grid(profile: str, seeds: tuple[int, ...] = (0,)) -> list[RunConfig]:
    """Every run the study needs, ordered by claim so that a campaign fills the claims table one
    claim at a time with every seed: groups 1 and 2 on the Fig. 5 terrains (§4.3, the central
    claim) and again on the stairs with h read as a flight's rise (``H_READING_TERRAINS``),
    groups 0 and 5 there (§4.2, §4.5, §5; Fig. 5(b), (d), (e)), groups 3 and 4 on the
    update-rule terrains (§4.4, Fig. 5f), DDPG and TD3 in group 2 on flat ground (Table 5), and
    group 2 at 1.5 and 2.5 m/s and with pushes (§4.6, Fig. 6b-g)."""
    return _runs_of(_grid_blocks(profile), seeds)


def fig5_runs(profile: str, seeds: tuple[int, ...] = (0,)) -> list[RunConfig]:
    """The runs of Fig. 5(b)-(e) (``FIG5_BLOCKS``), in ``study_grid``'s order."""
    return _runs_of(_grid_blocks(profile)[:FIG5_BLOCKS], seeds)


def _runs_of(
    blocks: list[Callable[[int], list[RunConfig]]], seeds: tuple[int, ...]
) -> list[RunConfig]:
    """Each block's runs for every seed, block by block."""
    return [config for block in blocks for seed in seeds for config in block(seed)]


def grid_progress(profile: str, seeds: tuple[int, ...], root=None) -> pd.DataFrame:
    """How far a campaign has come: every run of ``study_grid(profile, seeds)`` in its order,
    with its status in the store (``store.list_runs``; "not started" where it has no folder),
    the steps it has done and the seconds it has trained."""
    stored = list_runs(root)
    known = stored.set_index("run_id") if len(stored) else pd.DataFrame()
    rows = []
    for config in study_grid(profile, seeds):
        row = {"run_id": config.run_id, "status": "not started", "steps": 0, "wall_time_s": 0.0}
        if config.run_id in known.index:
            run = known.loc[config.run_id]
            row.update(
                status=run["status"], steps=run.get("steps"), wall_time_s=run.get("wall_time_s")
            )
        rows.append(row)
    return pd.DataFrame(rows)
