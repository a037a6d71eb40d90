"""Algorithm 3: stable-baselines3 SAC learning joint increments on a reference that the genetic
algorithm (Algorithms 1-2) improves every N_updateRAG steps, both sharing one replay buffer.

The two learners are locked in turn. Between reference updates SAC trains on the environment
with the current reference fixed; at an update the policy is frozen and the optimizer evaluates
candidate references, each by one episode of N_EC_step steps with the frozen policy (Algorithm
2), every transition going into SAC's replay buffer. An update starts with one baseline episode
of the current reference (Algorithm 1, line 4); how it accepts a candidate is the run's
selection rule (``experiments.UpdateSettings``: the paper's, or paired re-evaluation).

Resume: the run checkpoints every ``checkpoint_every_steps`` and at every update (policy,
optimizers, replay buffer, reference, optimizer state, every random generator). Training
episodes are cut at these boundaries in every run, interrupted or not, so a resumed run computes
exactly what an uninterrupted one does.
"""

from __future__ import annotations

import json
import random
import sys
import time
from dataclasses import dataclass, replace
from typing import Any, cast

import numpy as np
import torch
from stable_baselines3 import DDPG, SAC, TD3
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.vec_env import DummyVecEnv
from tqdm import tqdm

from . import checkpoint
from .env import EnvConfig, QuadrupedEnv
from .experiments import RunConfig
from .fitness import FitnessEvaluator
from .reference import ReferenceGenerator
from .reference_update import ReferenceUpdater
from .rewards import RewardWeights
from .robot import get_robot
from .sac import FastSAC
from .store import CorruptRunError, RunFolder, read_json, read_table, write_json, write_table

ACTIVATIONS = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}
Learner = SAC | TD3
"""The off-policy learners of Table 5 (DDPG is a TD3 in stable-baselines3)."""
ALGORITHM_CLASSES: dict[str, type[SAC] | type[TD3]] = {"sac": FastSAC, "td3": TD3, "ddpg": DDPG}
TERM_NAMES = tuple(RewardWeights().as_dict())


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
) -> Learner:
    """The RL learner with Table 4's settings (two hidden layers, tanh) for ``config.algorithm``
    (``buffer_size`` overrides the schedule's, for a model that only evaluates;
    ``algorithm_class`` the class, e.g. stable-baselines3's own SAC for comparison)."""
    s, p = config.sac, config.schedule
    kwargs: dict[str, Any] = dict(
        learning_rate=s.learning_rate,
        buffer_size=p.buffer_size if buffer_size is None else buffer_size,
        learning_starts=p.learning_starts,
        batch_size=p.batch_size,
        tau=s.tau,
        gamma=s.gamma,
        train_freq=s.train_freq,
        gradient_steps=s.gradient_steps,
        policy_kwargs=dict(
            net_arch=[p.hidden_units, p.hidden_units], activation_fn=ACTIVATIONS[s.activation]
        ),
        seed=config.seed,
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
    return cls("MlpPolicy", env, **kwargs)


class EpisodeRecorder(BaseCallback):
    """Sums every weighted reward term over each training episode (for Fig. 5 and Fig. 11)."""

    def __init__(self, trainer: Trainer):
        super().__init__()
        self.trainer = trainer
        self._reset_sums()

    def _reset_sums(self) -> None:
        self.sums = dict.fromkeys(TERM_NAMES, 0.0)
        self.length = 0
        self.start_x = 0.0

    def _on_step(self) -> bool:
        info = self.locals["infos"][0]
        for name, value in info["reward_terms"].items():
            self.sums[name] += value
        if self.length == 0:
            self.start_x = float(info["base_position_m"][0])
        self.length += 1
        self.trainer.on_training_step()
        if self.locals["dones"][0]:
            self.finish(info["termination_reason"], float(info["base_position_m"][0]))
        return True

    def finish(self, reason: str, end_x: float) -> None:
        """Record the episode that just ended (or was cut at a checkpoint or update)."""
        if self.length == 0:
            return
        duration = self.length * self.trainer.config.env.control_period_s
        row: dict[str, Any] = {
            "episode": len(self.trainer.episodes),
            "end_step": self.trainer.model.num_timesteps,
            "return": sum(self.sums.values()),
            "length": self.length,
            "distance_m": end_x - self.start_x,
            "termination_reason": reason,
            "reference_update": self.trainer.updater.updates,
        }
        row["mean_speed_m_s"] = row["distance_m"] / duration
        row.update({f"reward_{k}": v for k, v in self.sums.items()})
        self.trainer.episodes.append(row)
        self.trainer.last_return = row["return"]
        self._reset_sums()

    def cut(self) -> None:
        """End the current episode at a checkpoint or update boundary."""
        x = float(self.trainer.training_env.base_position_m[0])
        self.finish("cut", x)


@dataclass
class UpdatePlan:
    """Training steps at which the reference is updated and the run is checkpointed."""

    config: RunConfig

    def update_steps(self) -> list[int]:
        """§4.3's schedule (``Profile.update_steps``); none for a fixed reference."""
        return [] if self.config.update is None else self.config.schedule.update_steps()

    def boundaries(self) -> list[int]:
        """Every step where training pauses: updates, checkpoints and the end."""
        p = self.config.schedule
        checkpoints = range(p.checkpoint_every_steps, p.total_steps, p.checkpoint_every_steps)
        return sorted({*self.update_steps(), *checkpoints, p.total_steps})


class Trainer:
    """One run of Algorithm 3 into a run folder of the results store."""

    def __init__(
        self, config: RunConfig, folder: RunFolder, progress: bool = True, fitness_workers=1
    ):
        self.config = config
        self.folder = folder
        self.progress = progress
        torch.set_num_threads(config.torch_threads)
        self._seed_everything(config.seed)
        reference = base_reference(config)
        self.train_env = DummyVecEnv([lambda: QuadrupedEnv(config.env, reference)])
        self.train_env.seed(config.seed)
        self.ec_env = QuadrupedEnv(fitness_env_config(config), reference)
        self.ec_env.reset(seed=config.seed + 1)
        self.model = make_model(config, self.train_env)
        self.episodes: list[dict[str, Any]] = []
        self.last_return: float | None = None
        self.wall_time_s = 0.0
        self.recorder = EpisodeRecorder(self)
        self._bar: tqdm | None = None
        self._update_steps: list[int] = []
        # last: its worker processes must not outlive a constructor that failed before it
        self.fitness = FitnessEvaluator(config, self.ec_env, reference, fitness_workers)
        self.updater = ReferenceUpdater(config, reference, self.fitness)

    @property
    def reference(self) -> ReferenceGenerator:
        """The reference the policy trains on now (the updater's)."""
        return self.updater.reference

    @property
    def replay_buffer(self) -> ReplayBuffer:
        """SAC's replay buffer, shared with the fitness episodes (Algorithm 3)."""
        assert self.model.replay_buffer is not None, "off-policy learners have one"
        return self.model.replay_buffer

    @property
    def training_env(self) -> QuadrupedEnv:
        """The environment SAC trains on (inside its vectorised wrapper)."""
        return cast(QuadrupedEnv, self.train_env.envs[0].unwrapped)

    @staticmethod
    def _seed_everything(seed: int) -> None:
        random.seed(seed)
        np.random.seed(seed)  # noqa: NPY002  (stable-baselines3 samples from the global RNG)
        torch.manual_seed(seed)

    def close(self) -> None:
        self.fitness.close()
        self.train_env.close()
        self.ec_env.close()

    # -- the loop -----------------------------------------------------------------------------
    def run(self) -> dict[str, Any]:
        """Train to the end of the schedule (resuming from the last checkpoint) and finalise."""
        plan = UpdatePlan(self.config)
        self._update_steps = plan.update_steps()
        updates = set(self._update_steps)
        started = time.perf_counter()
        self._bar = tqdm(
            total=self.config.schedule.total_steps,
            initial=self.model.num_timesteps,
            desc=self.folder.run_id,
            disable=not self.progress,
            mininterval=1.0 if sys.stderr.isatty() else 30.0,  # logs and notebooks: sparse
            unit="step",
        )
        try:
            for boundary in plan.boundaries():
                if boundary <= self.model.num_timesteps:
                    continue
                self.model.learn(
                    boundary - self.model.num_timesteps,
                    callback=self.recorder,
                    reset_num_timesteps=False,
                )
                self._end_training_episode()
                if boundary in updates:
                    self.update_reference(boundary)
                self.wall_time_s += time.perf_counter() - started
                started = time.perf_counter()
                if boundary < self.config.schedule.total_steps:
                    self.checkpoint()
        finally:
            self._bar.close()
        return self.finalise()

    def on_training_step(self) -> None:
        if self._bar is None:
            return
        self._bar.update(1)
        if self._bar.n % 100 == 0:
            nxt = [s for s in self._update_steps if s > self._bar.n]
            self._bar.set_postfix(
                last_return=None if self.last_return is None else round(self.last_return, 1),
                next_update=nxt[0] if nxt else "-",
                refresh=False,
            )

    def _end_training_episode(self) -> None:
        """Cut the running episode: the next ``learn`` starts from a fresh reset."""
        self.recorder.cut()
        self.model._last_obs = None

    # -- Algorithm 1 and 2 --------------------------------------------------------------------
    def update_reference(self, step: int) -> None:
        """Algorithm 1 with the policy frozen (``ReferenceUpdater.update``); the training
        environment then uses the reference it leaves."""
        if self.updater.update(step, self.model, self.replay_buffer):
            self.training_env.set_reference(self.reference)

    # -- store --------------------------------------------------------------------------------
    def _write_tables(self) -> None:
        write_table(self.folder.file(RunFolder.EPISODES), self.episodes)
        write_table(self.folder.file(RunFolder.CANDIDATES), self.updater.candidates)
        write_json(self.folder.file(RunFolder.REFERENCES), self.updater.records)

    def checkpoint(self) -> None:
        """Everything needed to continue bit-identically, swapped in as one folder."""
        self._write_tables()

        def write(folder):
            checkpoint.save_learner(self.model, folder)
            state = {
                "num_timesteps": self.model.num_timesteps,
                "n_updates": self.model._n_updates,
                "episode_num": self.model._episode_num,
                **checkpoint.save_buffer(self.replay_buffer, folder),
                **checkpoint.global_random_states(),
                "action_space_rng": self.model.action_space.np_random.bit_generator.state,
                "train_env_rng": self.training_env.np_random.bit_generator.state,
                "ec_env_rng": self.ec_env.np_random.bit_generator.state,
                **self.updater.state_dict(),
                "rows": {
                    "episodes": len(self.episodes),
                    "candidates": len(self.updater.candidates),
                    "references": len(self.updater.records),
                },
                "wall_time_s": self.wall_time_s,
            }
            write_json(folder / "state.json", _jsonable(state))

        self.folder.write_checkpoint(write)
        self.folder.update_provenance(
            steps_done=self.model.num_timesteps, wall_time_s=round(self.wall_time_s, 1)
        )

    def restore(self) -> None:
        """Continue from the latest checkpoint of the folder."""
        folder = self.folder.latest_checkpoint()
        if folder is None:
            return
        state = read_json(folder / "state.json")
        checkpoint.load_learner(self.model, folder)
        checkpoint.load_buffer(self.replay_buffer, folder, state)
        self.model.num_timesteps = state["num_timesteps"]
        self.model._n_updates = state["n_updates"]
        self.model._episode_num = state["episode_num"]
        checkpoint.load_global_random_states(state)
        self.model.action_space.np_random.bit_generator.state = state["action_space_rng"]
        self.training_env.np_random.bit_generator.state = state["train_env_rng"]
        self.ec_env.np_random.bit_generator.state = state["ec_env_rng"]
        self.train_env._reset_seeds()  # the restored generator, not the seed, drives resets
        rows = state["rows"]
        self.updater.load_state_dict(
            state,
            _rows(self.folder.file(RunFolder.CANDIDATES), rows["candidates"]),
            self.folder.references()[: rows["references"]],
        )
        self.training_env.set_reference(self.reference)
        self.wall_time_s = state["wall_time_s"]
        self.episodes = _rows(self.folder.file(RunFolder.EPISODES), rows["episodes"])
        self.model._last_obs = None

    def finalise(self) -> dict[str, Any]:
        """Final weights, reference, tables and the summary that marks the run complete."""
        self._write_tables()
        torch.save(self.model.policy.state_dict(), self.folder.file(RunFolder.POLICY))
        write_json(
            self.folder.file("reference.json"),
            {
                "parameters": self.reference.parameter_vector.tolist(),
                "robot": self.config.env.robot,
            },
        )
        returns = [e["return"] for e in self.episodes if e["termination_reason"] != "cut"]
        tail = returns[-10:]
        summary = {
            "run_id": self.folder.run_id,
            "training_steps": self.model.num_timesteps,
            "episodes": len(self.episodes),
            "reference_updates": self.updater.updates,
            "ec_transitions": self.updater.transitions,
            "replay_buffer_size": self.replay_buffer.size(),
            "mean_return_last_10": float(np.mean(tail)) if tail else None,
            "wall_time_s": round(self.wall_time_s, 1),
        }
        self.folder.update_provenance(
            status="complete",
            steps_done=self.model.num_timesteps,
            wall_time_s=round(self.wall_time_s, 1),
        )
        write_json(self.folder.file(RunFolder.SUMMARY), summary)
        self.folder.remove_checkpoint()
        return summary


def train(config: RunConfig, root=None, progress: bool = True, fitness_workers=1) -> RunFolder:
    """Train ``config`` into the store under ``root``: skip a complete run, resume a partial
    one, refuse a folder that does not hold this configuration. ``fitness_workers`` processes
    evaluate the GA's candidates (the same results as one; ``fitness.FitnessEvaluator``)."""
    FitnessEvaluator.check_workers(config, fitness_workers)
    folder = RunFolder(root, config.run_id)
    with folder.training_lock():
        if folder.exists:
            folder.check_config(config.to_dict())
            if folder.complete:
                return folder
        else:
            folder.create(config.to_dict(), config.profile, config.seed)
        trainer: Trainer | None = None
        try:
            trainer = Trainer(config, folder, progress, fitness_workers)
            trainer.restore()
            folder.update_provenance(status="running", error=None)
            learner = type(trainer.model)
            folder.record_session(
                from_step=trainer.model.num_timesteps,
                learner=f"{learner.__module__}.{learner.__qualname__}",
                fitness_workers=fitness_workers,
            )
            trainer.run()
        except Exception as e:
            folder.update_provenance(status="failed", error=f"{type(e).__name__}: {e}")
            raise
        finally:
            if trainer is not None:
                trainer.close()
    return folder


def _jsonable(value: Any) -> Any:
    return json.loads(json.dumps(value, default=lambda o: o.item() if hasattr(o, "item") else o))


def _rows(path, count: int) -> list[dict[str, Any]]:
    table = read_table(path)
    if len(table) < count:
        raise CorruptRunError(f"{path} has {len(table)} rows, its checkpoint expects {count}")
    return table.iloc[:count].to_dict("records")
