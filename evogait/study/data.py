"""The study's reader of the results store: a run's episodes, its final reward and success, Fig. 5's
curves, Fig. 11's shares, Table 5, ``StudyData``, the tables the claims are judged on, and the
table of the runs themselves.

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

import itertools
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from evogait import paper
from evogait.learn.config import PROFILES, RunConfig, make_run_config
from evogait.sim.measures import FEATURE_COUNTS
from evogait.sim.terrain import DEFAULT_H_READING, shaped_by_h
from evogait.store import RunFolder, machine_label, read_json, results_root
from evogait.study.experiments import fig5_runs, study_grid
from evogait.study.stats import mean_interval

FINAL_WINDOW = 0.2
"""Share of the training steps, at the end, over which the final reward is averaged."""


SUCCESS_SURVIVAL = 0.8


SUCCESS_SPEED_FRACTION = 0.5
"""A run succeeds when ``SUCCESS_SURVIVAL`` of its final-window episodes reach the time limit
at a mean speed of at least ``SUCCESS_SPEED_FRACTION`` of V_d (interpretation 39). The same rule
read on the run's deterministic walking test instead (``tested_success``) is the claims'
second reading: the training episodes sample SAC's actions, the test takes their mean."""


def run_episodes(config: RunConfig, root=None) -> pd.DataFrame | None:
    """The episodes of a complete run, labelled with its group, terrain, seed; None if absent."""
    folder = RunFolder(root, config.run_id)
    if not folder.complete:
        return None
    episodes = folder.episodes()
    return episodes.assign(
        group=config.group, terrain=config.terrain, seed=config.seed, algorithm=config.algorithm
    )


def final_window(episodes: pd.DataFrame, total_steps: int, earlier: int = 0) -> pd.DataFrame:
    """Episodes ending in the last ``FINAL_WINDOW`` of training (or in the window of the same
    length ``earlier`` windows before it), cut episodes excluded."""
    end = (1 - earlier * FINAL_WINDOW) * total_steps
    steps = episodes["end_step"]
    late = (steps > end - FINAL_WINDOW * total_steps) & (steps <= end)
    window = episodes[late & (episodes["termination_reason"] != "cut")]
    return window if len(window) else episodes[late]


def _final_reward(episodes: pd.DataFrame, config: RunConfig) -> float:
    return float(final_window(episodes, config.schedule.total_steps)["return"].mean())


def _late_rise(episodes: pd.DataFrame, config: RunConfig) -> float:
    """How much a run was still learning when its budget ran out: its final reward less the
    mean return of the window before the final one, in units of the reward ceiling. A rise
    near ``claims.MIN_EFFECT`` (0.05) says that a larger budget could move a verdict on it."""
    before = final_window(episodes, config.schedule.total_steps, earlier=1)["return"].mean()
    return float((_final_reward(episodes, config) - before) / reward_ceiling(config))


def final_reward(config: RunConfig, root=None) -> float | None:
    """The run's final reward (module docstring), or None when the run is not complete."""
    episodes = run_episodes(config, root)
    return None if episodes is None else _final_reward(episodes, config)


def over_seeds(
    read: Callable[[RunConfig, Any], float | None],
    group: int,
    terrain: str,
    profile: str,
    seeds: Iterable[int],
    root=None,
    **choices,
) -> list[float]:
    """A value of the given seeds' runs, in seed order: ``read(config, root)`` of each (None
    for a run without it, left out)."""
    found = [read(make_run_config(group, terrain, s, profile, **choices), root) for s in seeds]
    return [v for v in found if v is not None]


def mean_final_reward(
    group: int, terrain: str, profile: str, seeds: Iterable[int], root=None, **choices
) -> float | None:
    """The mean final reward over the given seeds' complete runs; None when none is complete."""
    values = over_seeds(final_reward, group, terrain, profile, seeds, root, **choices)
    return float(np.mean(values)) if values else None


def _succeeds(survived: float, speed_m_s: float, config: RunConfig) -> bool:
    """The success rule: a share ``survived`` of the episodes lasting, at a mean speed."""
    return bool(
        survived >= SUCCESS_SURVIVAL
        and speed_m_s >= SUCCESS_SPEED_FRACTION * config.env.desired_speed_m_s
    )


def _success(episodes: pd.DataFrame, config: RunConfig) -> bool:
    """Success read on the final window's training episodes."""
    w = final_window(episodes, config.schedule.total_steps)
    survived = np.mean(w["termination_reason"] == "timeout")
    return _succeeds(float(survived), float(w["mean_speed_m_s"].mean()), config)


def tested_success(config: RunConfig, root=None) -> bool | None:
    """Success read on the run's walking test (``evaluation.RUN_WALKING_TEST``, the policy's
    mean action): the episodes without a fall lasting, at the test's mean speed; None while
    the run has no such record."""
    from evogait.study.evaluation import RUN_WALKING_TEST, walking_record

    record = walking_record(config, root, RUN_WALKING_TEST, compute=False)
    return None if record is None else _success_in_test(record, config)


def mean_action_reward(config: RunConfig, root=None, compute: bool = True) -> float | None:
    """The final policy's return taking its mean action: the mean over
    ``evaluation.MEAN_ACTION_TEST``'s 5 episodes of a quick or paper training episode's 500
    steps, the training episodes' return without the exploration they sample (Table 5's second
    reading; the test starts from perturbed standing poses, training from the standing pose);
    the test run and recorded when missing or made before it summed the rewards, unless
    ``compute`` is False; None for a run that is not complete or, without ``compute``, without
    such a record. The claims read it without ``compute``: notebook 12 records it for Table
    5's runs before notebook 99 renders (``pipeline.ANALYSIS_NOTEBOOKS``)."""
    from evogait.study.evaluation import MEAN_ACTION_TEST, walking_record

    if not RunFolder(root, config.run_id).complete:
        return None
    record = walking_record(config, root, MEAN_ACTION_TEST, compute=compute, measures=("return",))
    return None if record is None else float(np.mean([e["return"] for e in record["per_episode"]]))


def mean_action_rewards(profile: str, seeds: Iterable[int], root=None) -> pd.DataFrame:
    """Fig. 5(e) read twice: each complete run of Fig. 5 (``experiments.fig5_runs``) with its
    final reward beside its final policy's mean-action return (``mean_action_reward``, the test
    run and recorded where missing), and its reward ceiling."""
    rows = []
    for config in fig5_runs(profile, tuple(seeds)):
        reward = final_reward(config, root)
        if reward is None:
            continue
        rows.append(
            {
                **_run_keys(config),
                "run_id": config.run_id,
                "final_reward": reward,
                "mean_action_reward": mean_action_reward(config, root),
                "reward_ceiling": reward_ceiling(config),
            }
        )
    return pd.DataFrame(rows)


def _success_in_test(record: dict[str, Any], config: RunConfig) -> bool:
    survived = 1 - record["falls"] / record["episodes"]
    return _succeeds(survived, record["mean_speed_m_s"], config)


def reward_ceiling(config: RunConfig, steps: int | None = None) -> float:
    """The return of a perfect episode of ``steps`` (default: a training episode): ω_v·V_d for
    R_v = min(V_d, V_c) plus ω_b for R_b ≤ 1 at every step; every other term of Table 1 is a
    penalty (≤ 0); with the run's own weights."""
    w = config.env.reward_weights
    steps = config.env.episode_steps if steps is None else steps
    return steps * (w.velocity * config.env.desired_speed_m_s + w.base_motion)


def final_fitness(folder: RunFolder) -> float | None:
    """Fitness of the reference in force after the run's last update; None for a run without
    updates. Under the ``paired`` rule it is the mean of that reference's re-evaluation episodes
    (the accepted candidate's, or the kept reference's), from the update's shared fresh starts,
    which depend only on the run's seed and the update's number, so two groups' runs of one seed
    are compared from the same starts; under the ``paper`` rule, the one episode that decided
    (the best candidate's search episode, or the baseline)."""
    updated = [u for u in folder.references() if "baseline_fitness" in u]
    if not updated:
        return None
    last = updated[-1]
    accepted = bool(last.get("accepted", False))
    if last.get("selection") != "paired":
        return float(last["best_fitness"] if accepted else last["baseline_fitness"])
    candidates = folder.candidates()
    looked_again = candidates[
        (candidates["update"] == last["update"]) & (candidates["phase"] == "reevaluation")
    ]
    means = looked_again.groupby("candidate")["fitness"].mean()
    return float(means.drop(-1).max() if accepted else means[-1])


def training_curve(configs: Iterable[RunConfig], root=None, bins: int = 40) -> pd.DataFrame | None:
    """Episode return against training step for runs that differ only in seed: per step bin the
    mean over seeds (each seed's mean in the bin) and a 95 % bootstrap interval across seeds.
    Episodes cut at a reference update or checkpoint are left out, as from the final reward."""
    configs = list(configs)
    per_seed = []
    for c in configs:
        e = run_episodes(c, root)
        if e is None:
            continue
        e = e[e["termination_reason"] != "cut"]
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


def group_curves(
    groups: Iterable[int], terrains: Iterable[str], profile: str, seeds: Iterable[int], root=None
) -> dict[str, dict[int, pd.DataFrame]]:
    """Fig. 5: per terrain, each group's ``training_curve`` over ``seeds``; a group none of whose
    runs on a terrain is complete in the store is left out of that terrain's."""
    groups, seeds = list(groups), list(seeds)
    curves = {}
    for terrain in terrains:
        found = {
            g: training_curve([make_run_config(g, terrain, s, profile) for s in seeds], root)
            for g in groups
        }
        curves[terrain] = {g: c for g, c in found.items() if c is not None}
    return curves


def fig11_steps(config: RunConfig) -> int:
    """Fig. 11's window: "the first 200,000 training steps" of the paper's 1M, the same fraction
    of this run's steps."""
    return round(config.schedule.total_steps * paper.FIG11_STEPS / PROFILES["paper"].total_steps)


def reward_constituents(
    configs: Iterable[RunConfig], root=None, bins: int = 20
) -> tuple[pd.DataFrame | None, list[int]]:
    """Fig. 11: each weighted reward term's share of the total absolute reward, per step bin
    of the first ``fig11_steps`` steps, averaged over the complete runs among ``configs`` (the
    seeds of one condition); with the seeds averaged (None and [] while none is complete)."""
    shares, seeds = [], []
    for config in configs:
        e = run_episodes(config, root)
        if e is not None:
            shares.append(_constituent_shares(e, fig11_steps(config), bins))
            seeds.append(config.seed)
    if not shares:
        return None, []
    return pd.concat(shares).groupby(level="step").mean(), seeds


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
    """Table 5: the reward of DDPG, TD3 and SAC in group 2 on flat ground, the paper's beside
    ours read two ways, each a mean over the seeds whose runs are complete: the final reward
    (training episodes, interpretation 38) and the final policy's mean-action return
    (``mean_action_reward``, its test run when missing); rounded as the study's other tables
    are."""
    seeds = list(seeds)
    rows = []
    for algorithm in ("ddpg", "td3", "sac"):
        values, returns = (
            over_seeds(read, 2, "flat", profile, seeds, root, algorithm=algorithm)
            for read in (final_reward, mean_action_reward)
        )
        rows.append(
            {
                "algorithm": algorithm.upper(),
                "paper_reward": paper.TABLE5_REWARDS[algorithm],
                "our_reward": float(np.mean(values)) if values else None,
                "our_mean_action_reward": float(np.mean(returns)) if returns else None,
                "seeds": len(values),
                "profile": profile,
            }
        )
    return pd.DataFrame(rows).round(3)


# -- what the claims are judged on -----------------------------------------------------------
RUN_KEYS = ("group", "terrain", "algorithm", "desired_speed_m_s", "pushes", "seed", "h_reading")
"""Columns that identify a run of the study grid in ``StudyData.runs`` and ``.walks``."""
RUN_KINDS = tuple(k for k in RUN_KEYS if k != "seed")
"""What one kind of run is, whatever its seed."""


RUN_COLUMNS = (
    "final_reward",
    "reward_ceiling",
    "late_rise",
    "success",
    "tested_success",
    "mean_action_reward",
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


def read_under(run_reading: str, terrain: str, reading: str) -> bool:
    """Whether a run trained under h reading ``run_reading`` on ``terrain`` belongs to the study
    read under ``reading``: trained under it, or under the default on a terrain h does not
    shape (``terrain.shaped_by_h``: the same terrain under every reading)."""
    return run_reading == reading or (run_reading == DEFAULT_H_READING and not shaped_by_h(terrain))


@dataclass
class StudyData:
    """Everything the claims are judged on, as tables (hand-made in the tests).

    ``runs``: one row per complete run (``RUN_KEYS``, ``RUN_COLUMNS``).
    ``walks``: one row per walking-test episode (``RUN_KEYS``, ``WALK_COLUMNS`` and the counts
    of terrain features passed, ``measures.FEATURE_COUNTS``; and the episode's ``return`` where
    its record was made after the test summed the rewards: no judge reads it).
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

    def with_tested_success(self) -> StudyData:
        """The runs with success read on their walking test (``tested_success``) in place of
        their training episodes; a run not yet tested is left out."""
        tested = self.runs.dropna(subset=["tested_success"])
        runs = tested.assign(success=tested["tested_success"].astype(bool))
        return StudyData(self.profile, runs, self.walks, self.parallel)

    def with_mean_action_reward(self) -> StudyData:
        """The runs with their final reward read as the final policy's mean-action return
        (``mean_action_reward``) in place of their training episodes'; a run without that
        record is left out."""
        tested = self.runs.dropna(subset=["mean_action_reward"])
        runs = tested.assign(final_reward=tested["mean_action_reward"].astype(float))
        return StudyData(self.profile, runs, self.walks, self.parallel)

    def of_h_reading(self, reading: str) -> StudyData:
        """The study under one h reading (``read_under``): the runs and walks of that reading,
        and of the default one on the terrains h does not shape, labelled as the default
        reading so that the judges (which select the default) judge them."""

        def only(table: pd.DataFrame) -> pd.DataFrame:
            pairs = zip(table["h_reading"], table["terrain"], strict=True)
            mask = [read_under(r, t, reading) for r, t in pairs]
            kept = table[pd.Series(mask, index=table.index, dtype=bool)]
            return kept.assign(h_reading=DEFAULT_H_READING)

        return StudyData(self.profile, only(self.runs), only(self.walks), {})


def late_rises(runs: pd.DataFrame) -> pd.DataFrame:
    """Whether each kind of run of ``StudyData.runs`` had levelled off when its budget ran out:
    its seeds' late rises (``_late_rise``, of the reward ceiling), their mean and largest, the
    kinds still rising most first."""
    if runs.empty:
        return pd.DataFrame(columns=[*RUN_KINDS, "seeds", "mean_late_rise", "max_late_rise"])
    table = (
        runs.groupby(list(RUN_KINDS))["late_rise"]
        .agg(seeds="count", mean_late_rise="mean", max_late_rise="max")
        .reset_index()
    )
    return table.sort_values("mean_late_rise", ascending=False, ignore_index=True)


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
        "late_rise": _late_rise(episodes, config),
        "success": _success(episodes, config),
        "tested_success": tested_success(config, root),
        "mean_action_reward": mean_action_reward(config, root, compute=False),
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
    from evogait.study.evaluation import STUDY_PUSH_TEST, STUDY_WALKING_TEST, walking_record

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


def action_readings(profile: str, seeds: Iterable[int], root=None) -> pd.DataFrame:
    """What the final window's training episodes measure of a policy: for each complete run of
    groups 1 and 2 on the Fig. 5 terrains, the mean distance of its final-window episodes beside
    that of 5 test episodes of a training episode's length with its actions sampled as in
    training (``evaluation.SAMPLED_ACTION_TEST``) and with their mean (``MEAN_ACTION_TEST``),
    each test run and recorded when missing; and its success under both readings."""
    from evogait.study.evaluation import MEAN_ACTION_TEST, SAMPLED_ACTION_TEST, walking_record

    rows = []
    for seed, group, terrain in itertools.product(seeds, (1, 2), paper.FIG5_TERRAINS):
        config = make_run_config(group, terrain, seed, profile)
        episodes = run_episodes(config, root)
        if episodes is None:
            continue
        window = final_window(episodes, config.schedule.total_steps)
        sampled, mean = (
            pd.DataFrame(walking_record(config, root, test)["per_episode"])
            for test in (SAMPLED_ACTION_TEST, MEAN_ACTION_TEST)
        )
        rows.append(
            {
                "run_id": config.run_id,
                "group": group,
                "terrain": terrain,
                "seed": seed,
                "training_m": window["distance_m"].mean(),
                "sampled_m": sampled["distance_m"].mean(),
                "mean_action_m": mean["distance_m"].mean(),
                "sampled_falls": int(sampled["fell"].sum()),
                "mean_action_falls": int(mean["fell"].sum()),
                "success": _success(episodes, config),
                "tested_success": tested_success(config, root),
            }
        )
    columns = ["run_id", "group", "terrain", "seed", "training_m", "sampled_m", "mean_action_m"]
    columns += ["sampled_falls", "mean_action_falls", "success", "tested_success"]
    return pd.DataFrame(rows, columns=columns).round(3)


RUNS_TABLE_COLUMNS = (
    "run_id",
    "group",
    "terrain",
    "h_reading",
    "seed",
    "trained_at",
    "machine",
    "wall_time_s",
    "final_reward",
    "of_ceiling",
    "late_rise",
    "success",
)
"""The columns of ``runs_table`` that every complete run has (the walking test's follow)."""


def runs_table(profile: str, seeds: Iterable[int], root=None) -> pd.DataFrame:
    """One row per complete run of the study grid, in the grid's order: what it is; the commits
    and machines of its training sessions and its wall time; its final reward (of the reward
    ceiling), its late rise (``_late_rise``) and success; and its walking test of
    ``evaluation.RUN_WALKING_TEST`` where recorded (falls, mean speed, distance range, power,
    the risers and slopes passed, and the success read on it)."""
    from evogait.study.evaluation import RUN_WALKING_TEST, walking_record

    rows = []
    for config in study_grid(profile, tuple(seeds)):
        episodes = run_episodes(config, root)
        if episodes is None:
            continue
        final = _final_reward(episodes, config)
        provenance = RunFolder(root, config.run_id).provenance()
        sessions = provenance.get("sessions") or [provenance]
        commits = dict.fromkeys(str(s.get("commit") or "?")[:7] for s in sessions)
        machines = dict.fromkeys(str(machine_label(s.get("machine"))) for s in sessions)
        values = (
            config.run_id,
            config.group,
            config.terrain,
            config.h_reading,
            config.seed,
            ", ".join(commits),
            ", ".join(machines),
            provenance.get("wall_time_s"),
            final,
            final / reward_ceiling(config),
            _late_rise(episodes, config),
            _success(episodes, config),
        )
        entry: dict[str, Any] = dict(zip(RUNS_TABLE_COLUMNS, values, strict=True))
        record = walking_record(config, root, RUN_WALKING_TEST, compute=False)
        if record is not None:
            walked = pd.DataFrame(record["per_episode"])
            entry.update(
                test=f"{record['episodes']} × {record['duration_s']:g} s",
                falls=record["falls"],
                mean_speed_m_s=record["mean_speed_m_s"],
                distance_m=f"{walked['distance_m'].min():.2f}–{walked['distance_m'].max():.2f}",
                mean_power_w=record["mean_power_w"],
                **{k: float(walked[k].mean()) for k in FEATURE_COUNTS if k in walked},
                tested_success=_success_in_test(record, config),
            )
        rows.append(entry)
    return (pd.DataFrame(rows) if rows else pd.DataFrame(columns=RUNS_TABLE_COLUMNS)).round(3)


BUDGETS = ("quick", "paper")
"""The two budgets a kind of run is trained under: 15 % of the paper's steps, and the paper's."""


BUDGET_COMPARED = (
    "final_reward",
    "of_ceiling",
    "late_rise",
    "success",
    "falls",
    "mean_speed_m_s",
    "distance_m",
    "mean_power_w",
    "tested_success",
)
"""The columns of ``runs_table`` that ``budget_pairs`` sets side by side."""


def budget_pairs(seeds: Iterable[int], root=None) -> pd.DataFrame:
    """Each run of the study grid complete under both budgets (``BUDGETS``), the two side by
    side: its final reward, late rise and success, and its 20 s walking test where recorded
    (``runs_table``), so a reader sees where the paper's budget changes what the quick one
    found. Runs pair by their place in ``study_grid``, which is the same under every profile."""
    seeds = tuple(seeds)
    compared = [f"{b}_{k}" for b in BUDGETS for k in BUDGET_COMPARED]
    tables: dict[str, pd.DataFrame] = {}
    for budget in reversed(BUDGETS):  # the paper's first: without a paper run, nothing pairs
        tables[budget] = runs_table(budget, seeds, root).set_index("run_id")
        if tables[budget].empty:
            return pd.DataFrame(columns=[*RUN_KEYS, *compared])
    grids = (study_grid(b, seeds) for b in BUDGETS)
    rows = []
    for configs in zip(*grids, strict=True):
        if not all(c.run_id in tables[b].index for b, c in zip(BUDGETS, configs, strict=True)):
            continue
        row: dict[str, Any] = _run_keys(configs[0])
        for budget, config in zip(BUDGETS, configs, strict=True):
            run = tables[budget].loc[config.run_id]
            row.update({f"{budget}_{k}": run.get(k) for k in BUDGET_COMPARED})
        rows.append(row)
    return pd.DataFrame(rows, columns=[*RUN_KEYS, *compared])
