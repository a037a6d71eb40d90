"""What a run's configuration builds: the learner of Table 4 (and Table 5's DDPG and TD3), the
reference generator it starts from (φ0, v_a = 0) and the environment of its fitness episodes."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import torch
from stable_baselines3 import DDPG, SAC, TD3
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.vec_env import DummyVecEnv

from evogait.gait.reference import ReferenceGenerator
from evogait.learn.config import RunConfig
from evogait.learn.sac import FastSAC
from evogait.sim.env import EnvConfig
from evogait.sim.robot import get_robot

ACTIVATIONS = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}


Learner = SAC | TD3
"""The off-policy learners of Table 5 (DDPG is a TD3 in stable-baselines3)."""


ALGORITHM_CLASSES: dict[str, type[SAC] | type[TD3]] = {"sac": FastSAC, "td3": TD3, "ddpg": DDPG}


def base_reference(config: RunConfig) -> ReferenceGenerator:
    """φ0's generator (v_a = 0) with the run's reference settings for its robot: the fixed
    reference of groups 0 and 1, the start of the others."""
    return ReferenceGenerator.for_robot(get_robot(config.env.robot), config.reference)


def fitness_env_config(config: RunConfig) -> EnvConfig:
    """The environment of fitness episodes: the run's, N_EC_step long, and under the ``paired``
    rule with the seeded start-state noise that the candidates of an update share."""
    if config.update is None:
        return config.env
    noise = config.update.fitness_start_noise_rad if config.update.selection == "paired" else 0.0
    return replace(
        config.env, episode_steps=config.update.fitness_steps, initial_joint_noise_rad=noise
    )


def make_model(
    config: RunConfig,
    env: DummyVecEnv,
    buffer_size: int | None = None,
    algorithm_class: type[SAC] | type[TD3] | None = None,
    seed: int | None = None,
) -> Learner:
    """The RL learner with Table 4's settings (two hidden layers, tanh) for ``config.algorithm``
    (``buffer_size`` overrides the schedule's, for a model that only evaluates;
    ``algorithm_class`` the class, e.g. stable-baselines3's own SAC for comparison; ``seed``
    the run's unless given: stable-baselines3 reseeds Python, NumPy, torch, the action space and
    ``env`` with it, so each agent of a team passes its own)."""
    s, p = config.sac, config.schedule
    kwargs: dict[str, Any] = dict(
        learning_rate=s.learning_rate,
        buffer_size=p.buffer_size if buffer_size is None else buffer_size,
        learning_starts=p.learning_starts // config.agents,
        batch_size=p.batch_size,
        tau=s.tau,
        gamma=s.gamma,
        train_freq=s.train_freq,
        gradient_steps=s.gradient_steps,
        policy_kwargs=dict(
            net_arch=[p.hidden_units, p.hidden_units], activation_fn=ACTIVATIONS[s.activation]
        ),
        seed=config.seed if seed is None else seed,
        device="cpu",
        verbose=0,
    )
    if config.algorithm == "sac":
        kwargs["ent_coef"] = s.ent_coef
    else:
        (dim,) = env.action_space.shape or (0,)
        kwargs["action_noise"] = NormalActionNoise(
            np.zeros(dim), s.deterministic_exploration_std * np.ones(dim)
        )
    cls = algorithm_class or ALGORITHM_CLASSES[config.algorithm]
    model = cls("MlpPolicy", env, **kwargs)
    # A logger with no outputs: stable-baselines3's default one makes an empty /tmp/SB3-<time>
    # folder for every learner, and nothing reads what it records.
    model.set_logger(Logger(folder=None, output_formats=[]))
    return model
