"""Study-level analysis, read only from the results store: training curves with bootstrap
intervals (Fig. 5, Fig. 11), Table 5, success on a terrain, and the claims table, whose rules
are stated in ``docs/claims.md``.

Definitions used throughout (also in docs/interpretations.md):

- *final reward* of a run: the mean return of the training episodes that end in the last 20 %
  of its training steps (episodes cut at checkpoints excluded), the "average reward" of §4.2-4.5.
- *success on a terrain*: in that same window, at least 80 % of the episodes reach the time
  limit and the mean forward speed is at least half the desired speed.
- *reward ceiling* of a run: the return of a perfect episode, every step at the desired speed
  with a level body and no penalty: episode steps × (ω_v·V_d + ω_b) (Table 1). Gains are
  measured in units of it, so they cannot explode when a baseline is near zero.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from . import paper
from .experiments import (
    FIG5_TERRAINS,
    H_READING_TERRAINS,
    PROFILES,
    RunConfig,
    make_run_config,
    study_grid,
)
from .rewards import RewardWeights
from .store import RunFolder, read_json, results_root
from .terrain import DEFAULT_H_READING, get_terrain

FINAL_WINDOW = 0.2
"""Share of the training steps, at the end, over which the final reward is averaged."""
SUCCESS_SURVIVAL = 0.8
SUCCESS_SPEED_FRACTION = 0.5
"""A run succeeds when ``SUCCESS_SURVIVAL`` of its final-window episodes reach the time limit
at a mean speed of at least ``SUCCESS_SPEED_FRACTION`` of V_d."""


def run_episodes(config: RunConfig, root=None) -> pd.DataFrame | None:
    """The episodes of a complete run, labelled with its group, terrain, seed; None if absent."""
    folder = RunFolder(root, config.run_id)
    if not folder.complete:
        return None
    episodes = folder.episodes()
    return episodes.assign(
        group=config.group, terrain=config.terrain, seed=config.seed, algorithm=config.algorithm
    )


def final_window(episodes: pd.DataFrame, total_steps: int) -> pd.DataFrame:
    """Episodes ending in the last ``FINAL_WINDOW`` of training, cut episodes excluded."""
    late = episodes["end_step"] > (1 - FINAL_WINDOW) * total_steps
    window = episodes[late & (episodes["termination_reason"] != "cut")]
    return window if len(window) else episodes[late]


def _final_reward(episodes: pd.DataFrame, config: RunConfig) -> float:
    return float(final_window(episodes, config.schedule.total_steps)["return"].mean())


def final_reward(config: RunConfig, root=None) -> float | None:
    """The run's final reward (module docstring), or None when the run is not complete."""
    episodes = run_episodes(config, root)
    return None if episodes is None else _final_reward(episodes, config)


def mean_final_reward(
    group: int, terrain: str, profile: str, seeds: Iterable[int], root=None, **choices
) -> float | None:
    """The mean final reward over the given seeds' complete runs; None when none is complete."""
    found = [
        final_reward(make_run_config(group, terrain, s, profile, **choices), root) for s in seeds
    ]
    values = [v for v in found if v is not None]
    return float(np.mean(values)) if values else None


def _success(episodes: pd.DataFrame, config: RunConfig) -> bool:
    w = final_window(episodes, config.schedule.total_steps)
    survived = np.mean(w["termination_reason"] == "timeout")
    speed = w["mean_speed_m_s"].mean()
    return bool(
        survived >= SUCCESS_SURVIVAL
        and speed >= SUCCESS_SPEED_FRACTION * config.env.desired_speed_m_s
    )


def succeeded(config: RunConfig, root=None) -> bool | None:
    """Success on the run's terrain (module docstring), or None when not complete."""
    episodes = run_episodes(config, root)
    return None if episodes is None else _success(episodes, config)


def reward_ceiling(config: RunConfig, steps: int | None = None) -> float:
    """The return of a perfect episode of ``steps`` (default: a training episode): ω_v·V_d for
    R_v = min(V_d, V_c) plus ω_b for R_b ≤ 1 at every step; every other term of Table 1 is a
    penalty (≤ 0)."""
    w = RewardWeights()
    steps = config.env.episode_steps if steps is None else steps
    return steps * (w.velocity * config.env.desired_speed_m_s + w.base_motion)


def final_fitness(folder: RunFolder) -> float | None:
    """Fitness of the reference in force after the run's last update (the accepted candidate's
    re-evaluated fitness, or the kept reference's); None for a run without updates."""
    updates = folder.references()
    updated = [u for u in updates if "baseline_fitness" in u]
    if not updated:
        return None
    last = updated[-1]
    return float(last["best_fitness"] if last.get("accepted", False) else last["baseline_fitness"])


def mean_interval(values: Sequence[float], confidence: float = 0.95) -> tuple[float, float]:
    """95 % BCa bootstrap interval of the mean (``scipy.stats.bootstrap``, fixed seed); (nan,
    nan) below ``MIN_SEEDS`` values; the point itself when every value is equal."""
    return difference_interval(values, None, confidence)


def difference_interval(
    a: Sequence[float], b: Sequence[float] | None, confidence: float = 0.95
) -> tuple[float, float]:
    """BCa interval of mean(a) − mean(b) for independent samples (of mean(a) when ``b`` is
    None); (nan, nan) when a sample has fewer than ``MIN_SEEDS`` values."""
    samples = [np.asarray(a, dtype=float)] + ([] if b is None else [np.asarray(b, dtype=float)])
    if min(len(s) for s in samples) < MIN_SEEDS:
        return float("nan"), float("nan")
    point = float(samples[0].mean() - (samples[1].mean() if b is not None else 0.0))
    if all(np.ptp(s) == 0 for s in samples):
        return point, point

    def statistic(*xs, axis=-1):
        return np.mean(xs[0], axis=axis) - (np.mean(xs[1], axis=axis) if len(xs) > 1 else 0.0)

    for method in ("BCa", "percentile"):  # percentile where BCa is undefined
        low, high = stats.bootstrap(
            tuple(samples),
            statistic,
            confidence_level=confidence,
            n_resamples=4999,
            method=method,
            rng=np.random.default_rng(0),
        ).confidence_interval
        if np.isfinite(low) and np.isfinite(high):
            break
    return float(low), float(high)


def training_curve(configs: Iterable[RunConfig], root=None, bins: int = 40) -> pd.DataFrame | None:
    """Episode return against training step for runs that differ only in seed: per step bin the
    mean over seeds (each seed's mean in the bin) and a 95 % bootstrap interval across seeds."""
    configs = list(configs)
    per_seed = []
    for c in configs:
        e = run_episodes(c, root)
        if e is None:
            continue
        edges = np.linspace(0, c.schedule.total_steps, bins + 1)
        e = e.assign(bin=np.clip(np.digitize(e["end_step"], edges) - 1, 0, bins - 1))
        per_seed.append(e.groupby("bin")["return"].mean().rename(c.seed))
    if not per_seed:
        return None
    table = pd.concat(per_seed, axis=1)
    step = (table.index + 0.5) * configs[0].schedule.total_steps / bins
    rows = [
        {
            "step": s,
            "mean": np.nanmean(v),
            **dict(zip(("low", "high"), mean_interval(v[~np.isnan(v)]), strict=True)),
            "seeds": int(np.sum(~np.isnan(v))),
        }
        for s, v in zip(step, table.to_numpy(), strict=True)
    ]
    return pd.DataFrame(rows)


def fig11_steps(config: RunConfig) -> int:
    """Fig. 11's window: "the first 200,000 training steps" of the paper's 1M, the same fraction
    of this run's steps."""
    return round(config.schedule.total_steps * paper.FIG11_STEPS / PROFILES["paper"].total_steps)


def reward_constituents(config: RunConfig, root=None, bins: int = 20) -> pd.DataFrame | None:
    """Fig. 11: each weighted reward term's share of the total absolute reward, per step bin
    of the first ``fig11_steps`` steps."""
    e = run_episodes(config, root)
    return None if e is None else _constituent_shares(e, fig11_steps(config), bins)


def _constituent_shares(e: pd.DataFrame, window_steps: int, bins: int = 20) -> pd.DataFrame:
    """The shares of the episodes that end within the first ``window_steps`` steps."""
    terms = [c for c in e.columns if c.startswith("reward_")]
    e = e[e["end_step"] <= window_steps]
    edges = np.linspace(0, window_steps, bins + 1)
    e = e.assign(bin=np.clip(np.digitize(e["end_step"], edges) - 1, 0, bins - 1))
    sums = e.groupby("bin")[terms].sum().abs()
    shares = sums.div(sums.sum(axis=1), axis=0)
    shares.index = (shares.index + 0.5) * window_steps / bins
    shares.index.name = "step"
    return shares.rename(columns=lambda c: c.removeprefix("reward_"))


def table5(profile: str, seeds: Iterable[int], root=None) -> pd.DataFrame:
    """Table 5: final reward of DDPG, TD3 and SAC in group 2 on flat ground, ours beside the
    paper's, mean over the seeds that exist."""
    seeds = list(seeds)
    rows = []
    for algorithm in ("ddpg", "td3", "sac"):
        found = [
            final_reward(make_run_config(2, "flat", s, profile, algorithm), root) for s in seeds
        ]
        values = [v for v in found if v is not None]
        rows.append(
            {
                "algorithm": algorithm.upper(),
                "paper_reward": paper.TABLE5_REWARDS[algorithm],
                "our_reward": float(np.mean(values)) if values else None,
                "seeds": len(values),
                "profile": profile,
            }
        )
    return pd.DataFrame(rows)


# -- what the claims are judged on -----------------------------------------------------------
RUN_KEYS = ("group", "terrain", "algorithm", "desired_speed_m_s", "pushes", "seed", "h_reading")
"""Columns that identify a run of the study grid in ``StudyData.runs`` and ``.walks``."""
RUN_COLUMNS = (
    "final_reward",
    "reward_ceiling",
    "success",
    "final_fitness",
    "fitness_ceiling",
    "early_largest",
    "late_top_two",
)
WALK_COLUMNS = ("test_pushes", "episode", "fell", "average_speed_m_s", "mean_power_w", "mean_wsm_m")


def _run_keys(config: RunConfig) -> dict[str, Any]:
    return {
        "group": config.group,
        "terrain": config.terrain,
        "algorithm": config.algorithm,
        "desired_speed_m_s": config.env.desired_speed_m_s,
        "pushes": config.env.pushes,
        "seed": config.seed,
        "h_reading": config.h_reading,
    }


@dataclass
class StudyData:
    """Everything the claims are judged on, as tables (hand-made in the tests).

    ``runs``: one row per complete run (``RUN_KEYS``, ``RUN_COLUMNS``).
    ``walks``: one row per walking-test episode (``RUN_KEYS``, ``WALK_COLUMNS`` and the counts
    of terrain features passed, ``evaluation.FEATURE_COUNTS``).
    ``parallel``: §4.7's measurement per terrain ({"single_s", "parallel_s", "agents"}).
    """

    profile: str
    runs: pd.DataFrame
    walks: pd.DataFrame = field(default_factory=pd.DataFrame)
    parallel: dict[str, dict[str, Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        """Empty tables still have their columns, so every judge can select from them; rows
        that name no h reading are of the default one."""
        for name, columns in (("runs", RUN_COLUMNS), ("walks", WALK_COLUMNS)):
            table = getattr(self, name)
            if table.empty:
                setattr(self, name, pd.DataFrame(columns=[*RUN_KEYS, *columns]))
            elif "h_reading" not in table:
                setattr(self, name, table.assign(h_reading=DEFAULT_H_READING))

    def of_h_reading(self, reading: str) -> StudyData:
        """The runs and walks of one h reading only, labelled as the default reading, so that
        the judges (which select the default) judge that reading's runs."""

        def only(table: pd.DataFrame) -> pd.DataFrame:
            kept = table[table["h_reading"] == reading]
            return kept.assign(h_reading=DEFAULT_H_READING)

        return StudyData(self.profile, only(self.runs), only(self.walks), {})


def amdahl_speed_up(serial_fraction: float, agents):
    """Amdahl's law: the speed-up of ``agents`` over one when ``serial_fraction`` of one
    process's time does not parallelise."""
    return 1 / (serial_fraction + (1 - serial_fraction) / agents)


def measured_serial_fraction(speed_up: float, agents: int) -> float:
    """The serial fraction that a measured ``speed_up`` of ``agents`` implies by Amdahl's law
    (Karp and Flatt's experimentally determined serial fraction): everything that did not
    scale, whether serial by design, waiting or contention."""
    return (1 / speed_up - 1 / agents) / (1 - 1 / agents)


def parallel_table_path(profile: str, root=None) -> Path:
    """Where §4.7's measurement of a profile is recorded."""
    return results_root(root) / "tables" / f"parallel_{profile}.json"


def _run_row(config: RunConfig, root) -> dict[str, Any] | None:
    folder = RunFolder(root, config.run_id)
    episodes = run_episodes(config, root)
    if episodes is None:
        return None
    shares = _constituent_shares(episodes, fig11_steps(config))
    fitness_steps = config.update.fitness_steps if config.update is not None else None
    return {
        **_run_keys(config),
        "run_id": config.run_id,
        "final_reward": _final_reward(episodes, config),
        "reward_ceiling": reward_ceiling(config),
        "success": _success(episodes, config),
        "final_fitness": final_fitness(folder),
        "fitness_ceiling": None if fitness_steps is None else reward_ceiling(config, fitness_steps),
        "early_largest": None if shares.empty else shares.iloc[0].idxmax(),
        "late_top_two": None
        if shares.empty
        else ",".join(sorted(shares.iloc[-1].nlargest(2).index)),
    }


def study_data(profile: str, seeds: Iterable[int], root=None) -> StudyData:
    """The study grid's complete runs, their walking tests and §4.7's measurement, from the
    store (``evaluation.STUDY_WALKING_TEST`` / ``STUDY_PUSH_TEST`` records)."""
    from .evaluation import STUDY_PUSH_TEST, STUDY_WALKING_TEST, walking_record

    runs, walks = [], []
    for config in study_grid(profile, tuple(seeds)):
        row = _run_row(config, root)
        if row is None:
            continue
        runs.append(row)
        tests = {s.name(config): s for s in (STUDY_WALKING_TEST, STUDY_PUSH_TEST)}
        for settings in tests.values():  # the pushes run meets pushes in both: one test
            record = walking_record(config, root, settings, compute=False)
            if record is None:
                continue
            for i, episode in enumerate(record["per_episode"]):
                walks.append(
                    {**_run_keys(config), "test_pushes": record["pushes"], "episode": i, **episode}
                )
    path = parallel_table_path(profile, root)
    return StudyData(
        profile,
        pd.DataFrame(runs),
        pd.DataFrame(walks),
        read_json(path) if path.exists() else {},
    )


# -- aggregates across terrains (rliable's metrics) -----------------------------------------
# rliable 1.2.0 computes these with arch's bootstrap, which it pins below 8.0; arch 7.2 fails to
# import beside the locked pandas 3.1 (``deprecate_kwarg() missing 1 required positional
# argument``), so they are computed here with numpy and scipy on the same definitions (Agarwal et
# al., "Deep RL at the edge of the statistical precipice", 2021).
AGGREGATE_RESAMPLES = 2000
"""Stratified bootstrap resamples of an aggregate's interval."""


def interquartile_mean(scores: np.ndarray) -> float:
    """IQM: the mean of the middle 50 % of all runs' scores (runs × tasks, pooled)."""
    return float(stats.trim_mean(np.asarray(scores, dtype=float).ravel(), 0.25))


def probability_of_improvement(x: np.ndarray, y: np.ndarray) -> float:
    """P(X > Y): for each task (column), the chance that a run of X scores above a run of Y
    (ties count half, the Mann-Whitney U over n·m), averaged over the tasks."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    per_task = [
        np.mean((x[:, k, None] > y[None, :, k]) + 0.5 * (x[:, k, None] == y[None, :, k]))
        for k in range(x.shape[1])
    ]
    return float(np.mean(per_task))


def stratified_bootstrap_interval(
    statistic: Callable[..., float],
    *score_sets: np.ndarray,
    confidence: float = 0.95,
    resamples: int = AGGREGATE_RESAMPLES,
    seed: int = 0,
) -> tuple[float, float]:
    """Percentile interval of ``statistic(*score_sets)`` under a bootstrap that redraws the runs
    of every task (column) of every set, with replacement, keeping the tasks (rliable's
    stratified bootstrap). Fewer than ``MIN_SEEDS`` runs give no interval (NaN, NaN)."""
    sets = [np.asarray(s, dtype=float) for s in score_sets]
    if min(len(s) for s in sets) < MIN_SEEDS:
        return (math.nan, math.nan)
    rng = np.random.default_rng(seed)
    draws = np.empty(resamples)
    for b in range(resamples):
        resampled = [
            np.take_along_axis(s, rng.integers(0, len(s), size=s.shape), axis=0) for s in sets
        ]
        draws[b] = statistic(*resampled)
    tail = (1 - confidence) / 2 * 100
    low, high = np.percentile(draws, [tail, 100 - tail])
    return float(low), float(high)


def performance_profile(scores: np.ndarray, thresholds: np.ndarray) -> np.ndarray:
    """The share of all runs' scores (runs × tasks) above each threshold τ."""
    pooled = np.asarray(scores, dtype=float).ravel()
    return np.array([np.mean(pooled > tau) for tau in np.asarray(thresholds, dtype=float)])


def normalised_scores(runs: pd.DataFrame, group: int, terrains: Sequence[str]) -> np.ndarray:
    """A group's final rewards as shares of the reward ceiling, seeds × terrains (only the
    seeds complete on every terrain; none: shape (0, terrains))."""
    rows = _select(runs, group=group)
    rows = rows[rows["terrain"].isin(terrains)]
    if rows.empty:
        return np.empty((0, len(terrains)))
    table = (
        (rows["final_reward"] / rows["reward_ceiling"])
        .groupby([rows["seed"], rows["terrain"]])
        .mean()
        .unstack("terrain")
        .reindex(columns=list(terrains))
        .dropna()
    )
    return table.to_numpy(dtype=float)


AGGREGATE_COMPARISONS = ((2, 1), (5, 0))
"""§4.3's GA reference over a fixed one (49-D) and §4.5's over a fixed one (37-D)."""


def _estimate(statistic: Callable[..., float], *score_sets: np.ndarray) -> dict[str, float]:
    """``statistic`` of the score sets and its stratified-bootstrap interval (NaN when a set
    has no seed)."""
    if min(len(s) for s in score_sets) == 0:
        return {"value": math.nan, "low": math.nan, "high": math.nan}
    low, high = stratified_bootstrap_interval(statistic, *score_sets)
    return {"value": statistic(*score_sets), "low": low, "high": high}


def aggregates(data: StudyData, terrains: Sequence[str] = FIG5_TERRAINS) -> pd.DataFrame:
    """Per group, the IQM of the normalised final reward over the Fig. 5 terrains with its 95 %
    stratified-bootstrap interval; per comparison of ``AGGREGATE_COMPARISONS``, the
    probability of improvement with its interval. Only seeds complete on every terrain count."""
    groups = sorted({g for pair in AGGREGATE_COMPARISONS for g in pair})
    scores = {g: normalised_scores(data.runs, g, terrains) for g in groups}
    rows = [
        {"metric": "IQM", "groups": str(g), **_estimate(interquartile_mean, scores[g])}
        | {"seeds": len(scores[g])}
        for g in groups
    ]
    rows += [
        {
            "metric": "P(improvement)",
            "groups": f"{new} over {old}",
            **_estimate(probability_of_improvement, scores[new], scores[old]),
            "seeds": min(len(scores[new]), len(scores[old])),
        }
        for new, old in AGGREGATE_COMPARISONS
    ]
    return pd.DataFrame(rows)


# -- verdicts --------------------------------------------------------------------------------
MIN_SEEDS = 3
"""Fewer seeds (or samples) than this give no interval, and a verdict marked "indicative"."""
MIN_EFFECT = 0.05
"""Smallest gain that counts, as a share of the reward (or fitness) ceiling: under half the
paper's smallest reported gain (§4.2's +67 % over group 0 is ≈ 0.13 of a ceiling of 675 when
Table 5's 559.15 is group 2's), and far above the seed-to-seed noise of a final reward."""
SIZE_FRACTION = 0.5
"""A reported relative gain is reproduced when ours is at least this share of the paper's."""
DEFINED_BASELINE = 0.1
"""A relative gain is computed only over a baseline of at least this share of the ceiling."""
SHARE = 0.8
"""A yes/no property holds when this share of seeds (or episodes) has it (issue 10's 8 of 10;
the same share as ``SUCCESS_SURVIVAL``), and its opposite holds at 1 − SHARE or less."""
RELATIVE_EFFECT = 0.05
"""Smallest rise of a walking measure (power, WSM) that counts, relative to its baseline."""
SIMILAR_POWER_FRACTION = 0.2
"""§4.6's "insignificant changes in power consumption", read as within 20 %."""
SPEED_TOLERANCE = 0.2
"""An average speed matches the paper's within 20 % (the paper's own 0.59 at V_d = 0.5 m/s is
18 % above V_d); more than ``SPEED_FAR`` away is the opposite."""
SPEED_FAR = 0.5
PARALLEL_HALVED = 0.6
"""§4.7: "reduced by about 50 %" (0.52 and 0.44 measured) holds at a time ratio ≤ 0.6; at
``PARALLEL_NO_GAIN`` or more there is no speed-up (the opposite)."""
PARALLEL_NO_GAIN = 0.95

OUTCOMES = ("holds", "short", "opposite", "none")
"""Of one part of a claim: it holds; the right direction but short of the rule; the opposite
holds; no evidence either way."""
VERDICTS = ("reproduced", "partly", "not reproduced", "contradicted", "incomplete", "not yet run")


@dataclass(frozen=True)
class Part:
    """One part of a claim (a terrain, a speed step, a measure): its outcome (None while its
    runs are missing), what was found, and how many seeds it rests on."""

    label: str
    outcome: str | None
    text: str = ""
    seeds: int = 0


def outcome_of(mean: float, low: float, high: float, min_effect: float) -> str:
    """The outcome of a comparison from its mean and 95 % interval (NaN: fewer than
    ``MIN_SEEDS`` samples). It holds when the interval lies above 0 and the mean is at least
    ``min_effect``; "short" when the interval lies above 0 but the mean is smaller; the opposite
    mirrored; otherwise no evidence either way ("none"), so chance alone cannot make a claim
    partly true. Without an interval only a mean of at least ``min_effect`` either way counts."""
    if not (np.isfinite(low) and np.isfinite(high)):
        return "holds" if mean >= min_effect else ("opposite" if mean <= -min_effect else "none")
    if low > 0:
        return "holds" if mean >= min_effect else "short"
    if high < 0 and mean <= -min_effect:
        return "opposite"
    return "none"


def compare(differences: Sequence[float], min_effect: float) -> tuple[str, str]:
    """Outcome (``outcome_of``) and description of a paired comparison: ``differences`` per
    seed (or episode), already on the claim's scale, with the 95 % BCa interval of their mean."""
    d = np.asarray(differences, dtype=float)
    mean = float(d.mean())
    low, high = mean_interval(list(d))
    interval = f" [{low:+.3f}, {high:+.3f}]" if np.isfinite(low) else ""
    return outcome_of(mean, low, high, min_effect), f"{mean:+.3f}{interval}, n={len(d)}"


def share_outcome(share: float, opposite: str = "opposite") -> str:
    """A yes/no property over seeds or episodes: holds at ``SHARE`` or more, ``opposite`` at
    1 − ``SHARE`` or less, "short" between."""
    if share >= SHARE:
        return "holds"
    return opposite if share <= 1 - SHARE else "short"


def verdict(parts: Sequence[Part]) -> str:
    """A claim's verdict from its parts: "not yet run" when no part has data; "incomplete"
    when some have none; otherwise "reproduced" when every part holds, "contradicted" when
    every part is the opposite, "partly" when some part holds or is short, "not reproduced"
    otherwise. Below ``MIN_SEEDS`` seeds the verdict says it is indicative. A part without an
    outcome but with a text has some of its runs: the claim is then incomplete."""
    known = [p for p in parts if p.outcome is not None]
    if not known and not any(p.text for p in parts):
        return "not yet run"
    if len(known) < len(parts):
        return f"incomplete: {len(parts) - len(known)} of {len(parts)} parts not yet run"
    outcomes = [p.outcome for p in known]
    if all(o == "holds" for o in outcomes):
        result = "reproduced"
    elif all(o == "opposite" for o in outcomes):
        result = "contradicted"
    elif any(o in ("holds", "short") for o in outcomes):
        result = "partly"
    else:
        result = "not reproduced"
    seeds = min(p.seeds for p in known)
    if seeds < MIN_SEEDS:
        result += f" ({seeds} seed{'s' if seeds != 1 else ''}: indicative)"
    return result


def _select(table: pd.DataFrame, **keys) -> pd.DataFrame:
    """Rows of a runs/walks table whose ``RUN_KEYS`` match (defaults: SAC, 0.5 m/s, no pushes,
    h read as one riser)."""
    if table.empty:
        return table
    keys = {
        "algorithm": "sac",
        "desired_speed_m_s": 0.5,
        "pushes": False,
        "h_reading": DEFAULT_H_READING,
        **keys,
    }
    mask = np.ones(len(table), dtype=bool)
    for k, v in keys.items():
        column = table[k].to_numpy()
        mask &= np.isclose(column.astype(float), v) if isinstance(v, float) else column == v
    return table[mask]


def _paired(data: StudyData, value: str, scale: str, a: dict, b: dict) -> pd.DataFrame:
    """Per seed present in both: a's and b's ``value`` and the ``scale`` of a."""
    left = _select(data.runs, **a).set_index("seed")
    right = _select(data.runs, **b).set_index("seed")
    both = left.index.intersection(right.index)
    out = pd.DataFrame(
        {"a": left.loc[both, value], "b": right.loc[both, value], "scale": left.loc[both, scale]}
    )
    return out.dropna()


def _gain_part(label: str, pairs: pd.DataFrame, paper_gain: float | None = None) -> Part:
    """A paired gain of a over b in units of the ceiling; against the paper's relative gain
    where the baseline is large enough for a relative gain to mean something."""
    if pairs.empty:
        return Part(label, None)
    outcome, text = compare((pairs["a"] - pairs["b"]) / pairs["scale"], MIN_EFFECT)
    a, b, ceiling = pairs["a"].mean(), pairs["b"].mean(), pairs["scale"].mean()
    text = f"{label}: {a:.1f} vs {b:.1f}; gain ÷ ceiling {ceiling:.0f}: {text}"
    if paper_gain is not None:
        if b >= DEFINED_BASELINE * ceiling:
            relative = (a - b) / b
            text += f", {relative:+.0%} (paper {paper_gain:+.0%})"
            if outcome == "holds" and relative < SIZE_FRACTION * paper_gain:
                outcome = "short"
        else:
            text += ", relative gain undefined (baseline near 0)"
    return Part(label, outcome, text, len(pairs))


# -- one judge per kind of claim -------------------------------------------------------------
def _gain_parts(
    c: paper.Claim, data: StudyData, value: str, scale: str, paper_gain: float | None = None
) -> list[Part]:
    """Group new beats group old in ``value`` (on the ``scale`` column's ceiling), paired over
    seeds, per terrain of the claim."""
    new, old = c.groups
    return [
        _gain_part(
            t,
            _paired(data, value, scale, {"group": new, "terrain": t}, {"group": old, "terrain": t}),
            paper_gain,
        )
        for t in c.terrains
    ]


def judge_reward_gain(c: paper.Claim, data: StudyData) -> list[Part]:
    """Group new beats group old in final reward, paired over seeds, per terrain."""
    return _gain_parts(c, data, "final_reward", "reward_ceiling", c.paper_gain)


def judge_fitness_gain(c: paper.Claim, data: StudyData) -> list[Part]:
    """Group new's final reference has a higher fitness than group old's, paired over seeds."""
    return _gain_parts(c, data, "final_fitness", "fitness_ceiling")


def _success_share(data: StudyData, group: int, terrain: str) -> tuple[float, int]:
    runs = _select(data.runs, group=group, terrain=terrain)
    return (float(runs["success"].astype(bool).mean()) if len(runs) else float("nan")), len(runs)


def judge_success(c: paper.Claim, data: StudyData) -> list[Part]:
    """The group succeeds (or, with ``succeeds=False``, fails) on each terrain in ``SHARE`` of
    its seeds."""
    parts = []
    for t in c.terrains:
        share, n = _success_share(data, c.groups[0], t)
        if n == 0:
            parts.append(Part(t, None))
            continue
        wanted = share if c.succeeds else 1 - share
        parts.append(
            Part(t, share_outcome(wanted), f"{t}: {round(share * n)}/{n} seeds succeed", n)
        )
    return parts


def judge_fails_where_ga_succeeds(c: paper.Claim, data: StudyData) -> list[Part]:
    """The group fails where group 2 succeeds: both in ``SHARE`` of their seeds; the failure
    alone is short of the claim, the group's success its opposite."""
    failing, ga = c.groups
    parts = []
    for t in c.terrains:
        fail_share, n = _success_share(data, failing, t)
        ga_share, m = _success_share(data, ga, t)
        if n == 0 or m == 0:
            waiting = [g for g, k in ((failing, n), (ga, m)) if k == 0]
            text = f"{t}: group {waiting[0]} not yet run" if len(waiting) == 1 else ""
            parts.append(Part(t, None, text))
            continue
        fails = share_outcome(1 - fail_share)
        outcome = (
            fails
            if fails != "holds"
            else ("holds" if share_outcome(ga_share) == "holds" else "short")
        )
        text = (
            f"{t}: group {failing} succeeds in {round(fail_share * n)}/{n} seeds, "
            f"group {ga} in {round(ga_share * m)}/{m}"
        )
        parts.append(Part(t, outcome, text, min(n, m)))
    return parts


def judge_success_count_gain(c: paper.Claim, data: StudyData) -> list[Part]:
    """Group new succeeds on more of the terrains than group old, paired over the seeds where
    both have every terrain; at least one terrain more counts."""
    new, old = c.groups
    counts: dict[int, dict[int, int]] = {new: {}, old: {}}
    for g in (new, old):
        runs = _select(data.runs, group=g)
        runs = runs[runs["terrain"].isin(c.terrains)] if len(runs) else runs
        for seed, by_seed in runs.groupby("seed") if len(runs) else []:
            if set(by_seed["terrain"]) == set(c.terrains):
                counts[g][int(seed)] = int(by_seed["success"].astype(bool).sum())
    seeds = sorted(set(counts[new]) & set(counts[old]))
    label = f"{len(c.terrains)} terrains"
    if not seeds:
        return [Part(label, None)]
    d = [(counts[new][s] - counts[old][s]) / len(c.terrains) for s in seeds]
    outcome, text = compare(d, 1 / len(c.terrains))
    a = np.mean([counts[new][s] for s in seeds])
    b = np.mean([counts[old][s] for s in seeds])
    text = f"succeeds on {a:.1f} vs {b:.1f} of {label}; share gained {text}"
    return [Part(label, outcome, text, len(seeds))]


def _walks(data: StudyData, test_pushes: bool = False, **keys) -> pd.DataFrame:
    walks = _select(data.walks, **keys)
    return walks[walks["test_pushes"] == test_pushes] if len(walks) else walks


def judge_speed_tracking(c: paper.Claim, data: StudyData) -> list[Part]:
    """The average speed of group 2's walking test at each V_d within ``SPEED_TOLERANCE`` of
    the paper's; farther than ``SPEED_FAR`` is the opposite."""
    parts = []
    for v, reported in paper.AVERAGE_SPEEDS_M_S.items():
        walks = _walks(data, group=2, terrain="flat", desired_speed_m_s=v)
        label = f"{v:g} m/s"
        if walks.empty:
            parts.append(Part(label, None))
            continue
        ours = float(walks["average_speed_m_s"].mean())
        error = abs(ours - reported) / reported
        outcome = (
            "holds" if error <= SPEED_TOLERANCE else ("opposite" if error > SPEED_FAR else "short")
        )
        falls = int(walks["fell"].sum())
        text = f"{label} → {ours:.2f} (paper {reported:.2f}; {falls} falls in {len(walks)})"
        parts.append(Part(label, outcome, text, walks["seed"].nunique()))
    return parts


def _episode_pairs(a: pd.DataFrame, b: pd.DataFrame, measure: str) -> pd.DataFrame:
    """a's and b's ``measure`` per (seed, episode) where neither fell: episode i starts from
    the same perturbed pose (and meets the same pushes) in every walking test."""
    keep = ["seed", "episode", measure]
    merged = a[~a["fell"].astype(bool)][keep].merge(
        b[~b["fell"].astype(bool)][keep], on=["seed", "episode"], suffixes=("_a", "_b")
    )
    return merged.dropna()


def judge_speed_trend(c: paper.Claim, data: StudyData) -> list[Part]:
    """The walking measure rises from each desired speed to the next: paired over the episodes
    neither policy fell in, relative to the lower speed's mean; a rise of ``RELATIVE_EFFECT``
    counts."""
    speeds = list(paper.AVERAGE_SPEEDS_M_S)
    parts = []
    for low, high in zip(speeds, speeds[1:], strict=False):
        label = f"{low:g} → {high:g} m/s"
        a = _walks(data, group=2, terrain="flat", desired_speed_m_s=high)
        b = _walks(data, group=2, terrain="flat", desired_speed_m_s=low)
        if a.empty or b.empty:
            parts.append(Part(label, None))
            continue
        pairs = _episode_pairs(a, b, c.measure)
        if pairs.empty:
            parts.append(Part(label, "none", f"{label}: a fall in every episode", 0))
            continue
        base = pairs[f"{c.measure}_b"].mean()
        outcome, text = compare(
            (pairs[f"{c.measure}_a"] - pairs[f"{c.measure}_b"]) / base, RELATIVE_EFFECT
        )
        text = f"{label}: {base:.3g} → {pairs[f'{c.measure}_a'].mean():.3g}, relative rise {text}"
        parts.append(Part(label, outcome, text, min(a["seed"].nunique(), b["seed"].nunique())))
    return parts


def judge_push_stability(c: paper.Claim, data: StudyData) -> list[Part]:
    """Both 0.5 m/s flat policies meet the same pushes: the one trained with pushes has a
    smaller WSM (paired over episodes without a fall, ``RELATIVE_EFFECT``) at a mean power
    within ``SIMILAR_POWER_FRACTION``; stabler at a different power is short of the claim."""
    pushed = _walks(data, True, group=2, terrain="flat", pushes=True)
    plain = _walks(data, True, group=2, terrain="flat", pushes=False)
    if pushed.empty or plain.empty:
        return [Part("under pushes", None)]
    wsm = _episode_pairs(plain, pushed, "mean_wsm_m")
    falls = f"falls {int(pushed['fell'].sum())} vs {int(plain['fell'].sum())} of {len(pushed)}"
    seeds = min(pushed["seed"].nunique(), plain["seed"].nunique())
    if wsm.empty:
        return [Part("under pushes", "none", f"trained with vs without: {falls}", seeds)]
    base = wsm["mean_wsm_m_a"].mean()
    outcome, text = compare((wsm["mean_wsm_m_a"] - wsm["mean_wsm_m_b"]) / base, RELATIVE_EFFECT)
    power_change = pushed["mean_power_w"].mean() / plain["mean_power_w"].mean() - 1
    if outcome == "holds" and abs(power_change) > SIMILAR_POWER_FRACTION:
        outcome = "short"
    text = (
        f"trained with vs without, same pushes: WSM {wsm['mean_wsm_m_b'].mean():.3f} vs "
        f"{base:.3f} m (reduction {text}), power {power_change:+.0%}, {falls}"
    )
    return [Part("under pushes", outcome, text, seeds)]


def judge_walks_through(c: paper.Claim, data: StudyData) -> list[Part]:
    """Group 2's walking test on the terrain: an episode walks through when it does not fall
    and passes at least one feature of every kind the terrain has; ``SHARE`` of the episodes."""
    from .evaluation import FEATURE_COUNTS

    parts = []
    for t in c.terrains:
        walks = _walks(data, group=2, terrain=t)
        if walks.empty:
            parts.append(Part(t, None))
            continue
        kinds = {f.kind for f in get_terrain(t).features()}
        counts = [name for name, kind in FEATURE_COUNTS.items() if kind in kinds]
        through = ~walks["fell"].astype(bool)
        for name in counts:
            through &= walks[name] >= 1
        share = float(through.mean())
        passed = ", ".join(f"{n} {walks[n].mean():.1f}" for n in counts)
        falls = int(walks["fell"].sum())
        text = f"{t}: {int(through.sum())}/{len(walks)} through ({passed} on average; {falls} fell)"
        parts.append(Part(t, share_outcome(share), text, walks["seed"].nunique()))
    return parts


def judge_costliest_terrain(c: paper.Claim, data: StudyData) -> list[Part]:
    """Power and WSM are largest on an upstairs terrain: over the episodes without a fall (a
    terrain with a fall in more than half its episodes is left out and named), the upstairs
    terrain with the largest mean against the largest other terrain, a rise of
    ``RELATIVE_EFFECT`` with a 95 % interval above 0. Waits for every terrain's test."""
    walks = _walks(data, group=2)
    tested = set(walks["terrain"]) if len(walks) else set()
    labels = ("power", "WSM")
    if not set(c.terrains) <= tested:
        missing = len(set(c.terrains) - tested)
        note = f"{missing} of {len(c.terrains)} terrains not yet tested" if tested else ""
        return [Part(m, None, note if m == labels[0] else "") for m in labels]
    standing = walks[~walks["fell"].astype(bool)]
    kept = [
        t
        for t in c.terrains
        if (standing["terrain"] == t).sum() * 2 > (walks["terrain"] == t).sum()
    ]
    left_out = sorted(set(c.terrains) - set(kept))
    note = f"; left out (falls): {', '.join(left_out)}" if left_out else ""
    up = [t for t in kept if t in paper.UPSTAIRS_TERRAINS]
    others = [t for t in kept if t not in paper.UPSTAIRS_TERRAINS]
    seeds = walks["seed"].nunique()
    parts = []
    for label, measure in zip(labels, ("mean_power_w", "mean_wsm_m"), strict=True):
        if not up or not others:
            parts.append(
                Part(
                    label, "none", f"{label}: no upstairs terrain walked without falls{note}", seeds
                )
            )
            continue
        means = standing.groupby("terrain")[measure].mean()
        top_up = max(up, key=lambda t: means[t])
        top_other = max(others, key=lambda t: means[t])
        a = standing.loc[standing["terrain"] == top_up, measure].dropna().to_numpy()
        b = standing.loc[standing["terrain"] == top_other, measure].dropna().to_numpy()
        rise = (means[top_up] - means[top_other]) / means[top_other]
        low, high = (x / means[top_other] for x in difference_interval(a, b))
        outcome = outcome_of(rise, low, high, RELATIVE_EFFECT)
        text = (
            f"{label}: {top_up} {means[top_up]:.3g} vs {top_other} {means[top_other]:.3g} "
            f"({rise:+.0%}){note}"
        )
        parts.append(Part(label, outcome, text, seeds))
    return parts


def judge_algorithm_order(c: paper.Claim, data: StudyData) -> list[Part]:
    """SAC beats DDPG and DDPG beats TD3 in final reward (group 2, flat), paired over seeds."""
    order = ("sac", "ddpg", "td3")
    return [
        _gain_part(
            f"{a.upper()} > {b.upper()}",
            _paired(
                data,
                "final_reward",
                "reward_ceiling",
                {"group": 2, "terrain": "flat", "algorithm": a},
                {"group": 2, "terrain": "flat", "algorithm": b},
            ),
        )
        for a, b in zip(order, order[1:], strict=False)
    ]


def judge_parallel_speedup(c: paper.Claim, data: StudyData) -> list[Part]:
    """§4.7: wall time with parallel agents over one process, per terrain: ≤ ``PARALLEL_HALVED``
    holds, ≥ ``PARALLEL_NO_GAIN`` is the opposite."""
    parts = []
    for t in c.terrains:
        m = data.parallel.get(t)
        if m is None or "parallel_s" not in m:
            parts.append(Part(t, None))
            continue
        ratio = m["parallel_s"] / m["single_s"]
        outcome = (
            "holds"
            if ratio <= PARALLEL_HALVED
            else ("opposite" if ratio >= PARALLEL_NO_GAIN else "short")
        )
        single, parallel = paper.PARALLEL_WALL_TIME_H[t]
        text = (
            f"{t}: {m['agents']:g} agents take {ratio:.2f} of the time "
            f"(paper {parallel / single:.2f} with {paper.PARALLEL_AGENTS})"
        )
        projected = m.get("projected_speed_up", {}).get(str(paper.PARALLEL_AGENTS))
        if projected is not None:
            text += f"; Amdahl projects {1 / projected:.2f} with {paper.PARALLEL_AGENTS}"
        parts.append(Part(t, outcome, text, int(m.get("seeds", 1))))
    return parts


def judge_reward_constituents(c: paper.Claim, data: StudyData) -> list[Part]:
    """Fig. 11, group 2 per terrain: R_u has the largest share in the first step bin and R_v,
    R_b the two largest in the last, in ``SHARE`` of the seeds."""
    parts = []
    for t in c.terrains:
        runs = _select(data.runs, group=2, terrain=t)
        if runs.empty:
            parts.append(Part(t, None))
            continue
        early = runs["early_largest"] == "unexpected_contact"
        late = runs["late_top_two"] == "base_motion,velocity"
        share = float((early & late).mean())
        text = (
            f"{t}: R_u largest early in {int(early.sum())}/{len(runs)} seeds "
            f"({', '.join(runs['early_largest'])}); R_v, R_b largest late in "
            f"{int(late.sum())}/{len(runs)}"
        )
        parts.append(Part(t, share_outcome(share, opposite="none"), text, len(runs)))
    return parts


JUDGES: dict[str, Callable[[paper.Claim, StudyData], list[Part]]] = {
    kind: globals()[f"judge_{kind}"] for kind in paper.CLAIM_KINDS
}
"""Claim kind → the function that judges it."""


def judge(c: paper.Claim, data: StudyData) -> dict[str, Any]:
    """One claims-table row: the claim, the paper's value, ours, the seeds and the verdict."""
    parts = JUDGES[c.kind](c, data)
    texts = [p.text for p in parts if p.text]
    result = verdict(parts)
    if data.profile == "smoke" and result != "not yet run":
        result = "smoke profile: not a result"
    return {
        "claim": c.text,
        "where": c.where,
        "paper": c.paper,
        "ours": "; ".join(texts) or None,
        "profile": data.profile,
        "seeds": max((p.seeds for p in parts), default=0),
        "verdict": result,
        "shown_in": ";".join(s.format(profile=data.profile) for s in c.shown_in),
        "key": c.key,
    }


def h_reading_claims() -> list[paper.Claim]:
    """The stairs claims judged again with h read as a flight's rise (``terrain.H_READINGS``):
    the gain and success claims of groups 1 and 2 that include an ascent of stairs, on the
    terrains where the study trains groups 1 and 2 under that reading only."""
    claims = []
    for c in paper.CLAIMS:
        stairs = tuple(t for t in c.terrains if t in H_READING_TERRAINS)
        if stairs and set(c.groups) <= {1, 2} and c.kind in ("reward_gain", "success"):
            claims.append(
                replace(
                    c,
                    key=f"{c.key}_hflight",
                    text=f"{c.text} (h read as a flight's rise)",
                    terrains=stairs,
                )
            )
    return claims


def claims_table(profile: str, seeds: Iterable[int], root=None) -> pd.DataFrame:
    """One row per claim of ``paper.CLAIMS``, judged on the store's runs of ``seeds``, then a
    row per stairs claim judged on the runs that read h as a flight's rise (``h_reading``)."""
    data = study_data(profile, seeds, root)
    flight = data.of_h_reading("flight")
    beside = aggregate_notes(aggregates(data))
    rows = [
        {**judge(c, data), "h_reading": DEFAULT_H_READING, "aggregate": beside.get(c.key)}
        for c in paper.CLAIMS
    ]
    rows += [{**judge(c, flight), "h_reading": "flight"} for c in h_reading_claims()]
    return pd.DataFrame(rows)


AGGREGATE_CLAIMS = {"reference_gain_everywhere": (2, 1), "ga_helps_37d": (5, 0)}
"""The claims (§4.3, §4.5) shown with the aggregate of their comparison across terrains."""


def aggregate_notes(table: pd.DataFrame) -> dict[str, str]:
    """Claim key → its comparison's probability of improvement and the two IQMs, as text."""
    notes = {}
    indexed = table.set_index(["metric", "groups"])
    for key, (new, old) in AGGREGATE_CLAIMS.items():
        poi = indexed.loc[("P(improvement)", f"{new} over {old}")]
        if not poi["seeds"]:
            continue
        iqm_new, iqm_old = (indexed.loc[("IQM", str(g)), "value"] for g in (new, old))
        notes[key] = (
            f"P(group {new} > group {old}) = {poi['value']:.2f} "
            f"[{poi['low']:.2f}, {poi['high']:.2f}]; IQM {iqm_new:.2f} vs {iqm_old:.2f} "
            f"of the ceiling ({int(poi['seeds'])} seeds × {len(FIG5_TERRAINS)} terrains)"
        )
    return notes
