"""The agents of one run: what they share (``Team``), the team of one (``Solo``) and each agent's
seed. ``parallel.GlooTeam`` is the team of several (§4.7)."""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
import torch

from evogait.learn.sac import GradientBuffers


class Team(Protocol):
    """What the agents of a run share: agent 0's values reach the others (``broadcast``,
    ``scatter``), theirs reach agent 0 (``gather``), and with several agents their gradients
    are averaged before every optimizer step (``gradients``: where FastSAC writes them)."""

    rank: int
    size: int

    gradients: GradientBuffers

    def broadcast(self, value: Any) -> Any: ...
    def gather(self, value: Any) -> list[Any] | None: ...
    def scatter(self, shares: list[Any]) -> Any: ...
    def share_parameters(self, module: torch.nn.Module) -> None: ...
    def barrier(self) -> None: ...


class Solo:
    """The team of one agent: an ordinary single-process run (``parallel.GlooTeam`` is the
    team of several)."""

    rank = 0
    size = 1

    gradients = GradientBuffers()
    """One agent's gradients are their own mean."""

    def broadcast(self, value: Any) -> Any:
        return value

    def gather(self, value: Any) -> list[Any]:
        return [value]

    def scatter(self, shares: list[Any]) -> Any:
        return shares[0]

    def share_parameters(self, module: torch.nn.Module) -> None:
        """Give every agent agent 0's weights (one agent has them)."""

    def barrier(self) -> None:
        """Wait for every agent (one agent never waits)."""


def agent_seed(seed: int, rank: int) -> int:
    """Agent ``rank``'s seed: the run's for agent 0, so that one agent is the ordinary run;
    independent streams for the others."""
    if rank == 0:
        return seed
    return int(np.random.SeedSequence(seed, spawn_key=(rank,)).generate_state(1)[0])
