"""Algorithm 2's fitness episodes: a candidate reference driven by the frozen policy for
N_EC_step steps, its total reward the candidate's fitness and its transitions SAC's.

``FitnessEvaluator`` runs a list of candidates either in the trainer's own process or, with
``workers > 1``, on worker processes that each hold their own simulator and a copy of the
frozen actor (its weights sent once per reference update). Under the ``paired`` selection rule
an episode depends only on the actor, the candidate and its start seed, so both ways give the
same fitness and the same transitions, returned in candidate order for the replay buffer.
The paper's rule samples every action from the trainer's random stream and is evaluated in the
trainer's process only.

``SharedFitness`` shares a reference update's episodes out among the agents of a parallel run
(§4.7), each evaluating those that go to its own replay buffer (paired rule only, likewise).
"""

from __future__ import annotations

import multiprocessing
import tempfile
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.vec_env import DummyVecEnv

from evogait.gait.reference import ReferenceGenerator
from evogait.learn.config import RunConfig
from evogait.sim.env import QuadrupedEnv

if TYPE_CHECKING:
    from evogait.learn.team import Team

Policy = Callable[[np.ndarray], np.ndarray]
"""Observation to action, for one environment."""


@dataclass(frozen=True)
class EpisodeOutcome:
    """What the reference optimizer reads of a fitness episode (also of one that another agent
    keeps for its buffer): the fitness over all its steps, how many transitions reached the
    buffer, and the step at which it first terminated (-1: it never did)."""

    fitness: float
    steps: int
    """N_EC_step: every fitness episode sums this many rewards (Algorithm 2, line 3)."""
    transitions: int
    """Steps up to and including the first termination: those handed to the replay buffer."""
    terminated_at: int
    """The step (1-based) of the first termination, or -1."""


@dataclass(frozen=True)
class FitnessEpisode(EpisodeOutcome):
    """One candidate's episode: its outcome and its transitions up to the first termination."""

    observations: np.ndarray
    next_observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray

    def outcome(self) -> EpisodeOutcome:
        return EpisodeOutcome(self.fitness, self.steps, self.transitions, self.terminated_at)

    def add_to(self, buffer: ReplayBuffer) -> None:
        """Append the transitions to SAC's replay buffer as the training loop would."""
        for t in range(self.transitions):
            done = bool(self.terminated[t] or self.truncated[t])
            buffer.add(
                self.observations[t][None],
                self.next_observations[t][None],
                self.actions[t][None],
                self.rewards[t : t + 1],
                np.array([done]),
                [{"TimeLimit.truncated": bool(self.truncated[t] and not self.terminated[t])}],
            )


def run_episode(
    env: QuadrupedEnv, reference: ReferenceGenerator, policy: Policy, start_seed: int | None
) -> FitnessEpisode:
    """Algorithm 2, lines 3-9: reset (from ``start_seed``'s start state when given), then act
    for N_EC_step = ``env.config.episode_steps`` steps; the fitness is the sum of all their
    rewards. A robot that falls goes on from where it lies and keeps collecting the reward of
    lying there, so falling early never shortens the sum (``docs/interpretations.md``,
    row 32). The transitions up to the first termination are the episode's for the replay
    buffer: the training's episodes end there too."""
    env.set_reference(reference)
    obs, _ = env.reset(seed=start_seed)
    rows: list[tuple[Any, ...]] = []
    fitness, terminated_at = 0.0, -1
    steps = env.config.episode_steps
    for step in range(1, steps + 1):
        action = policy(obs)
        next_obs, reward, terminated, truncated, _ = env.step(action)
        fitness += reward
        if terminated_at < 0:
            rows.append((obs, next_obs, action, reward, terminated, truncated))
            if terminated:
                terminated_at = step
        obs = next_obs
    columns = list(zip(*rows, strict=True))
    return FitnessEpisode(
        fitness=float(fitness),
        steps=steps,
        transitions=len(rows),
        terminated_at=terminated_at,
        observations=np.array(columns[0]),
        next_observations=np.array(columns[1]),
        actions=np.array(columns[2]),
        rewards=np.array(columns[3], dtype=float),
        terminated=np.array(columns[4], dtype=bool),
        truncated=np.array(columns[5], dtype=bool),
    )


Candidate = tuple[np.ndarray, int | None]
"""A candidate's reference parameters v_a and its start seed."""


class FitnessEvaluator:
    """Evaluates candidates for one run: in this process (``workers == 1``), or on ``workers``
    processes with identical results (paired rule only)."""

    def __init__(self, config: RunConfig, env: QuadrupedEnv, base: ReferenceGenerator, workers=1):
        self.check_workers(config, workers)
        self.env, self.base = env, base
        self._pool: ProcessPoolExecutor | None = None
        self._scratch: tempfile.TemporaryDirectory | None = None
        self._actor_file: Path | None = None
        self._version = 0
        if workers > 1:
            self._scratch = tempfile.TemporaryDirectory(prefix="evogait-fitness-")
            self._actor_file = Path(self._scratch.name) / "actor.pt"
            self._pool = ProcessPoolExecutor(
                workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_start_worker,
                initargs=(config,),
            )

    @staticmethod
    def parallelisable(config: RunConfig) -> bool:
        """Whether the run's fitness episodes can be evaluated anywhere with the same result:
        under the ``paired`` rule an episode depends only on the actor, the candidate and its
        start seed."""
        return config.update is not None and config.update.selection == "paired"

    @staticmethod
    def check_workers(config: RunConfig, workers: int) -> None:
        """Refuse a number of workers that cannot give the serial result."""
        if workers < 1:
            raise ValueError(f"fitness workers must be at least 1, got {workers}")
        if workers > 1 and not FitnessEvaluator.parallelisable(config):
            raise ValueError(
                "parallel fitness episodes need the 'paired' selection rule (and a group that "
                "updates its reference): the 'paper' rule draws every candidate's actions from "
                "the trainer's one random stream"
            )

    def evaluate(self, model, candidates: Sequence[Candidate], policy: Policy) -> list:
        """Every candidate's ``FitnessEpisode``, in order. ``policy`` acts in this process;
        workers act with a copy of ``model``'s actor (the same deterministic action)."""
        if self._pool is None:
            return [
                run_episode(self.env, self.base.with_parameters(p), policy, seed)
                for p, seed in candidates
            ]
        assert self._actor_file is not None
        self._version += 1
        torch.save(model.actor.state_dict(), self._actor_file)
        tasks = [(str(self._actor_file), self._version, p, seed) for p, seed in candidates]
        return list(self._pool.map(_evaluate_in_worker, tasks))

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self._pool = None
        if self._scratch is not None:
            self._scratch.cleanup()
            self._scratch = None


class SharedFitness:
    """A reference update's fitness episodes shared out among the agents of a parallel run
    (§4.7), so that the agents that wait for the lead's optimizer simulate its candidates.

    The lead's optimizer (``ReferenceUpdater``) asks for a list of candidates, which every agent
    receives; episode i of the update is evaluated by agent i mod N, the agent whose replay
    buffer it goes to (the lead alone deals them out the same way), and reaches the lead for
    its fitness. The others ``serve`` until the lead ``finish``-es the update; every agent then
    ``take``-s the episodes it evaluated, in order, for its buffer; only their outcomes travel.
    With the ``paired`` rule every agent computes what the lead would (the same actor, bit for
    bit, on every agent)."""

    def __init__(self, team: Team, local: FitnessEvaluator):
        self.team, self.local = team, local
        self.dealt = 0
        """Episodes of the current update so far (every agent's)."""
        self.own: list[FitnessEpisode] = []
        """This agent's episodes of the current update, in order."""

    def evaluate(
        self, model, candidates: Sequence[Candidate], policy: Policy
    ) -> list[EpisodeOutcome]:
        """On the lead: every candidate's outcome, in order (``FitnessEvaluator``'s interface;
        the episodes stay with the agents that ``take`` them)."""
        candidates = list(candidates)
        self.team.broadcast(candidates)
        return self._share(model, candidates, policy)

    def serve(self, model, policy: Policy) -> None:
        """On the other agents: evaluate their share of every list the lead sends, until it
        finishes the update."""
        while (candidates := self.team.broadcast(None)) is not None:
            self._share(model, candidates, policy)

    def finish(self) -> None:
        """On the lead, after the update: release the serving agents."""
        self.team.broadcast(None)

    def take(self) -> list[FitnessEpisode]:
        """This agent's episodes of the update just finished, in order; the next starts anew."""
        own, self.own, self.dealt = self.own, [], 0
        return own

    def _share(self, model, candidates: list[Candidate], policy: Policy) -> list[EpisodeOutcome]:
        n, first = self.team.size, self.dealt
        self.dealt += len(candidates)
        mine = candidates[(self.team.rank - first) % n :: n]
        episodes = self.local.evaluate(model, mine, policy)
        self.own += episodes
        shares = self.team.gather([e.outcome() for e in episodes])
        if shares is None:  # not the lead
            return []
        # position i of the list is agent (first + i) mod N's (i // N)-th
        return [shares[(first + i) % n][i // n] for i in range(len(candidates))]


# -- worker processes ---------------------------------------------------------------------------
_WORKER: dict[str, Any] = {}


def _start_worker(config: RunConfig) -> None:
    """A worker's simulator and frozen actor (one torch thread, as the trainer's)."""
    from evogait.learn.model import base_reference, fitness_env_config, make_model

    torch.set_num_threads(config.torch_threads)
    base = base_reference(config)
    env = QuadrupedEnv(fitness_env_config(config), base)
    model = make_model(config, DummyVecEnv([lambda: env]), buffer_size=1)
    _WORKER.update(env=env, base=base, model=model, version=None)


def _evaluate_in_worker(task: tuple[str, int, np.ndarray, int | None]) -> FitnessEpisode:
    actor_file, version, parameters, start_seed = task
    model = _WORKER["model"]
    if _WORKER["version"] != version:
        model.actor.load_state_dict(torch.load(actor_file, weights_only=True))
        _WORKER["version"] = version

    def policy(obs: np.ndarray) -> np.ndarray:
        return model.predict(obs, deterministic=True)[0]

    reference = _WORKER["base"].with_parameters(parameters)
    return run_episode(_WORKER["env"], reference, policy, start_seed)
