"""Statistics on arrays and tables, with no file access (as rliable's ``metrics``): bootstrap
intervals, paired comparisons, the aggregates of few-seed evaluation (IQM, probability of
improvement, performance profiles), Amdahl's law, and the verdict rules of ``docs/claims.md``."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy import stats


def mean_interval(values: Sequence[float], confidence: float = 0.95) -> tuple[float, float]:
    """95 % BCa bootstrap interval of the mean (``scipy.stats.bootstrap``, fixed seed); (nan,
    nan) below ``MIN_SEEDS`` values; the point itself when every value is equal."""
    return difference_interval(values, None, confidence)


def difference_interval(
    a: ArrayLike, b: ArrayLike | None, confidence: float = 0.95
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


def nested_difference_interval(
    a: Sequence[ArrayLike],
    b: Sequence[ArrayLike] | None = None,
    confidence: float = 0.95,
) -> tuple[float, float]:
    """95 % interval of mean(a) − mean(b) (of mean(a) when ``b`` is None) where each sample is
    values nested in groups, a walking test's episodes within the seeds of its policies: the
    hierarchical bootstrap, which resamples a sample's groups and then the values within each
    group picked, so that seed-to-seed differences widen the interval as much as they should
    (percentile interval, fixed seed). With one group in every sample it is
    ``difference_interval`` of the values."""
    given = [a] if b is None else [a, b]
    arrays = [[np.asarray(g, dtype=float) for g in s] for s in given]
    samples = [[g for g in s if g.size] for s in arrays]
    if any(not s for s in samples):
        return float("nan"), float("nan")
    if all(len(s) == 1 for s in samples):
        return difference_interval(samples[0][0], None if b is None else samples[1][0], confidence)
    rng = np.random.default_rng(0)

    def resampled_mean(groups: list[np.ndarray]) -> float:
        picked = rng.integers(len(groups), size=len(groups))
        return float(np.concatenate([rng.choice(groups[i], len(groups[i])) for i in picked]).mean())

    means = np.array(
        [
            resampled_mean(samples[0]) - (resampled_mean(samples[1]) if b is not None else 0.0)
            for _ in range(4999)
        ]
    )
    tail = (1 - confidence) / 2
    low, high = np.quantile(means, [tail, 1 - tail])
    return float(low), float(high)


def amdahl_speed_up(serial_fraction: float, agents):
    """Amdahl's law: the speed-up of ``agents`` over one when ``serial_fraction`` of one
    process's time does not parallelise."""
    return 1 / (serial_fraction + (1 - serial_fraction) / agents)


def measured_serial_fraction(speed_up: float, agents: int) -> float:
    """The serial fraction that a measured ``speed_up`` of ``agents`` implies by Amdahl's law
    (Karp and Flatt's experimentally determined serial fraction): everything that did not
    scale, whether serial by design, waiting or contention."""
    return (1 / speed_up - 1 / agents) / (1 - 1 / agents)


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


# -- verdicts --------------------------------------------------------------------------------
MIN_SEEDS = 3
"""Fewer seeds (or samples) than this give no interval, and a verdict marked "indicative"."""


SHARE = 0.8
"""A yes/no property holds when this share of seeds (or episodes) has it (issue 10's 8 of 10;
the same share as ``SUCCESS_SURVIVAL``), and its opposite holds at 1 − SHARE or less."""


OUTCOMES = ("holds", "short", "opposite", "none")
"""Of one part of a claim: it holds; the right direction but short of the rule; the opposite
holds; no evidence either way."""


@dataclass(frozen=True)
class Part:
    """One part of a claim (a terrain, a speed step, a measure): its outcome (None while its
    runs are missing), what was found, and how many seeds it rests on."""

    label: str
    outcome: str | None
    text: str = ""
    seeds: int = 0

    def __post_init__(self) -> None:
        if self.outcome is not None and self.outcome not in OUTCOMES:
            raise ValueError(f"unknown outcome {self.outcome!r}; choose one of {OUTCOMES}")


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


def compare(
    differences: Sequence[float], min_effect: float, seeds: Sequence[int] | None = None
) -> tuple[str, str]:
    """Outcome (``outcome_of``) and description of a paired comparison: ``differences`` per
    seed (or episode), already on the claim's scale, with the 95 % BCa interval of their mean;
    episodes of several ``seeds`` (each difference's) get the hierarchical interval
    (``nested_difference_interval``)."""
    d = np.asarray(differences, dtype=float)
    mean = float(d.mean())
    if seeds is None or len(set(seeds)) < 2:
        low, high = mean_interval(list(d))
        n = f"n={len(d)}"
    else:
        labels = np.asarray(seeds)
        by_seed = [d[labels == s] for s in np.unique(labels)]
        low, high = nested_difference_interval(by_seed)
        n = f"n={len(d)} in {len(by_seed)} seeds"
    interval = f" [{low:+.3f}, {high:+.3f}]" if np.isfinite(low) else ""
    return outcome_of(mean, low, high, min_effect), f"{mean:+.3f}{interval}, {n}"


def share_outcome(share: float, opposite: str = "opposite") -> str:
    """A yes/no property over seeds or episodes: holds at ``SHARE`` or more, ``opposite`` at
    1 − ``SHARE`` or less, "short" between (a share on a bound, 2 of 10 say, is on its side,
    though 1 − 0.8 is 0.19999… in floating point)."""
    if share >= SHARE or np.isclose(share, SHARE):
        return "holds"
    return opposite if share <= 1 - SHARE or np.isclose(share, 1 - SHARE) else "short"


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
