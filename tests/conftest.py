"""Shared fixtures: environments are closed after each test; figures are drawn off screen and
closed; one trained smoke run serves every module that reads a stored run."""

import shutil

import matplotlib
import matplotlib.pyplot as plt
import pytest

from evogait.learn.config import make_run_config
from evogait.learn.training import train
from evogait.sim.env import EnvConfig, QuadrupedEnv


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
