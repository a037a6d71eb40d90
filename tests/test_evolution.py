"""Ask/tell optimizers of Algorithm 1 (GA) and §4.4 (uniform, normal update rules)."""

import json

import numpy as np
import pytest

from evogait.gait.evolution import (
    GAConfig,
    GeneticAlgorithm,
    NormalUpdate,
    UniformUpdate,
    make_optimizer,
)

METHODS = ["ga", "uniform", "normal"]
DIM = 12


def quadratic_fitness(population: np.ndarray) -> np.ndarray:
    return -np.sum((population - 0.05) ** 2, axis=1)


def run(opt, generations: int) -> list[np.ndarray]:
    asked = []
    for _ in range(generations):
        x = opt.ask()
        asked.append(x)
        opt.tell(quadratic_fitness(x))
    return asked


@pytest.mark.parametrize("method", METHODS)
def test_ask_tell_contract(method):
    opt = make_optimizer(method, DIM, seed=3)
    assert opt.generation == 0 and opt.best_fitness == -np.inf
    np.testing.assert_array_equal(opt.best_parameters, np.zeros(DIM))
    x = opt.ask()
    assert x.shape == (40, DIM) and x.dtype == np.float64
    np.testing.assert_array_equal(opt.ask(), x)  # asking again gives the same generation
    f = quadratic_fitness(x)
    opt.tell(f)
    assert opt.generation == 1
    assert opt.best_fitness == f.max()
    np.testing.assert_array_equal(opt.best_parameters, x[np.argmax(f)])
    run(opt, 5)
    assert opt.best_fitness >= f.max()  # best ever never gets worse


@pytest.mark.parametrize("method", METHODS)
def test_equal_seeds_are_deterministic(method):
    a = run(make_optimizer(method, DIM, seed=7), 4)
    b = run(make_optimizer(method, DIM, seed=7), 4)
    c = run(make_optimizer(method, DIM, seed=8), 4)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[-1], c[-1])


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("mid_generation", [False, True])
def test_json_state_round_trip_continues_identically(method, mid_generation):
    reference = make_optimizer(method, DIM, seed=11)
    run(reference, 3)
    if mid_generation:
        reference.ask()
    state = json.loads(json.dumps(reference.state_dict()))
    resumed = make_optimizer(method, DIM, seed=999)
    resumed.load_state_dict(state)
    assert resumed.generation == reference.generation
    for x, y in zip(run(reference, 3), run(resumed, 3), strict=True):
        np.testing.assert_array_equal(x, y)
    assert resumed.best_fitness == reference.best_fitness
    np.testing.assert_array_equal(resumed.best_parameters, reference.best_parameters)


def test_state_of_another_optimizer_is_rejected():
    state = make_optimizer("ga", DIM, seed=0).state_dict()
    with pytest.raises(ValueError, match="state is for"):
        make_optimizer("normal", DIM, seed=0).load_state_dict(state)
    with pytest.raises(ValueError, match="state is for"):
        make_optimizer("ga", DIM, seed=0, initial_sigma=1.0).load_state_dict(state)


@pytest.mark.parametrize("method", METHODS)
def test_bad_tell_is_an_error(method):
    opt = make_optimizer(method, DIM, seed=0)
    with pytest.raises(ValueError, match="without a prior ask"):
        opt.tell(np.zeros(40))
    opt.ask()
    with pytest.raises(ValueError, match="expects 40"):
        opt.tell(np.zeros(39))
    bad = np.zeros(40)
    bad[5] = np.nan
    with pytest.raises(ValueError, match="finite"):
        opt.tell(bad)
    bad[5] = np.inf
    with pytest.raises(ValueError, match="finite"):
        opt.tell(bad)
    opt.tell(np.zeros(40))  # a failed tell leaves the generation open
    assert opt.generation == 1


def test_factory_names_and_errors():
    assert isinstance(make_optimizer("ga", DIM, 0), GeneticAlgorithm)
    assert isinstance(make_optimizer("uniform", DIM, 0), UniformUpdate)
    assert isinstance(make_optimizer("normal", DIM, 0, sigma=0.1), NormalUpdate)
    with pytest.raises(ValueError, match="'ga', 'normal', 'uniform'"):
        make_optimizer("cmaes", DIM, 0)
    with pytest.raises(ValueError, match=r"malformed GAConfig: unknown keys \['sigma'\]"):
        make_optimizer("ga", DIM, 0, sigma=0.1)


def test_ga_schedule_and_structure():
    opt = GeneticAlgorithm(DIM, seed=0, config=GAConfig())
    first = opt.ask()
    np.testing.assert_array_equal(first[0], np.zeros(DIM))  # the initial vector is evaluated
    assert 0.015 < np.std(first[1:]) < 0.025
    f = quadratic_fitness(first)
    opt.tell(f)
    second = opt.ask()
    np.testing.assert_array_equal(second[:4], first[np.argsort(-f)[:4]])  # elites kept
    assert opt.sigma == pytest.approx(0.02 * 0.99)
    opt.tell(quadratic_fitness(second))
    opt.generation = 1000
    assert opt.sigma == 0.005


def test_update_rules_sample_around_best():
    uniform = UniformUpdate(DIM, seed=0)
    x = uniform.ask()
    assert np.all((x >= 0.0) & (x <= 0.01))
    normal = NormalUpdate(DIM, seed=0)
    normal.set_best(np.full(DIM, 1.0), fitness=5.0)
    x = normal.ask()
    assert abs(np.mean(x) - 1.0) < 0.002 and 0.008 < np.std(x) < 0.012
    normal.tell(np.zeros(40))  # worse than the recorded baseline: best stays
    np.testing.assert_array_equal(normal.best_parameters, np.full(DIM, 1.0))
    assert normal.best_fitness == 5.0


def rastrigin(x: np.ndarray) -> np.ndarray:
    return 10 * x.shape[-1] + np.sum(x * x - 10 * np.cos(2 * np.pi * x), axis=-1)


@pytest.mark.slow
def test_ga_beats_random_search_on_rastrigin():
    box, generations, population = 5.12, 50, 40
    ga_best, random_best = [], []
    for seed in range(5):
        rng = np.random.default_rng(100 + seed)
        start = rng.uniform(-box, box, DIM)
        opt = make_optimizer("ga", DIM, seed, initial=start, initial_sigma=1.0, sigma_decay=0.97)
        for _ in range(generations):
            x = opt.ask()
            opt.tell(-rastrigin(x))
        ga_best.append(-opt.best_fitness)
        samples = rng.uniform(-box, box, (generations * population, DIM))
        random_best.append(rastrigin(samples).min())
    ga_best, random_best = np.array(ga_best), np.array(random_best)
    assert ga_best.mean() < random_best.mean()
    assert np.sum(ga_best < random_best) >= 4
