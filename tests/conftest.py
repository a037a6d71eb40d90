"""Shared fixtures: environments are closed after each test."""

import pytest

from evogait.env import EnvConfig, QuadrupedEnv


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
