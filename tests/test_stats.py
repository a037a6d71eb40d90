"""``study.stats`` on literal arrays and tables: bootstrap intervals, paired comparisons, the
aggregates across tasks and the verdict rules (no store, no file)."""

import numpy as np
import pytest

from evogait.study import claims, stats
from evogait.study.stats import Part


def test_bootstrap_interval_brackets_the_mean():
    values = np.random.default_rng(0).normal(10.0, 1.0, 50)
    low, high = stats.mean_interval(values)
    assert low < values.mean() < high and high - low < 1.0
    assert np.isnan(stats.mean_interval(np.array([1.0, 2.0]))).all()  # below MIN_SEEDS
    assert stats.mean_interval([3.0, 3.0, 3.0]) == (3.0, 3.0)
    low, high = stats.difference_interval([5.0, 6.0, 7.0, 6.5], [1.0, 2.0, 1.5])
    assert 3.0 < low < 4.9 < high


@pytest.mark.parametrize(
    ("parts", "verdict"),
    [
        ([Part("a", "holds", "x", 3), Part("b", "holds", "y", 5)], "reproduced"),
        ([Part("a", "opposite", "x", 3)], "contradicted"),
        ([Part("a", "holds", "x", 3), Part("b", "opposite", "y", 3)], "partly"),
        ([Part("a", "short", "x", 3), Part("b", "none", "y", 3)], "partly"),
        ([Part("a", "none", "x", 3), Part("b", "opposite", "y", 3)], "not reproduced"),
        ([Part("a", "holds", "x", 3), Part("b", None)], "incomplete: 1 of 2 parts not yet run"),
        ([Part("a", None), Part("b", None)], "not yet run"),
        ([Part("a", None, "group 2 not yet run")], "incomplete: 1 of 1 parts not yet run"),
        ([Part("a", "holds", "x", 1)], "reproduced (1 seed: indicative)"),
        (
            [Part("a", "holds", "x", 2), Part("b", "holds", "y", 5)],
            "reproduced (2 seeds: indicative)",
        ),
    ],
)
def test_verdict_from_the_parts_of_a_claim(parts, verdict):
    assert stats.verdict(parts) == verdict


@pytest.mark.parametrize(
    ("differences", "outcome"),
    [
        ([0.20, 0.22, 0.18, 0.21], "holds"),
        ([0.02, 0.03, 0.025, 0.02], "short"),  # significant but below MIN_EFFECT
        ([0.30, -0.25, 0.10, -0.05], "none"),  # positive mean, interval across 0: chance
        ([-0.20, -0.22, -0.18], "opposite"),
        ([0.0, 0.01, -0.02, 0.0], "none"),
        ([0.20], "holds"),  # one seed: the mean alone
        ([-0.06], "opposite"),
        ([0.03], "none"),
    ],
)
def test_paired_comparison_needs_an_interval_above_zero_and_the_minimum_effect(
    differences, outcome
):
    assert stats.compare(differences, claims.MIN_EFFECT)[0] == outcome


def test_the_hierarchical_interval_widens_with_the_seeds_disagreement():
    rng = np.random.default_rng(1)
    agreeing = [0.10 + 0.01 * rng.standard_normal(10) for _ in range(3)]
    one_seed_carries = [0.30 + 0.01 * rng.standard_normal(10)] + [
        0.0 + 0.01 * rng.standard_normal(10) for _ in range(2)
    ]
    low, high = stats.nested_difference_interval(agreeing)
    assert 0.09 < low < 0.10 < high < 0.11
    pooled = stats.mean_interval(np.concatenate(one_seed_carries))
    nested = stats.nested_difference_interval(one_seed_carries)
    assert pooled[0] > 0.05 and nested[0] < 0.01  # episodes alone would call it a rise
    assert nested[1] - nested[0] > 2 * (pooled[1] - pooled[0])
    a, b = [np.array([5.0, 6.0, 7.0, 6.5])], [np.array([1.0, 2.0, 1.5])]
    assert stats.nested_difference_interval(a, b) == stats.difference_interval(a[0], b[0])
    assert stats.nested_difference_interval(a + [np.array([9.0, 9.5, 8.0])], b)[1] > 6.5


def test_a_comparison_over_episodes_of_several_seeds_bootstraps_the_seeds_too():
    rise = np.r_[np.full(10, 0.30), np.full(20, 0.0)] + 0.01 * np.sin(np.arange(30))
    seeds = np.repeat([0, 1, 2], 10)
    assert stats.compare(rise, 0.05)[0] == "holds"
    outcome, text = stats.compare(rise, 0.05, seeds)
    assert outcome == "none" and text.endswith("n=30 in 3 seeds")


def test_interquartile_mean_and_probability_of_improvement_on_literal_scores():
    scores = np.array([[0.0, 1.0], [2.0, 3.0], [4.0, 100.0], [5.0, 6.0]])  # 4 runs × 2 tasks
    assert stats.interquartile_mean(scores) == pytest.approx(np.mean([2, 3, 4, 5]))
    better, worse = np.array([[0.9, 0.8], [0.7, 0.6]]), np.array([[0.1, 0.2], [0.3, 0.6]])
    # task 0: every pair better; task 1: 3 of 4 better and one tie (0.6 = 0.6)
    assert stats.probability_of_improvement(better, worse) == pytest.approx((1.0 + 3.5 / 4) / 2)
    assert stats.probability_of_improvement(worse, better) == pytest.approx(1 - (1.0 + 3.5 / 4) / 2)
    profile = stats.performance_profile(better, np.array([0.0, 0.65, 1.0]))
    assert list(profile) == [1.0, 0.75, 0.0]


def test_stratified_bootstrap_keeps_the_tasks_and_brackets_the_estimate():
    rng = np.random.default_rng(1)
    scores = rng.normal([0.2, 0.8], 0.05, size=(10, 2))
    low, high = stats.stratified_bootstrap_interval(stats.interquartile_mean, scores)
    assert low < stats.interquartile_mean(scores) < high
    # the tasks are kept: resampled means of task 1 never mix in task 0's runs
    task_means = []
    stats.stratified_bootstrap_interval(
        lambda s: task_means.append(s[:, 1].mean()) or 0.0, scores, resamples=200
    )
    assert min(task_means) > 0.6
    assert np.isnan(stats.stratified_bootstrap_interval(np.mean, scores[:2])).all()


def test_a_part_with_an_unknown_outcome_is_refused():
    with pytest.raises(ValueError, match=r"unknown outcome 'hold'; choose one of \('holds'"):
        Part("flat", "hold")


@pytest.mark.parametrize(
    ("share", "outcome"),
    [(8 / 10, "holds"), (4 / 5, "holds"), (0.79, "short"), (0.21, "short"), (2 / 10, "opposite")],
)
def test_a_share_on_a_bound_falls_on_its_side(share, outcome):
    """2 of 10 episodes is 1 − 0.8 to the rule, though not to floating point (0.19999…)."""
    assert 1 - stats.SHARE != 0.2
    assert stats.share_outcome(share) == outcome
