"""Algorithm 1, the reference update, as a unit of its own: a baseline episode of the current
reference, N_EC_episode generations of N candidates asked of the run's optimizer (GA, uniform or
normal updates), each judged by Algorithm 2's fitness episode with the frozen policy, every
episode handed on for the learner's replay buffer, and the run's selection rule deciding whether
the best replaces the reference (``config.UpdateSettings``: the paper's, or paired
re-evaluation). ``trainer.Trainer`` calls it at every update step of its schedule; it holds
the update's whole state (optimizer, reference, tables) for the checkpoint.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from evogait.gait.reference import ReferenceGenerator
from evogait.learn.config import RunConfig
from evogait.learn.fitness import FitnessEpisode, FitnessEvaluator, Policy, SharedFitness


class ReferenceUpdater:
    """The reference of a run and everything that changes it (Algorithm 1 and Algorithm 2)."""

    def __init__(
        self,
        config: RunConfig,
        reference: ReferenceGenerator,
        fitness: FitnessEvaluator | SharedFitness,
    ):
        self.config = config
        self.reference = reference
        self.fitness = fitness
        self.optimizer = (
            None if config.update is None else config.update.make_optimizer(config.seed)
        )
        self.updates = 0
        """Reference updates made so far (the update number of the next one, minus 1)."""
        self.transitions = 0
        """Fitness-episode transitions handed on for the replay buffer so far."""
        self.candidates: list[dict[str, Any]] = []
        """One row per fitness episode (``candidates.csv``)."""
        self.records: list[dict[str, Any]] = []
        """One record per update: fitness, margins, decision, parameters (``references.json``)."""

    def fitness_policy(self, model) -> Policy:
        """The frozen policy of fitness episodes (Algorithm 2). Under the ``paired`` rule its
        deterministic action; under the ``paper`` rule SAC samples its action (DDPG and TD3 add
        their exploration noise)."""
        assert self.config.update is not None
        paired = self.config.update.selection == "paired"
        deterministic = paired or self.config.algorithm != "sac"
        noise = None if paired else model.action_noise

        def act(obs: np.ndarray) -> np.ndarray:
            action, _ = model.predict(obs, deterministic=deterministic)
            if noise is not None:
                action = np.clip(action + noise(), -1.0, 1.0)
            return action

        return act

    def update(self, step: int, model, keep: Callable[[FitnessEpisode], None] | None) -> bool:
        """Algorithm 1 at training step ``step`` with ``model``'s frozen policy: baseline,
        generations, then the selection rule. Every fitness episode goes to ``keep``, in order,
        for the replay buffer (None: the agents that share the evaluation keep theirs,
        ``SharedFitness``). Returns whether the reference changed; every decision and its
        margin goes to ``records``."""
        assert self.optimizer is not None and self.config.update is not None
        settings = self.config.update
        paired = settings.selection == "paired"
        self.updates += 1
        policy = self.fitness_policy(model)

        def evaluate(phase, generation, indices, candidates) -> np.ndarray:
            return self._evaluate(model, keep, policy, step, phase, generation, indices, candidates)

        current = self.reference.parameter_vector
        search_seed = self.start_seed(0, 0) if paired else None
        baseline = float(evaluate("baseline", -1, [-1], [(current, search_seed)])[0])
        self.optimizer.set_best(current, baseline)
        population, fitness = None, None
        for generation in range(self.config.schedule.ec_generations):
            population = self.optimizer.ask()
            fitness = evaluate(
                "search",
                generation,
                range(len(population)),
                [(candidate, search_seed) for candidate in population],
            )
            self.optimizer.tell(fitness)
        record: dict[str, Any] = {
            "update": self.updates,
            "step": step,
            "selection": settings.selection,
            "baseline_fitness": baseline,
            "best_fitness": self.optimizer.best_fitness,
        }
        if paired:
            chosen, gains = self._reevaluate(evaluate, current, population, fitness)
            accepted = bool(np.all(gains > 0))
            record |= {"gains": gains.tolist(), "margin": float(gains.mean())}
            record["margin_min"] = float(gains.min())
        else:
            chosen = self.optimizer.best_parameters
            accepted = bool(self.optimizer.best_fitness > baseline)
            record["margin"] = self.optimizer.best_fitness - baseline
        if accepted:
            self.reference = self.reference.with_parameters(chosen)
        record |= {"accepted": accepted, "parameters": self.reference.parameter_vector.tolist()}
        self.records.append(record)
        return accepted

    def _evaluate(
        self, model, keep, policy, step, phase, generation, indices, candidates
    ) -> np.ndarray:
        """Evaluate candidates (parameters, start seed; seed None: the environment's own
        generator), hand their episodes to ``keep`` in order, and record each in the candidates
        table. Returns their fitness."""
        episodes = self.fitness.evaluate(model, candidates, policy)
        for index, (parameters, start_seed), episode in zip(
            indices, candidates, episodes, strict=True
        ):
            if keep is not None:
                assert isinstance(episode, FitnessEpisode)
                keep(episode)
            self.transitions += episode.transitions
            self.candidates.append(
                {
                    "update": self.updates,
                    "step": step,
                    "phase": phase,
                    "generation": generation,
                    "candidate": index,
                    "start_seed": -1 if start_seed is None else start_seed,
                    "fitness": episode.fitness,
                    "steps": episode.steps,
                    "transitions": episode.transitions,
                    "terminated_at": episode.terminated_at,
                    **{f"v{k}": float(v) for k, v in enumerate(parameters)},
                }
            )
        return np.array([e.fitness for e in episodes])

    def _reevaluate(self, evaluate, current, population, fitness) -> tuple[np.ndarray, np.ndarray]:
        """The ``paired`` rule's second look: the best distinct candidates of the last
        generation and the best so far (the GA keeps it among its elites; the uniform and
        normal updates of §4.4 only perturb it), and the current reference, each from the same
        fresh start states. Returns the candidate with the best mean and its gains over the
        current reference, start by start."""
        settings = self.config.update
        assert settings is not None and self.optimizer is not None
        pool = [*population, self.optimizer.best_parameters]
        order = np.argsort(-np.append(fitness, self.optimizer.best_fitness), kind="stable")
        shortlist: list[np.ndarray] = []
        for i in order:
            if not any(np.array_equal(pool[i], c) for c in shortlist):
                shortlist.append(pool[i])
            if len(shortlist) == settings.reevaluated_candidates:
                break
        seeds = [self.start_seed(1, r) for r in range(settings.reevaluation_starts)]
        ranks = [-1, *range(len(shortlist))]
        returns = evaluate(
            "reevaluation",
            -1,
            [rank for rank in ranks for _ in seeds],
            [(c, s) for c in [current, *shortlist] for s in seeds],
        ).reshape(len(ranks), len(seeds))
        best = int(np.argmax(returns[1:].mean(axis=1)))
        return shortlist[best], returns[1 + best] - returns[0]

    def start_seed(self, purpose: int, index: int) -> int:
        """A start-state seed drawn from (run seed, update, purpose, index): the search's shared
        start (purpose 0) and the re-evaluation's fresh starts (purpose 1)."""
        sequence = np.random.SeedSequence(
            self.config.seed, spawn_key=(self.updates, purpose, index)
        )
        return int(sequence.generate_state(1)[0])

    # -- checkpoint ---------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """The update's state for a checkpoint (the tables are saved by their row counts)."""
        return {
            "optimizer": None if self.optimizer is None else self.optimizer.state_dict(),
            "reference_parameters": self.reference.parameter_vector.tolist(),
            "reference_update": self.updates,
            "ec_transitions": self.transitions,
        }

    def load_state_dict(
        self, state: dict[str, Any], candidates: list[dict[str, Any]], records: list[dict[str, Any]]
    ) -> None:
        """Continue from ``state_dict()``'s state and the tables' rows up to the checkpoint."""
        if self.optimizer is not None:
            self.optimizer.load_state_dict(state["optimizer"])
        self.reference = self.reference.with_parameters(np.array(state["reference_parameters"]))
        self.updates = state["reference_update"]
        self.transitions = state["ec_transitions"]
        self.candidates, self.records = candidates, records
