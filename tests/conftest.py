"""Shared fixtures: environments are closed after each test; figures are drawn off screen and
closed; one trained smoke run serves every module that reads a stored run."""

import shutil

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pytest

from evogait.learn.config import make_run_config
from evogait.learn.training import train
from evogait.sim.env import EnvConfig, QuadrupedEnv
from evogait.sim.robot import GO1


@pytest.fixture
def make_quadruped():
    """Factory for environments from EnvConfig overrides, closed at teardown."""
    made = []

    def factory(reference=None, **overrides):
        env = QuadrupedEnv(EnvConfig(**overrides), reference)
        made.append(env)
        return env

    yield factory
    for env in made:
        env.close()


@pytest.fixture
def close_figures():
    """Figures on the Agg backend, all closed after the test (``pytestmark`` of the plot tests)."""
    matplotlib.use("Agg")
    yield
    plt.close("all")


@pytest.fixture(scope="session")
def _trained_smoke_store(tmp_path_factory):
    root = tmp_path_factory.mktemp("trained")
    config = make_run_config(2, "flat", 0, "smoke")
    train(config, root=root, progress=False)
    return root, config


@pytest.fixture(scope="module")
def smoke_store(_trained_smoke_store, tmp_path_factory):
    """(store root, config) of a complete smoke run of group 2 on flat ground: trained once per
    test process, copied afresh for each module, which may write records into it."""
    trained, config = _trained_smoke_store
    root = tmp_path_factory.mktemp("store") / "results"
    shutil.copytree(trained, root)
    return root, config


@pytest.fixture(scope="session")
def _trained_two_seed_store(_trained_smoke_store, tmp_path_factory):
    trained, first = _trained_smoke_store
    root = shutil.copytree(trained, tmp_path_factory.mktemp("two_seeds") / "results")
    second = make_run_config(2, "flat", 1, "smoke")
    train(second, root=root, progress=False)
    return root, first, second


@pytest.fixture
def two_seed_store(_trained_two_seed_store, tmp_path):
    """(store root, seed 0's config, seed 1's config) of complete smoke runs of group 2 on flat
    ground: the store of ``smoke_store`` with seed 1 trained beside, copied afresh per test."""
    trained, first, second = _trained_two_seed_store
    return shutil.copytree(trained, tmp_path / "results"), first, second


@pytest.fixture
def riser_trace() -> dict[str, np.ndarray]:
    """Front feet over up-downstairs' first riser (0.5 m, 0.15 m), hind feet short of it."""
    r = GO1.legs.foot_radius_m
    feet = np.zeros((3, 4, 3))
    feet[:, :, 2] = r  # soles on the ground
    feet[:, 2:, 0] = [[0.20, 0.20], [0.20, 0.40], [0.35, 0.48]]  # hind feet up to the riser face
    feet[1, 2:, 2] = [r + 0.30, r + 0.07]  # RR lifts 0.30 m outside the approach, RL 0.07 inside
    feet[:, :2, 0] = [[0.45, 0.45], [0.49, 0.49], [0.70, 0.60]]  # front feet onto the tread
    feet[1, :2, 2] = [r + 0.16, r + 0.12]
    feet[2, :2, 2] = r + 0.15
    base = np.array([[0.1, 0, 0.25], [0.3, 0, 0.27], [0.45, 0, 0.3]])
    return {"foot_positions_m": feet, "base_position_m": base}
