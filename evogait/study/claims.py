"""The claims of ``paper.CLAIMS`` judged on the study's runs: one judge per kind of claim, the
aggregates across terrains beside §4.3's and §4.5's claims, and the claims table. The judges read
``data.StudyData``'s tables and call ``stats``; the rules are stated in ``docs/claims.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import replace
from itertools import product
from typing import Any

import numpy as np
import pandas as pd

from evogait import paper
from evogait.paper import FIG5_TERRAINS
from evogait.sim.terrain import DEFAULT_H_READING, get_terrain, shaped_by_h
from evogait.study.data import StudyData, late_rises, study_data
from evogait.study.experiments import H_READING_TERRAINS
from evogait.study.stats import (
    MIN_SEEDS,
    Part,
    compare,
    interquartile_mean,
    nested_difference_interval,
    outcome_of,
    probability_of_improvement,
    share_outcome,
    stratified_bootstrap_interval,
    verdict,
)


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


MIN_EFFECT = 0.05
"""Smallest gain that counts, as a share of the reward (or fitness) ceiling: under half the
paper's smallest reported gain (§4.2's +67 % over group 0 is ≈ 0.13 of a ceiling of 675 when
Table 5's 559.15 is group 2's), and far above the seed-to-seed noise of a final reward."""
SIZE_FRACTION = 0.5
"""A reported relative gain is reproduced when ours is at least this share of the paper's."""
DEFINED_BASELINE = 0.1
"""A relative gain is computed only over a baseline of at least this share of the ceiling."""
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


DEFAULT_SETTINGS: dict[str, Any] = {
    "algorithm": "sac",
    "desired_speed_m_s": 0.5,
    "pushes": False,
    "h_reading": DEFAULT_H_READING,
}
"""The run settings a claim reads unless its kind says otherwise (Fig. 5's runs)."""


def _select(table: pd.DataFrame, **keys) -> pd.DataFrame:
    """Rows of a runs/walks table whose ``RUN_KEYS`` match (defaults: ``DEFAULT_SETTINGS``)."""
    if table.empty:
        return table
    keys = {**DEFAULT_SETTINGS, **keys}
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


def _waiting_part(label: str, waiting: Sequence[str], sides: int) -> Part:
    """A part of a comparison of ``sides`` sides whose ``waiting`` ones have no runs yet: no
    outcome, and with some side in a text naming the first waiting, so that the claim reads
    incomplete rather than not yet run."""
    text = f"{label}: {waiting[0]} not yet run" if len(waiting) < sides else ""
    return Part(label, None, text)


def _gain_part(
    label: str,
    data: StudyData,
    value: str,
    scale: str,
    sides: Mapping[str, dict],
    paper_gain: float | None = None,
) -> Part:
    """A paired gain in ``value`` of the first of ``sides`` (named run selections: new, old)
    over the second, in units of the ``scale`` column's ceiling; against the paper's relative
    gain where the baseline is large enough for a relative gain to mean something. Without
    pairs, when either side has runs, the part says what is missing: the side not yet run, or
    a seed with both sides' ``value``."""
    pairs = _paired(data, value, scale, *sides.values())
    if pairs.empty:
        waiting = [name for name, runs in sides.items() if _select(data.runs, **runs).empty]
        if waiting:
            return _waiting_part(label, waiting, len(sides))
        return Part(label, None, f"{label}: no seed with both sides' {value}")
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
            data,
            value,
            scale,
            {
                f"group {new}": {"group": new, "terrain": t},
                f"group {old}": {"group": old, "terrain": t},
            },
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
            waiting = [f"group {g}" for g, k in ((failing, n), (ga, m)) if k == 0]
            parts.append(_waiting_part(t, waiting, 2))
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
    d = [counts[new][s] - counts[old][s] for s in seeds]
    outcome, text = compare(d, 1)
    a = np.mean([counts[new][s] for s in seeds])
    b = np.mean([counts[old][s] for s in seeds])
    text = f"succeeds on {a:.1f} vs {b:.1f} of {label}; terrains gained {text}"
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
        seeds = min(a["seed"].nunique(), b["seed"].nunique())
        if pairs.empty:
            parts.append(Part(label, "none", f"{label}: a fall in every episode", seeds))
            continue
        base = pairs[f"{c.measure}_b"].mean()
        outcome, text = compare(
            (pairs[f"{c.measure}_a"] - pairs[f"{c.measure}_b"]) / base,
            RELATIVE_EFFECT,
            pairs["seed"],
        )
        text = f"{label}: {base:.3g} → {pairs[f'{c.measure}_a'].mean():.3g}, relative rise {text}"
        parts.append(Part(label, outcome, text, seeds))
    return parts


def judge_push_stability(c: paper.Claim, data: StudyData) -> list[Part]:
    """Both 0.5 m/s flat policies meet the same pushes: the one trained with pushes has a
    smaller WSM (paired over episodes without a fall, ``RELATIVE_EFFECT``) at a mean power over
    the same episodes within ``SIMILAR_POWER_FRACTION``; stabler at a different power is short
    of the claim."""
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
    reduction = (wsm["mean_wsm_m_a"] - wsm["mean_wsm_m_b"]) / base
    outcome, text = compare(reduction, RELATIVE_EFFECT, wsm["seed"])
    power = _episode_pairs(plain, pushed, "mean_power_w")
    power_change = power["mean_power_w_b"].mean() / power["mean_power_w_a"].mean() - 1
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
    from evogait.sim.measures import FEATURE_COUNTS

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
    ``RELATIVE_EFFECT`` with a 95 % interval above 0. Waits for every terrain's test, and
    compares the terrains over the seeds tested on all of them (a seed whose test is missing on
    one terrain is named, not mixed in)."""
    walks = _walks(data, group=2)
    walks = walks[walks["terrain"].isin(c.terrains)] if len(walks) else walks
    seeds_of = walks.groupby("terrain")["seed"].agg(set) if len(walks) else pd.Series()
    labels = ("power", "WSM")
    common = set.intersection(*(seeds_of.get(t, set()) for t in c.terrains))
    if not common:
        missing = len(set(c.terrains) - set(seeds_of.index))
        note = (
            f"{missing} of {len(c.terrains)} terrains not yet tested"
            if missing
            else "no seed tested on every terrain"
        )
        return [Part(m, None, note if m == labels[0] and len(walks) else "") for m in labels]
    waiting = sorted(set(walks["seed"]) - common)
    walks = walks[walks["seed"].isin(common)]
    standing = walks[~walks["fell"].astype(bool)]
    kept = [
        t
        for t in c.terrains
        if (standing["terrain"] == t).sum() * 2 >= (walks["terrain"] == t).sum()
    ]
    left_out = sorted(set(c.terrains) - set(kept))
    note = f"; left out (falls): {', '.join(left_out)}" if left_out else ""
    if waiting:
        note += f"; seed {', '.join(map(str, waiting))} not yet tested on every terrain"
    up = [t for t in kept if t in paper.UPSTAIRS_TERRAINS]
    others = [t for t in kept if t not in paper.UPSTAIRS_TERRAINS]
    parts = []
    for label, measure in zip(labels, ("mean_power_w", "mean_wsm_m"), strict=True):
        if not up or not others:
            seeds = walks["seed"].nunique()
            parts.append(
                Part(
                    label, "none", f"{label}: no upstairs terrain walked without falls{note}", seeds
                )
            )
            continue
        means = standing.groupby("terrain")[measure].mean()
        top_up = max(up, key=lambda t: means[t])
        top_other = max(others, key=lambda t: means[t])
        compared = standing[standing["terrain"].isin([top_up, top_other])]
        seeds = int(compared.groupby("terrain")["seed"].nunique().min())
        a, b = (_per_seed(compared[compared["terrain"] == t], measure) for t in (top_up, top_other))
        rise = (means[top_up] - means[top_other]) / means[top_other]
        low, high = (x / means[top_other] for x in nested_difference_interval(a, b))
        outcome = outcome_of(rise, low, high, RELATIVE_EFFECT)
        text = (
            f"{label}: {top_up} {means[top_up]:.3g} vs {top_other} {means[top_other]:.3g} "
            f"({rise:+.0%}){note}"
        )
        parts.append(Part(label, outcome, text, seeds))
    return parts


def _per_seed(walks: pd.DataFrame, measure: str) -> list[np.ndarray]:
    """A walking measure's values grouped by seed (``nested_difference_interval``'s samples)."""
    return [g[measure].dropna().to_numpy() for _, g in walks.groupby("seed")]


ALGORITHM_ORDER = ("sac", "ddpg", "td3")
"""Table 5's order, best first."""


def judge_algorithm_order(c: paper.Claim, data: StudyData) -> list[Part]:
    """SAC beats DDPG and DDPG beats TD3 in the runs' ``final_reward`` (group 2, flat), paired
    over seeds: the training episodes' return, or the mean action's where the study is read so
    (``StudyData.with_mean_action_reward``)."""
    return [
        _gain_part(
            f"{a.upper()} > {b.upper()}",
            data,
            "final_reward",
            "reward_ceiling",
            {
                a.upper(): {"group": 2, "terrain": "flat", "algorithm": a},
                b.upper(): {"group": 2, "terrain": "flat", "algorithm": b},
            },
        )
        for a, b in zip(ALGORITHM_ORDER, ALGORITHM_ORDER[1:], strict=False)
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
        seed = f" (seed {m['seed']})" if "seed" in m else ""
        text = (
            f"{t}{seed}: {m['agents']:g} agents take {ratio:.2f} of the time "
            f"(paper {parallel / single:.2f} with {paper.PARALLEL_AGENTS})"
        )
        projected = m.get("projected_speed_up", {}).get(str(paper.PARALLEL_AGENTS))
        if projected is not None:
            text += f"; Amdahl projects {1 / projected:.2f} with {paper.PARALLEL_AGENTS}"
        if m.get("independent_agents") is False:
            text += "; its agents repeated one stream of experience (times only)"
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
    """One claims-table row: the claim, the paper's value, ours, the seeds (of the part judged
    over the fewest, as the verdict counts them) and the verdict, the files that show it and
    the rows of ``docs/interpretations.md`` it rests on."""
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
        "seeds": min((p.seeds for p in parts if p.outcome is not None), default=0),
        "verdict": result,
        "shown_in": ";".join(s.format(profile=data.profile) for s in c.shown_in),
        "key": c.key,
        "interpretations": ";".join(str(row) for row in c.rests_on),
    }


def h_reading_claims() -> list[paper.Claim]:
    """The stairs claims judged again with h read as a flight's rise (``terrain.H_READINGS``):
    the claims of groups 1 and 2 that include an ascent of stairs. The gain and success claims
    are judged on the terrains where the study trains groups 1 and 2 under that reading
    (``H_READING_TERRAINS``); the claim that compares terrains (which costs most) on those and
    on the terrains h does not shape (``terrain.shaped_by_h``), which are the same under
    either reading."""
    claims = []
    for c in paper.CLAIMS:
        stairs = tuple(t for t in c.terrains if t in H_READING_TERRAINS)
        if not stairs or not set(c.groups) <= {1, 2}:
            continue
        if c.kind in ("reward_gain", "success"):
            terrains, text = stairs, f"{c.text} (h read as a flight's rise)"
        elif c.kind == "costliest_terrain":
            terrains = tuple(t for t in c.terrains if t in stairs or not shaped_by_h(t))
            text = f"{c.text} (h read as a flight's rise; against the terrains h does not shape)"
        else:
            continue
        claims.append(replace(c, key=f"{c.key}_hflight", text=text, terrains=terrains))
    return claims


SUCCESS_KINDS = ("success", "fails_where_ga_succeeds", "success_count_gain")
"""The claim kinds that read a run's success, judged under both of its readings."""


SECOND_READINGS: dict[str, tuple[str, Callable[[StudyData], StudyData]]] = {
    **{
        kind: ("success read on the walking test", StudyData.with_tested_success)
        for kind in SUCCESS_KINDS
    },
    **{
        kind: ("reward read with the mean action", StudyData.with_mean_action_reward)
        for kind in ("reward_gain", "algorithm_order")
    },
}
"""Claim kind → the other reading of what it measures (its name, the study read that way):
success on each run's walking test (the policy's mean action) instead of its training
episodes, and the reward (§4.2's and §4.3's gains, Table 5's order) as the final policy's
mean-action return instead of the training episodes' (which sample SAC's actions at α = 0.2
and add DDPG's and TD3's noise)."""


def second_reading(c: paper.Claim, data: StudyData) -> str | None:
    """A claim judged again under its kind's other reading (``SECOND_READINGS``): the reading's
    name, then its verdict and findings; None for a claim read one way."""
    if c.kind not in SECOND_READINGS:
        return None
    name, read = SECOND_READINGS[c.kind]
    row = judge(c, read(data))
    judged = f"{row['verdict']}: {row['ours']}" if row["ours"] else row["verdict"]
    return f"{name} — {judged}"


SETTINGS_READ: dict[str, dict[str, tuple[Any, ...]]] = {
    "algorithm_order": {"algorithm": ALGORITHM_ORDER},
    "speed_tracking": {"desired_speed_m_s": tuple(paper.AVERAGE_SPEEDS_M_S)},
    "speed_trend": {"desired_speed_m_s": tuple(paper.AVERAGE_SPEEDS_M_S)},
    "push_stability": {"pushes": (False, True)},
}
"""Claim kind → the run settings its judge reads besides ``DEFAULT_SETTINGS``."""


READS_NO_RUNS_END = ("parallel_speedup", "reward_constituents")
"""Claim kinds that read nothing of how a run ended: §4.7's wall times, Fig. 11's shares."""


def runs_read(c: paper.Claim, data: StudyData) -> pd.DataFrame:
    """The rows of ``data.runs`` that a claim is judged on: its groups on its terrains, under
    each of the settings its kind reads (``SETTINGS_READ``)."""
    varied = SETTINGS_READ.get(c.kind, {})
    settings = [dict(zip(varied, values, strict=True)) for values in product(*varied.values())]
    return pd.concat(
        [
            _select(data.runs, group=g, terrain=t, **chosen)
            for g in c.groups
            for t in c.terrains
            for chosen in settings
        ]
    )


def _kind_label(kind: Any) -> str:
    """A kind of run (a row of ``data.late_rises``) in words: what differs from Fig. 5's runs."""
    words = [f"group {kind.group} on {kind.terrain}"]
    if kind.algorithm != DEFAULT_SETTINGS["algorithm"]:
        words.append(kind.algorithm.upper())
    if not math.isclose(kind.desired_speed_m_s, DEFAULT_SETTINGS["desired_speed_m_s"]):
        words.append(f"{kind.desired_speed_m_s:g} m/s")
    if kind.pushes:
        words.append("with pushes")
    return ", ".join(words)


def still_learning(c: paper.Claim, data: StudyData) -> str | None:
    """The kinds of run a claim is judged on whose reward still rose by ``MIN_EFFECT`` of the
    ceiling over their last fifth of training (``data.late_rises``, the mean over their seeds),
    so that a larger budget could move its verdict; None when none did, or when the claim reads
    nothing of how a run ended."""
    if c.kind in READS_NO_RUNS_END:
        return None
    rises = late_rises(runs_read(c, data))
    rising = rises[rises["mean_late_rise"] >= MIN_EFFECT]
    if rising.empty:
        return None
    kinds = "; ".join(
        f"{_kind_label(kind)} +{kind.mean_late_rise:.3f} ({kind.seeds} seeds)"
        for kind in rising.itertuples()
    )
    return f"{kinds}: of the reward ceiling, over the last fifth of training"


def claims_table(profile: str, seeds: Iterable[int], root=None) -> pd.DataFrame:
    """One row per claim of ``paper.CLAIMS``, judged on the store's runs of ``seeds``, then a
    row per stairs claim judged on the runs that read h as a flight's rise (``h_reading``).
    A claim with a second reading of what it measures is also judged under it
    (``second_reading``); the kinds of run behind a verdict that were still learning when their
    budget ran out are named beside it (``still_learning``)."""
    data = study_data(profile, seeds, root)
    flight = data.of_h_reading("flight")
    beside = aggregate_notes(aggregates(data))
    rows = [
        {
            **judge(c, data),
            "h_reading": DEFAULT_H_READING,
            "aggregate": beside.get(c.key),
            "second_reading": second_reading(c, data),
            "still_learning": still_learning(c, data),
        }
        for c in paper.CLAIMS
    ]
    rows += [
        {
            **judge(c, flight),
            "h_reading": "flight",
            "second_reading": second_reading(c, flight),
            "still_learning": still_learning(c, flight),
        }
        for c in h_reading_claims()
    ]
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
        interval = (
            f"[{poi['low']:.2f}, {poi['high']:.2f}]"
            if np.isfinite(poi["low"])
            else f"(no interval below {MIN_SEEDS} seeds)"
        )
        notes[key] = (
            f"P(group {new} > group {old}) = {poi['value']:.2f} {interval}; "
            f"IQM {iqm_new:.2f} vs {iqm_old:.2f} "
            f"of the ceiling ({int(poi['seeds'])} seeds × {len(FIG5_TERRAINS)} terrains)"
        )
    return notes
