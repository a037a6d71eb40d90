"""Algorithm 3: stable-baselines3 SAC learning joint increments on a reference that the genetic
algorithm (Algorithm 1 and Algorithm 2) improves every N_updateRAG steps, both sharing one replay
buffer.

The two learners are locked in turn. Between reference updates SAC trains on the environment
with the current reference fixed; at an update the policy is frozen and the optimizer evaluates
candidate references, each by one episode of N_EC_step steps with the frozen policy (Algorithm
2), every transition going into SAC's replay buffer. An update starts with one baseline episode
of the current reference (Algorithm 1, line 4); how it accepts a candidate is the run's
selection rule (``config.UpdateSettings``: the paper's, or paired re-evaluation).

Resume: the run checkpoints every ``checkpoint_every_steps`` and at every update (policy,
optimizers, replay buffer, reference, optimizer state, every random generator). Training
episodes are cut at these boundaries in every run, interrupted or not, so a resumed run computes
exactly what an uninterrupted one does.

A ``Trainer`` is one agent of a team (``team.Solo`` alone; ``parallel.GlooTeam`` for §4.7's
parallel agents, each a ``Trainer`` of its own process). Agent 0 leads: it runs the reference
optimizer, whose fitness episodes the agents evaluate in shares (or the lead alone) and keep in
their buffers in turn, and it writes the run folder.
"""

from __future__ import annotations

import hashlib
import json
import random
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
import torch
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import DummyVecEnv
from tqdm import tqdm

from evogait.gait.reference import ReferenceGenerator
from evogait.learn import checkpoint
from evogait.learn.config import RunConfig
from evogait.learn.fitness import FitnessEpisode, FitnessEvaluator, SharedFitness
from evogait.learn.model import base_reference, fitness_env_config, make_model
from evogait.learn.reference_update import ReferenceUpdater
from evogait.learn.sac import FastSAC
from evogait.learn.team import Solo, Team, agent_seed
from evogait.sim.env import QuadrupedEnv
from evogait.sim.rewards import RewardWeights
from evogait.store import (
    CorruptRunError,
    RunFolder,
    read_json,
    read_table,
    write_json,
    write_table,
)

TERM_NAMES = tuple(RewardWeights().as_dict())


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
        trainer = self.trainer
        duration = self.length * trainer.config.env.control_period_s
        row: dict[str, Any] = {
            "episode": None,  # numbered when the lead agent merges the agents' episodes
            "end_step": trainer.model.num_timesteps * trainer.team.size,
            "return": sum(self.sums.values()),
            "length": self.length,
            "distance_m": end_x - self.start_x,
            "termination_reason": reason,
            "reference_update": trainer.updater.updates,
        }
        if trainer.team.size > 1:
            row["agent"] = trainer.team.rank
        row["mean_speed_m_s"] = row["distance_m"] / duration
        row.update({f"reward_{k}": v for k, v in self.sums.items()})
        trainer.new_episodes.append(row)
        trainer.last_return = row["return"]
        self._reset_sums()

    def cut(self) -> None:
        """End the current episode at a checkpoint or update boundary."""
        x = float(self.trainer.training_env.base_position_m[0])
        self.finish("cut", x)


@dataclass
class UpdatePlan:
    """Training steps at which the reference is updated and the run is checkpointed, counted
    in one agent's steps: the schedule's steps count across the run's agents."""

    config: RunConfig

    def update_steps(self) -> list[int]:
        """§4.3's schedule (``Profile.update_steps``); none for a fixed reference."""
        if self.config.update is None:
            return []
        return [s // self.config.agents for s in self.config.schedule.update_steps()]

    def boundaries(self) -> list[int]:
        """Every step where training pauses: updates, checkpoints and the end."""
        p, n = self.config.schedule, self.config.agents
        checkpoints = range(p.checkpoint_every_steps, p.total_steps, p.checkpoint_every_steps)
        return sorted({*self.update_steps(), *(s // n for s in checkpoints), p.total_steps // n})


class Trainer:
    """One run of Algorithm 3 into a run folder of the results store (one agent's part of it
    when the run has several: ``team``)."""

    def __init__(
        self,
        config: RunConfig,
        folder: RunFolder,
        progress: bool = True,
        fitness_workers=1,
        team: Team | None = None,
        share_fitness: bool = True,
    ):
        self.config = config
        self.folder = folder
        self.team = team or Solo()
        self.lead = self.team.rank == 0
        """Agent 0 updates the reference and writes the run folder."""
        if self.team.size != config.agents:
            raise ValueError(f"a team of {self.team.size} cannot train {config.agents} agents")
        self.progress = progress and self.lead
        self.fitness_workers = fitness_workers
        """Processes that evaluate the lead's fitness episodes."""
        torch.set_num_threads(config.torch_threads)
        seed = agent_seed(config.seed, self.team.rank)
        self._seed_everything(seed)
        reference = base_reference(config)
        self.train_env = DummyVecEnv([lambda: QuadrupedEnv(config.env, reference)])
        self.train_env.seed(seed)
        self.ec_env = QuadrupedEnv(fitness_env_config(config), reference)
        self.ec_env.reset(seed=seed + 1)
        self.model = make_model(config, self.train_env, seed=seed)
        if self.team.size > 1:
            cast(FastSAC, self.model).gradients = self.team.gradients
            self.team.share_parameters(self.model.policy)
        self.episodes: list[dict[str, Any]] = []
        """The run's episodes, every agent's, in order of their end (the lead's)."""
        self.new_episodes: list[dict[str, Any]] = []
        """This agent's episodes not yet handed to the lead."""
        self.last_return: float | None = None
        self.wall_time_s = 0.0
        self.reference_update_s: float | None = 0.0
        """Of ``wall_time_s``, the time in reference updates (§4.7's serial part); None when
        the run resumed from a checkpoint that did not count it."""
        self.recorder = EpisodeRecorder(self)
        self._bar: tqdm | None = None
        self._update_steps: list[int] = []
        # last: its worker processes must not outlive a constructor that failed before it
        workers = fitness_workers if self.lead else 1
        self.fitness = FitnessEvaluator(config, self.ec_env, reference, workers)
        self.shared_fitness = (
            SharedFitness(self.team, self.fitness)
            if share_fitness and self.team.size > 1 and FitnessEvaluator.parallelisable(config)
            else None
        )
        """The agents' shares of the lead's fitness episodes; None: the lead evaluates them."""
        self.updater = ReferenceUpdater(config, reference, self.shared_fitness or self.fitness)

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
    @property
    def steps_done(self) -> int:
        """Training steps of the run so far, every agent's."""
        return self.model.num_timesteps * self.team.size

    def resume_and_run(self) -> dict[str, Any]:
        """Continue from the last checkpoint, record the session in the provenance, train to
        the end and finalise."""
        self.restore()
        if self.lead:
            self.folder.update_provenance(status="running", error=None)
            session: dict[str, Any] = dict(
                from_step=self.steps_done,
                learner=self.config.algorithm,
                fitness_workers=self.fitness_workers,
            )
            if self.team.size > 1:
                session["agents"] = self.team.size
                session["shared_fitness"] = self.shared_fitness is not None
            self.folder.record_session(**session)
        return self.run()

    def run(self) -> dict[str, Any]:
        """Train to the end of the schedule (resuming from the last checkpoint) and finalise."""
        plan = UpdatePlan(self.config)
        boundaries = plan.boundaries()
        self._update_steps = plan.update_steps()
        updates = set(self._update_steps)
        started = time.perf_counter()
        self._bar = tqdm(
            total=self.config.schedule.total_steps,
            initial=self.steps_done,
            desc=self.folder.run_id,
            disable=not self.progress,
            mininterval=1.0 if sys.stderr.isatty() else 300.0,  # logs and notebooks: 5-min lines
            unit="step",
        )
        try:
            for boundary in boundaries:
                if boundary <= self.model.num_timesteps:
                    continue
                self.model.learn(
                    boundary - self.model.num_timesteps,
                    callback=self.recorder,
                    reset_num_timesteps=False,
                )
                self._end_training_episode()
                if boundary in updates:
                    self.update_reference(boundary * self.team.size)
                self.wall_time_s += time.perf_counter() - started
                started = time.perf_counter()
                if boundary < boundaries[-1]:
                    self.checkpoint()
        finally:
            self._bar.close()
        return self.finalise()

    def on_training_step(self) -> None:
        if self._bar is None:
            return
        n = self.team.size
        self._bar.update(n)
        if self._bar.n % (100 * n) == 0:
            nxt = [s * n for s in self._update_steps if s * n > self._bar.n]  # in run steps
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
        """Algorithm 1 with the policy frozen (``ReferenceUpdater.update``), its optimizer on the
        lead agent. The other agents meanwhile evaluate their shares of its fitness episodes
        (``SharedFitness``), or wait where those cannot be shared. The episodes go to the
        agents' replay buffers in turn (all to the one agent's buffer), and every agent trains
        on the reference the update leaves."""
        episodes: list[FitnessEpisode] = []
        shared = self.shared_fitness
        if self.lead:
            started = time.perf_counter()
            # shared, every agent keeps the episodes it evaluated (SharedFitness.take)
            self.updater.update(step, self.model, episodes.append if shared is None else None)
            if shared is not None:
                shared.finish()
            if self.reference_update_s is not None:
                self.reference_update_s += time.perf_counter() - started
        elif shared is not None:
            shared.serve(self.model, self.updater.fitness_policy(self.model))
        n = self.team.size
        if shared is not None:
            own = shared.take()  # the episodes each agent evaluated are its share
        else:
            own = self.team.scatter([episodes[k::n] for k in range(n)])
        for episode in own:
            episode.add_to(self.replay_buffer)
        self._share_update_state()
        self.training_env.set_reference(self.reference)

    def _share_update_state(self) -> None:
        """The lead's reference and update counters on every agent (its tables stay with it)."""
        if self.team.size > 1:
            state = self.team.broadcast(self.updater.state_dict() if self.lead else None)
            if not self.lead:
                self.updater.load_state_dict(state, [], [])

    # -- store --------------------------------------------------------------------------------
    def _collect_episodes(self) -> None:
        """The agents' new episodes into the lead's table, in order of their end."""
        rows = [row for rows in self.team.gather(self.new_episodes) or [] for row in rows]
        self.new_episodes = []
        if not self.lead:
            return
        rows.sort(key=lambda row: (row["end_step"], row.get("agent", 0)))
        for row in rows:
            row["episode"] = len(self.episodes)
            self.episodes.append(row)

    def _write_tables(self) -> None:
        write_table(self.folder.file(RunFolder.EPISODES), self.episodes)
        write_table(self.folder.file(RunFolder.CANDIDATES), self.updater.candidates)
        write_json(self.folder.file(RunFolder.REFERENCES), self.updater.records)

    def _agent_folder(self, checkpoint_folder: Path) -> Path:
        """Where this agent's part of a checkpoint lives: the checkpoint itself for one agent."""
        if self.team.size == 1:
            return checkpoint_folder
        return checkpoint_folder / f"agent-{self.team.rank}"

    def _save_agent(self, folder: Path) -> dict[str, Any]:
        """This agent's learner, replay buffer and random generators into ``folder``; returns
        the JSON part of its state."""
        folder.mkdir(exist_ok=True)
        checkpoint.save_learner(self.model, folder)
        return {
            "num_timesteps": self.model.num_timesteps,
            "n_updates": self.model._n_updates,
            "episode_num": self.model._episode_num,
            **checkpoint.save_buffer(self.replay_buffer, folder),
            **checkpoint.global_random_states(),
            "action_space_rng": self.model.action_space.np_random.bit_generator.state,
            "train_env_rng": self.training_env.np_random.bit_generator.state,
            "ec_env_rng": self.ec_env.np_random.bit_generator.state,
        }

    def _load_agent(self, folder: Path, state: dict[str, Any]) -> None:
        """``_save_agent``'s state back."""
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
        self.model._last_obs = None

    def checkpoint(self) -> None:
        """Everything needed to continue bit-identically, swapped in as one folder (each
        agent's part in a folder of its own when there are several)."""
        self._collect_episodes()

        def write(folder: Path | None) -> None:
            folder = self.team.broadcast(folder)
            agent_folder = self._agent_folder(folder)
            agent_state = self._save_agent(agent_folder)
            if self.team.size > 1:
                write_json(agent_folder / AGENT_STATE, _jsonable(agent_state))
                agent_state = {}
            self.team.barrier()
            if not self.lead:
                return
            state = {
                **agent_state,
                **self.updater.state_dict(),
                "rows": {
                    "episodes": len(self.episodes),
                    "candidates": len(self.updater.candidates),
                    "references": len(self.updater.records),
                },
                "wall_time_s": self.wall_time_s,
                "reference_update_s": self.reference_update_s,
            }
            write_json(folder / "state.json", _jsonable(state))

        if not self.lead:
            write(None)
            return
        self._write_tables()
        self.folder.write_checkpoint(write)
        self.folder.update_provenance(
            steps_done=self.steps_done, wall_time_s=round(self.wall_time_s, 1)
        )

    def restore(self) -> None:
        """Continue from the latest checkpoint of the folder."""
        folder = self.team.broadcast(self.folder.latest_checkpoint() if self.lead else None)
        if folder is None:
            return
        agent_folder = self._agent_folder(folder)
        state_file = folder / "state.json" if self.team.size == 1 else agent_folder / AGENT_STATE
        if not state_file.exists():
            raise CorruptRunError(f"{state_file} is missing: agent {self.team.rank}'s part of it")
        self._load_agent(agent_folder, read_json(state_file))
        if self.lead:
            state = read_json(folder / "state.json")
            rows = state["rows"]
            self.updater.load_state_dict(
                state,
                _rows(self.folder.file(RunFolder.CANDIDATES), rows["candidates"]),
                self.folder.references()[: rows["references"]],
            )
            self.wall_time_s = state["wall_time_s"]
            self.reference_update_s = state.get("reference_update_s")
            self.episodes = _rows(self.folder.file(RunFolder.EPISODES), rows["episodes"])
        self._share_update_state()
        self.training_env.set_reference(self.reference)

    def finalise(self) -> dict[str, Any]:
        """Final weights, reference, tables and the summary that marks the run complete (by the
        lead, once it has checked that every agent holds the same networks)."""
        self._collect_episodes()
        buffer_sizes = self.team.gather(self.replay_buffer.size())
        digests = self.team.gather(_digest(self.model.policy))
        if not self.lead:
            return {}
        assert buffer_sizes is not None and digests is not None, "the lead gathers"
        if len(set(digests)) > 1:
            raise RuntimeError(f"the agents' networks differ at the end: {digests}")
        self._write_tables()
        # the actor alone: it is what evaluation needs (the critics stay in the checkpoint)
        torch.save(self.model.actor.state_dict(), self.folder.file(RunFolder.POLICY))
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
            "training_steps": self.steps_done,
            "episodes": len(self.episodes),
            "reference_updates": self.updater.updates,
            "ec_transitions": self.updater.transitions,
            "replay_buffer_size": sum(buffer_sizes),
            "mean_return_last_10": float(np.mean(tail)) if tail else None,
            "wall_time_s": round(self.wall_time_s, 1),
            "reference_update_s": (
                None if self.reference_update_s is None else round(self.reference_update_s, 1)
            ),
        }
        self.folder.update_provenance(
            status="complete",
            steps_done=self.steps_done,
            wall_time_s=round(self.wall_time_s, 1),
        )
        write_json(self.folder.file(RunFolder.SUMMARY), summary)
        self.folder.remove_checkpoint()
        return summary


AGENT_STATE = "agent.json"
"""The JSON state of one agent's part of a checkpoint, when the run has several."""


def _digest(module: torch.nn.Module) -> str:
    """A fingerprint of a network's weights (to check that the agents' replicas agree)."""
    h = hashlib.sha256()
    for tensor in module.state_dict().values():
        h.update(tensor.detach().cpu().numpy().tobytes())
    return h.hexdigest()[:16]


def _jsonable(value: Any) -> Any:
    return json.loads(json.dumps(value, default=lambda o: o.item() if hasattr(o, "item") else o))


def _rows(path, count: int) -> list[dict[str, Any]]:
    table = read_table(path)
    if len(table) < count:
        raise CorruptRunError(f"{path} has {len(table)} rows, its checkpoint expects {count}")
    return table.iloc[:count].to_dict("records")
