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

from .env import EnvConfig, QuadrupedEnv
from .evolution import EvolutionaryOptimizer
from .experiments import RunConfig
from .fitness import FitnessEvaluator, Policy
from .reference import ReferenceGenerator
from .rewards import RewardWeights
from .robot import get_robot
from .sac import FastSAC
from .store import (
    CorruptRunError,
    RunFolder,
    read_arrays,
    read_json,
    read_table,
    write_arrays,
    write_json,
    write_table,
)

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
            "reference_update": self.trainer.reference_update,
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
        self.reference = base_reference(config)
        self.train_env = DummyVecEnv([lambda: QuadrupedEnv(config.env, self.reference)])
        self.train_env.seed(config.seed)
        self.ec_env = QuadrupedEnv(fitness_env_config(config), self.reference)
        self.ec_env.reset(seed=config.seed + 1)
        self.model = make_model(config, self.train_env)
        self.optimizer: EvolutionaryOptimizer | None = None
        if config.update is not None:
            self.optimizer = config.update.make_optimizer(config.seed)
        self.episodes: list[dict[str, Any]] = []
        self.candidates: list[dict[str, Any]] = []
        self.references: list[dict[str, Any]] = []
        self.reference_update = 0
        self.last_return: float | None = None
        self.ec_transitions = 0
        self.wall_time_s = 0.0
        self.recorder = EpisodeRecorder(self)
        self._bar: tqdm | None = None
        self._update_steps: list[int] = []
        # last: its worker processes must not outlive a constructor that failed before it
        self.fitness = FitnessEvaluator(config, self.ec_env, self.reference, fitness_workers)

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
    def _fitness_policy(self) -> Policy:
        """The frozen policy of fitness episodes (Algorithm 2). Under the ``paired`` rule its
        deterministic action; under the ``paper`` rule SAC samples its action (DDPG and TD3 add
        their exploration noise)."""
        assert self.config.update is not None
        paired = self.config.update.selection == "paired"
        deterministic = paired or self.config.algorithm != "sac"
        noise = None if paired else self.model.action_noise

        def act(obs: np.ndarray) -> np.ndarray:
            action, _ = self.model.predict(obs, deterministic=deterministic)
            if noise is not None:
                action = np.clip(action + noise(), -1.0, 1.0)
            return action

        return act

    def _evaluate(self, step, phase, generation, indices, candidates) -> np.ndarray:
        """Evaluate candidates (parameters, start seed; seed None: the environment's own
        generator), add their transitions to the replay buffer in order, and record each in
        the candidates table. Returns their fitness."""
        episodes = self.fitness.evaluate(self.model, candidates, self._fitness_policy())
        for index, (parameters, start_seed), episode in zip(
            indices, candidates, episodes, strict=True
        ):
            episode.add_to(self.replay_buffer)
            self.ec_transitions += episode.steps
            self.candidates.append(
                {
                    "update": self.reference_update,
                    "step": step,
                    "phase": phase,
                    "generation": generation,
                    "candidate": index,
                    "start_seed": -1 if start_seed is None else start_seed,
                    "fitness": episode.fitness,
                    "transitions": episode.steps,
                    **{f"v{k}": float(v) for k, v in enumerate(parameters)},
                }
            )
        return np.array([e.fitness for e in episodes])

    def update_reference(self, step: int) -> None:
        """Algorithm 1: baseline, N_EC_episode generations of N candidates, then the run's
        selection rule decides whether the best replaces the reference; the training
        environment then uses the accepted reference. Every decision and its margin goes to
        ``references.json``."""
        assert self.optimizer is not None and self.config.update is not None
        settings = self.config.update
        paired = settings.selection == "paired"
        self.reference_update += 1
        current = self.reference.parameter_vector
        search_seed = self._start_seed(0, 0) if paired else None
        baseline = float(self._evaluate(step, "baseline", -1, [-1], [(current, search_seed)])[0])
        self.optimizer.set_best(current, baseline)
        population, fitness = None, None
        for generation in range(self.config.schedule.ec_generations):
            population = self.optimizer.ask()
            fitness = self._evaluate(
                step,
                "search",
                generation,
                range(len(population)),
                [(candidate, search_seed) for candidate in population],
            )
            self.optimizer.tell(fitness)
        record: dict[str, Any] = {
            "update": self.reference_update,
            "step": step,
            "selection": settings.selection,
            "baseline_fitness": baseline,
            "best_fitness": self.optimizer.best_fitness,
        }
        if paired:
            chosen, gains = self._reevaluate(step, current, population, fitness)
            accepted = bool(np.all(gains > 0))
            record |= {"gains": gains.tolist(), "margin": float(gains.mean())}
            record["margin_min"] = float(gains.min())
        else:
            chosen = self.optimizer.best_parameters
            accepted = bool(self.optimizer.best_fitness > baseline)
            record["margin"] = self.optimizer.best_fitness - baseline
        if accepted:
            self.reference = self.reference.with_parameters(chosen)
            self.training_env.set_reference(self.reference)
        record |= {"accepted": accepted, "parameters": self.reference.parameter_vector.tolist()}
        self.references.append(record)

    def _reevaluate(self, step, current, population, fitness) -> tuple[np.ndarray, np.ndarray]:
        """The ``paired`` rule's second look: the best distinct candidates of the last
        generation and the current reference, each from the same fresh start states. Returns the
        candidate with the best mean and its gains over the current reference, start by start."""
        settings = self.config.update
        assert settings is not None
        order = np.argsort(-fitness, kind="stable")
        shortlist: list[np.ndarray] = []
        for i in order:
            if not any(np.array_equal(population[i], c) for c in shortlist):
                shortlist.append(population[i])
            if len(shortlist) == settings.reevaluated_candidates:
                break
        seeds = [self._start_seed(1, r) for r in range(settings.reevaluation_starts)]
        ranks = [-1, *range(len(shortlist))]
        returns = self._evaluate(
            step,
            "reevaluation",
            -1,
            [rank for rank in ranks for _ in seeds],
            [(c, s) for c in [current, *shortlist] for s in seeds],
        ).reshape(len(ranks), len(seeds))
        best = int(np.argmax(returns[1:].mean(axis=1)))
        return shortlist[best], returns[1 + best] - returns[0]

    def _start_seed(self, purpose: int, index: int) -> int:
        """A start-state seed drawn from (run seed, update, purpose, index): the search's shared
        start (purpose 0) and the re-evaluation's fresh starts (purpose 1)."""
        sequence = np.random.SeedSequence(
            self.config.seed, spawn_key=(self.reference_update, purpose, index)
        )
        return int(sequence.generate_state(1)[0])

    # -- store --------------------------------------------------------------------------------
    def _write_tables(self) -> None:
        write_table(self.folder.file(RunFolder.EPISODES), self.episodes)
        write_table(self.folder.file(RunFolder.CANDIDATES), self.candidates)
        write_json(self.folder.file(RunFolder.REFERENCES), self.references)

    def checkpoint(self) -> None:
        """Everything needed to continue bit-identically, swapped in as one folder."""
        self._write_tables()

        def write(folder):
            torch.save(
                {
                    "policy": self.model.policy.state_dict(),
                    "actor_optimizer": self.model.actor.optimizer.state_dict(),
                    "critic_optimizer": self.model.critic.optimizer.state_dict(),
                    "torch_rng": torch.get_rng_state(),
                },
                folder / "learner.pt",
            )
            buffer = self.replay_buffer
            filled = buffer.buffer_size if buffer.full else buffer.pos
            write_arrays(
                folder / "replay.npz",
                {
                    name: getattr(buffer, name)[:filled]
                    for name in (
                        "observations",
                        "next_observations",
                        "actions",
                        "rewards",
                        "dones",
                        "timeouts",
                    )
                },
            )
            train_env = self.training_env
            state = {
                "num_timesteps": self.model.num_timesteps,
                "n_updates": self.model._n_updates,
                "episode_num": self.model._episode_num,
                "buffer_pos": buffer.pos,
                "buffer_full": buffer.full,
                "numpy_global_rng": _numpy_global_state(),
                "python_rng": _python_state(),
                "action_space_rng": self.model.action_space.np_random.bit_generator.state,
                "train_env_rng": train_env.np_random.bit_generator.state,
                "ec_env_rng": self.ec_env.np_random.bit_generator.state,
                "optimizer": None if self.optimizer is None else self.optimizer.state_dict(),
                "reference_parameters": self.reference.parameter_vector.tolist(),
                "reference_update": self.reference_update,
                "ec_transitions": self.ec_transitions,
                "rows": {
                    "episodes": len(self.episodes),
                    "candidates": len(self.candidates),
                    "references": len(self.references),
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
        try:
            learner = torch.load(folder / "learner.pt", weights_only=True)
        except (OSError, RuntimeError) as e:
            raise CorruptRunError(f"{folder / 'learner.pt'} is unreadable ({e})") from None
        self.model.policy.load_state_dict(learner["policy"])
        self.model.actor.optimizer.load_state_dict(learner["actor_optimizer"])
        self.model.critic.optimizer.load_state_dict(learner["critic_optimizer"])
        torch.set_rng_state(learner["torch_rng"])
        buffer = self.replay_buffer
        for name, values in read_arrays(folder / "replay.npz").items():
            getattr(buffer, name)[: len(values)] = values
        buffer.pos, buffer.full = state["buffer_pos"], state["buffer_full"]
        self.model.num_timesteps = state["num_timesteps"]
        self.model._n_updates = state["n_updates"]
        self.model._episode_num = state["episode_num"]
        np.random.set_state(_numpy_global_from(state["numpy_global_rng"]))  # noqa: NPY002
        random.setstate(_python_from(state["python_rng"]))
        self.model.action_space.np_random.bit_generator.state = state["action_space_rng"]
        self.training_env.np_random.bit_generator.state = state["train_env_rng"]
        self.ec_env.np_random.bit_generator.state = state["ec_env_rng"]
        self.train_env._reset_seeds()  # the restored generator, not the seed, drives resets
        if self.optimizer is not None:
            self.optimizer.load_state_dict(state["optimizer"])
        self.reference = self.reference.with_parameters(np.array(state["reference_parameters"]))
        self.training_env.set_reference(self.reference)
        self.reference_update = state["reference_update"]
        self.ec_transitions = state["ec_transitions"]
        self.wall_time_s = state["wall_time_s"]
        rows = state["rows"]
        self.episodes = _rows(self.folder.file(RunFolder.EPISODES), rows["episodes"])
        self.candidates = _rows(self.folder.file(RunFolder.CANDIDATES), rows["candidates"])
        self.references = self.folder.references()[: rows["references"]]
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
            "reference_updates": self.reference_update,
            "ec_transitions": self.ec_transitions,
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


# -- JSON forms of the random generators' states ----------------------------------------------
def _numpy_global_state() -> dict[str, Any]:
    state = cast(tuple, np.random.get_state())  # noqa: NPY002
    name, keys, pos, has_gauss, cached = state
    return {
        "name": name,
        "keys": keys.tolist(),
        "pos": pos,
        "has_gauss": has_gauss,
        "cached": cached,
    }


def _numpy_global_from(s: dict[str, Any]) -> tuple:
    return (s["name"], np.array(s["keys"], dtype=np.uint32), s["pos"], s["has_gauss"], s["cached"])


def _python_state() -> list:
    version, internal, gauss = random.getstate()
    return [version, list(internal), gauss]


def _python_from(s: list) -> tuple:
    return (s[0], tuple(s[1]), s[2])


def _jsonable(value: Any) -> Any:
    return json.loads(json.dumps(value, default=lambda o: o.item() if hasattr(o, "item") else o))


def _rows(path, count: int) -> list[dict[str, Any]]:
    table = read_table(path)
    if len(table) < count:
        raise CorruptRunError(f"{path} has {len(table)} rows, its checkpoint expects {count}")
    return table.iloc[:count].to_dict("records")
