"""The Evolutionary Computation solver of Algorithm 1 and the two update rules it is compared with
in §4.4, behind one ask/tell interface over a D-vector (D = 12: the marker offsets v_a).

- ``GeneticAlgorithm`` (group 2): elitist GA, uniform crossover of two elites plus Gaussian
  mutation with a decaying σ (settings of the predecessor, ETG-RL).
- ``UniformUpdate`` (group 3): every candidate is the best so far plus U[0, 0.01] per component
  (the range as printed in §4.4; it only ever adds).
- ``NormalUpdate`` (group 4): every candidate is the best so far plus N(0, 0.01²) per component.

Fitness is maximised (an episode's return, Algorithm 2). All randomness comes from one numpy
Generator seeded at construction; ``state_dict`` is JSON-able and restores it exactly.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import asdict, dataclass
from typing import Any, ClassVar

import numpy as np

from evogait.fields import from_fields


@dataclass(frozen=True)
class GAConfig:
    """Settings of the genetic algorithm (Algorithm 1's EC solver)."""

    population_size: int = 40
    """N, candidates per generation (§4.3: 40 sets per episode)."""
    elite_count: int = 4
    """Best candidates kept unchanged (and re-evaluated) in the next generation; the parents."""
    initial_sigma: float = 0.02
    """Mutation standard deviation in generation 0 [parameter units: m for v_a]."""
    sigma_decay: float = 0.99
    """Factor applied to σ once per generation."""
    sigma_floor: float = 0.005
    """Smallest σ [parameter units]."""

    def __post_init__(self) -> None:
        if not 2 <= self.elite_count <= self.population_size:
            raise ValueError("GAConfig needs 2 <= elite_count <= population_size")
        if not (self.initial_sigma > 0 and self.sigma_floor >= 0 and 0 < self.sigma_decay <= 1):
            raise ValueError("GAConfig needs initial_sigma > 0, sigma_floor >= 0, 0 < decay <= 1")


@dataclass(frozen=True)
class UniformConfig:
    """Settings of the uniform update rule (§4.4, group 3)."""

    population_size: int = 40
    """N, candidates per generation."""
    low: float = 0.0
    """Lower end of the added uniform noise [parameter units]."""
    high: float = 0.01
    """Upper end of the added uniform noise [parameter units]."""

    def __post_init__(self) -> None:
        if self.population_size < 1 or not self.low <= self.high:
            raise ValueError("UniformConfig needs population_size >= 1 and low <= high")


@dataclass(frozen=True)
class NormalConfig:
    """Settings of the normal update rule (§4.4, group 4)."""

    population_size: int = 40
    """N, candidates per generation."""
    sigma: float = 0.01
    """Standard deviation of the added Gaussian noise [parameter units]."""

    def __post_init__(self) -> None:
        if self.population_size < 1 or not self.sigma >= 0:
            raise ValueError("NormalConfig needs population_size >= 1 and sigma >= 0")


class EvolutionaryOptimizer(ABC):
    """Ask/tell interface shared by the three update rules (Algorithm 1, lines 5-16).

    ``ask`` gives the N candidates of the current generation (asking again before ``tell``
    returns the same ones); ``tell`` takes their fitness, higher is better.
    """

    method: ClassVar[str]

    def __init__(
        self,
        dim: int,
        seed: int,
        initial: np.ndarray | None,
        config: Any,
        bounds: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        if dim < 1:
            raise ValueError(f"dim must be positive, got {dim}")
        self.dim = int(dim)
        self.config = config
        self.bounds = None
        """(lower, upper) of the search space: every candidate is clipped into it."""
        if bounds is not None:
            lower, upper = (self._vector(b, "bounds") for b in bounds)
            if np.any(lower > upper):
                raise ValueError("bounds need lower <= upper in every component")
            self.bounds = (lower, upper)
        self._initial = self._vector(np.zeros(dim) if initial is None else initial, "initial")
        self._rng = np.random.default_rng(seed)
        self._pending: np.ndarray | None = None
        self._best_parameters = self._initial.copy()
        self._best_fitness: float | None = None
        self.generation = 0
        """Number of completed generations (``tell`` calls)."""

    @property
    def population_size(self) -> int:
        """N, candidates per generation."""
        return self.config.population_size

    @property
    def best_parameters(self) -> np.ndarray:
        """Best candidate ever told (the initial vector before any), a copy."""
        return self._best_parameters.copy()

    @property
    def best_fitness(self) -> float:
        """Best fitness ever told, −inf before any."""
        return float("-inf") if self._best_fitness is None else self._best_fitness

    def ask(self) -> np.ndarray:
        """The (N, D) candidates of the current generation."""
        if self._pending is None:
            population = self._sample()
            if self.bounds is not None:
                population = np.clip(population, *self.bounds)
            self._pending = population
        return self._pending.copy()

    def tell(self, fitness: np.ndarray) -> None:
        """Fitness (N,) of the candidates from the last ``ask``; ends the generation."""
        if self._pending is None:
            raise ValueError("tell() called without a prior ask()")
        f = np.asarray(fitness, dtype=float)
        if f.shape != (self.population_size,):
            raise ValueError(
                f"tell() expects {self.population_size} fitness values, got shape {f.shape}"
            )
        if not np.all(np.isfinite(f)):
            raise ValueError(f"fitness values must be finite, got {f[~np.isfinite(f)]}")
        i = int(np.argmax(f))
        if f[i] > self.best_fitness:
            self._best_parameters, self._best_fitness = self._pending[i].copy(), float(f[i])
        self._pending = None
        self.generation += 1

    def set_best(self, parameters: np.ndarray, fitness: float) -> None:
        """Record an externally evaluated candidate as the best so far (Algorithm 1, line 4:
        F_best from the baseline episode; earlier fitness goes stale once the policy changes)."""
        if not np.isfinite(fitness):
            raise ValueError(f"fitness must be finite, got {fitness}")
        self._best_parameters = self._vector(parameters, "parameters")
        self._best_fitness = float(fitness)

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue bit-identically, as JSON-able values."""
        return {
            "method": self.method,
            "dim": self.dim,
            "config": asdict(self.config),
            "generation": self.generation,
            "rng": self._rng.bit_generator.state,
            "initial": self._initial.tolist(),
            "pending": None if self._pending is None else self._pending.tolist(),
            "best_parameters": self._best_parameters.tolist(),
            "best_fitness": self._best_fitness,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore a ``state_dict`` of an optimizer of the same method, dimension and config."""
        mine = (self.method, self.dim, asdict(self.config))
        theirs = (state["method"], state["dim"], state["config"])
        if mine != theirs:
            raise ValueError(f"state is for {theirs}, this optimizer is {mine}")
        self.generation = int(state["generation"])
        self._rng.bit_generator.state = state["rng"]
        self._initial = np.asarray(state["initial"], dtype=float)
        pending = state["pending"]
        self._pending = None if pending is None else np.asarray(pending, dtype=float)
        self._best_parameters = np.asarray(state["best_parameters"], dtype=float)
        best = state["best_fitness"]
        self._best_fitness = None if best is None else float(best)

    @abstractmethod
    def _sample(self) -> np.ndarray:
        """New (N, D) candidates for the current generation."""

    def _vector(self, value: np.ndarray, name: str) -> np.ndarray:
        v = np.asarray(value, dtype=float)
        if v.shape != (self.dim,) or not np.all(np.isfinite(v)):
            raise ValueError(f"{name} must be {self.dim} finite numbers, got shape {v.shape}")
        return v.copy()


class GeneticAlgorithm(EvolutionaryOptimizer):
    """Elitist GA (Algorithm 1's EC solver, group 2).

    Generation 0 is the initial vector plus N − 1 Gaussian perturbations of it. Afterwards a
    generation is the E elites of the last one followed by N − E children, each a uniform
    crossover of two distinct random elites plus N(0, σ²) mutation, σ = max(σ0·decay^g, floor).
    """

    method = "ga"

    def __init__(
        self,
        dim: int,
        seed: int,
        initial: np.ndarray | None = None,
        config: GAConfig | None = None,
        bounds: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        super().__init__(dim, seed, initial, config if config is not None else GAConfig(), bounds)
        self._elites: np.ndarray | None = None

    @property
    def sigma(self) -> float:
        """Mutation standard deviation of the current generation."""
        c = self.config
        return max(c.initial_sigma * c.sigma_decay**self.generation, c.sigma_floor)

    def _sample(self) -> np.ndarray:
        n, d = self.population_size, self.dim
        if self._elites is None:
            population = self._initial + self.sigma * self._rng.standard_normal((n, d))
            population[0] = self._initial
            return population
        e = len(self._elites)
        parents = np.stack([self._rng.choice(e, size=2, replace=False) for _ in range(n - e)])
        take_first = self._rng.random((n - e, d)) < 0.5
        children = np.where(take_first, self._elites[parents[:, 0]], self._elites[parents[:, 1]])
        children = children + self.sigma * self._rng.standard_normal((n - e, d))
        return np.vstack([self._elites, children])

    def tell(self, fitness: np.ndarray) -> None:
        """As the base class; then the E fittest candidates become the elites (parents)."""
        population = self._pending
        super().tell(fitness)  # raises without a pending generation
        assert population is not None
        order = np.argsort(-np.asarray(fitness, dtype=float), kind="stable")
        self._elites = population[order[: self.config.elite_count]].copy()

    def state_dict(self) -> dict[str, Any]:
        """As the base class, plus the elites."""
        elites = None if self._elites is None else self._elites.tolist()
        return {**super().state_dict(), "elites": elites}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """As the base class, plus the elites."""
        super().load_state_dict(state)
        elites = state["elites"]
        self._elites = None if elites is None else np.asarray(elites, dtype=float)


class UniformUpdate(EvolutionaryOptimizer):
    """Group 3 of §4.4: each candidate = best so far + U[low, high]^D."""

    method = "uniform"

    def __init__(
        self,
        dim: int,
        seed: int,
        initial: np.ndarray | None = None,
        config: UniformConfig | None = None,
        bounds: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        cfg = config if config is not None else UniformConfig()
        super().__init__(dim, seed, initial, cfg, bounds)

    def _sample(self) -> np.ndarray:
        c = self.config
        return self._best_parameters + self._rng.uniform(
            c.low, c.high, (self.population_size, self.dim)
        )


class NormalUpdate(EvolutionaryOptimizer):
    """Group 4 of §4.4: each candidate = best so far + N(0, σ²)^D."""

    method = "normal"

    def __init__(
        self,
        dim: int,
        seed: int,
        initial: np.ndarray | None = None,
        config: NormalConfig | None = None,
        bounds: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        cfg = config if config is not None else NormalConfig()
        super().__init__(dim, seed, initial, cfg, bounds)

    def _sample(self) -> np.ndarray:
        noise = self._rng.standard_normal((self.population_size, self.dim))
        return self._best_parameters + self.config.sigma * noise


OPTIMIZERS: dict[str, tuple[type[EvolutionaryOptimizer], type]] = {
    "ga": (GeneticAlgorithm, GAConfig),
    "uniform": (UniformUpdate, UniformConfig),
    "normal": (NormalUpdate, NormalConfig),
}
"""Method name → (optimizer class, its config dataclass)."""


def make_optimizer(
    method: str,
    dim: int,
    seed: int,
    initial: np.ndarray | None = None,
    bounds: tuple[np.ndarray, np.ndarray] | None = None,
    **config: Any,
) -> EvolutionaryOptimizer:
    """The optimizer ``method`` ("ga", "uniform" or "normal") over the box ``bounds`` (or all of
    R^D); ``config`` overrides its defaults."""
    try:
        cls, config_cls = OPTIMIZERS[method]
    except KeyError:
        valid = sorted(OPTIMIZERS)
        raise ValueError(f"unknown optimizer {method!r}; choose one of {valid}") from None
    settings: Any = from_fields(config_cls, config)
    return cls(dim, seed, initial, settings, bounds)
