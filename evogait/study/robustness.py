"""The robustness map: walking tests of the stored policies of groups 1 and 2 outside the
conditions they were trained under, one factor at a time, a few levels each (unseen start
states, slopes, risers, friction, body mass, motor torque, PD gains, lateral pushes).

Every cell is a walking test (``evaluation.walking_record``: deterministic policy, recorded in the
store and keyed by its settings and the policy's hash) whose environment differs from the
trained one by the factor's level only (``sim.env.Variation``, ``EnvConfig.varied``). Its
episodes start from seeds no other test uses. The desired speed is not a factor: §3's
observation holds no command, so a policy cannot be asked for another speed than it learned.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from evogait.learn.config import RunConfig, make_run_config
from evogait.store import RunFolder
from evogait.study.evaluation import EVALUATION_JOINT_NOISE_RAD, WalkingTestSettings, walking_record
from evogait.study.experiments import TERRAIN_READINGS

UNSEEN_FIRST_SEED = 1000
"""The map's episodes start from seeds 1000, 1001, …: start states no walking test used."""
SURVIVAL_SHARE = 0.8
"""A level is survived when this share of its episodes ends without a fall (8 of 10)."""


@dataclass(frozen=True)
class Factor:
    """One way out of the training conditions: the environment setting it changes and its
    levels, from the mildest to the most severe."""

    name: str
    label: str
    setting: str
    """The ``EnvConfig`` or ``Variation`` field a level sets (``terrain`` for slopes)."""
    levels: tuple[float, ...]
    value: str = "{}"
    """How a level becomes the setting's value (``slope_{:g}`` names a slope terrain)."""
    fixed: tuple[tuple[str, Any], ...] = ()
    """Settings every level of the factor shares (the stairs terrain; pushes on, lateral)."""
    as_range: bool = False
    """The setting is a (low, high) range, set to (level, level)."""

    def conditions(self, level: float) -> tuple[tuple[str, Any], ...]:
        """The walking test's changes of the environment at ``level``; a factor that does not
        set the terrain is walked on the policy's own."""
        value: Any = self.value.format(level) if self.value != "{}" else level
        if self.as_range:
            value = (float(level), float(level))
        return (*self.fixed, (self.setting, value))


FACTORS: tuple[Factor, ...] = (
    Factor(
        "start_noise",
        "start-pose joint noise [rad]",
        "initial_joint_noise_rad",
        (
            EVALUATION_JOINT_NOISE_RAD,
            1.5 * EVALUATION_JOINT_NOISE_RAD,
            2 * EVALUATION_JOINT_NOISE_RAD,
        ),
    ),
    Factor(
        "slope",
        "upward slope [°]",
        "terrain",
        (5, 10, 15, 20, 25),
        value="slope_{:g}",
    ),
    Factor(
        "riser",
        "stair riser [m]",
        "riser_m",
        (0.05, 0.10, 0.15, 0.20),
        fixed=(("terrain", "stairs_up"),),
    ),
    Factor("friction", "ground friction", "ground_friction", (1.2, 0.8, 0.6, 0.4)),
    Factor("heavier", "base mass ×", "base_mass_scale", (1.2,)),
    Factor("lighter", "base mass ×", "base_mass_scale", (0.8,)),
    Factor("weaker", "torque limit ×", "torque_limit_scale", (0.8,)),
    Factor("stiffer", "PD gains ×", "pd_gain_scale", (1.2,)),
    Factor("softer", "PD gains ×", "pd_gain_scale", (0.8,)),
    Factor(
        "push",
        "lateral push [N]",
        "push_force_range_n",
        (30, 60, 90, 120, 150),
        fixed=(("pushes", True), ("push_direction", "lateral")),
        as_range=True,
    ),
)
"""The map's factors; training's pushes are 20-50 N in any direction."""
FACTOR_NAMES = tuple(f.name for f in FACTORS)
TERRAIN_FACTORS = {
    "slope": ("slope_15", "slope_20", "up_downslope"),
    "riser": ("up_downstairs", "upslope_downstairs", "upstairs_downslope"),
}
"""The terrain factors that the policies trained on these terrains meet in the default plan."""
MAP_GROUPS = (1, 2)
"""The fixed reference and the GA's (§4.3)."""
PROFILE_TESTS = {"smoke": (2, 1.0), "quick": (10, 20.0), "paper": (10, 20.0)}
"""(episodes, seconds) of one cell per profile: smoke's only exercises the code."""


def factor(name: str) -> Factor:
    for f in FACTORS:
        if f.name == name:
            return f
    raise ValueError(f"unknown factor {name!r}; choose one of {FACTOR_NAMES}")


def policies(profile: str, seeds: Iterable[int], root=None) -> list[RunConfig]:
    """The complete runs of groups 1 and 2 in the store on every terrain and h reading the
    study trains them on (``experiments.TERRAIN_READINGS``), flat first."""
    found = [
        make_run_config(g, t, s, profile, h_reading=h)
        for s in seeds
        for t, h in TERRAIN_READINGS
        for g in MAP_GROUPS
    ]
    return [c for c in found if RunFolder(root, c.run_id).complete]


def plan(
    configs: Sequence[RunConfig],
    full: bool = False,
    budget_episodes: int | None = None,
    episodes: int = 10,
) -> tuple[list[tuple[RunConfig, Factor]], list[tuple[RunConfig, Factor]]]:
    """(policy, factor) pairs to test, and those left out. ``full``: every policy meets every
    factor. Otherwise the flat-trained policies meet every factor and the others the terrain
    factor of their terrain (``TERRAIN_FACTORS``), in that order (the flat policies factor by
    factor, so that a tight budget still compares them), within ``budget_episodes`` (whole
    pairs; None: no bound)."""
    pairs = [(c, f) for c in configs for f in FACTORS]
    if not full:
        pairs = [
            (c, f)
            for c, f in pairs
            if c.terrain == "flat" or c.terrain in TERRAIN_FACTORS.get(f.name, ())
        ]
        pairs.sort(
            key=lambda pair: (
                (pair[0].terrain != "flat", FACTORS.index(pair[1]))
                if pair[0].terrain == "flat"
                else (True, 0)
            )
        )
    kept, left, spent = [], [], 0
    for config, f in pairs:
        cost = episodes * len(f.levels)
        if full or budget_episodes is None or spent + cost <= budget_episodes:
            kept.append((config, f))
            spent += cost
        else:
            left.append((config, f))
    return kept, left


def cell_settings(f: Factor, level: float, episodes: int, duration_s: float) -> WalkingTestSettings:
    """The walking test of one cell: the factor's level from unseen start states."""
    return WalkingTestSettings(
        episodes, duration_s, conditions=f.conditions(level), first_seed=UNSEEN_FIRST_SEED
    )


CELL_COLUMNS = (
    "run_id",
    "group",
    "trained_on",
    "h_reading",
    "seed",
    "factor",
    "label",
    "level",
    "episodes",
    "survival",
    "mean_distance_m",
)
"""The columns of ``robustness_map``'s table, one row per cell."""
LIMIT_COLUMNS = (
    "run_id",
    "factor",
    "label",
    "survived_up_to",
    "distance_there_m",
    "levels_tested",
    "most_severe",
)


def robustness_map(
    pairs: Sequence[tuple[RunConfig, Factor]],
    episodes: int,
    duration_s: float,
    root=None,
    compute: bool = True,
) -> pd.DataFrame:
    """One row per cell (policy × factor × level): the share of episodes that ended without a
    fall, the mean distance walked along +x and the episodes' count; cells not recorded (with
    ``compute=False``) are left out."""
    rows = []
    for config, f in pairs:
        for level in f.levels:
            settings = cell_settings(f, level, episodes, duration_s)
            record = walking_record(config, root, settings, compute=compute)
            if record is None:
                continue
            walks = record["per_episode"]
            rows.append(
                {
                    "run_id": config.run_id,
                    "group": config.group,
                    "trained_on": config.terrain,
                    "h_reading": config.h_reading,
                    "seed": config.seed,
                    "factor": f.name,
                    "label": f.label,
                    "level": level,
                    "episodes": len(walks),
                    "survival": sum(not w["fell"] for w in walks) / len(walks),
                    "mean_distance_m": sum(w["distance_m"] for w in walks) / len(walks),
                }
            )
    return pd.DataFrame(rows, columns=CELL_COLUMNS)


def survival_limits(table: pd.DataFrame, share: float = SURVIVAL_SHARE) -> pd.DataFrame:
    """Per policy and factor, the most severe level survived in at least ``share`` of its
    episodes with every milder level survived too (NaN: not even the mildest), and the mean
    distance walked at that level: surviving is not falling, and a policy that stands before a
    riser survives it."""
    rows = []
    for (run_id, name), cells in table.groupby(["run_id", "factor"], sort=False):
        order = list(factor(name).levels)
        cells = cells.set_index("level").reindex([lv for lv in order if lv in set(cells["level"])])
        survived = None
        for level, cell in cells.iterrows():
            if cell["survival"] < share:
                break
            survived = level
        rows.append(
            {
                "run_id": run_id,
                "factor": name,
                "label": factor(name).label,
                "survived_up_to": survived,
                "distance_there_m": (
                    np.nan if survived is None else cells.loc[survived, "mean_distance_m"]
                ),
                "levels_tested": len(cells),
                "most_severe": order[-1],
            }
        )
    return pd.DataFrame(rows, columns=LIMIT_COLUMNS)


def cost_s(pairs: Sequence[tuple[RunConfig, Factor]], episodes: int, duration_s: float) -> float:
    """Simulated seconds of a plan (episodes × seconds, every level of every pair)."""
    return sum(len(f.levels) for _, f in pairs) * episodes * duration_s
