"""§4.7's parallel training (Fig. 10): N agents, each with its own environment and replay
buffer, training one global network by synchronous averaged gradients.

Each agent is a ``trainer.Trainer`` in a Ray actor of its own (one CPU). The agents form a
``torch.distributed`` group (gloo): at every SAC gradient step each computes the gradients of
its own batch, the group averages them, and every agent applies the same Adam step to the same
average, so the agents' networks stay one network, bit for bit (checked at the end of the run).
Agents on one machine average through shared memory (``SharedGradients``: a gloo all-reduce of
the critics' 0.66 MB took 2-3 ms there, a fifth of an update); across machines by gloo's
all-reduce (``AllReducedGradients``). Either way FastSAC writes the gradients straight into the
buffers they are averaged in (``sac.GradientBuffers``).

This is the paper's "aggregates and averages the gradient data uploaded by these Agents ... and
finally updates all the Agents" with the global network replicated on every agent instead of
sent from a driver: the same parameters without the round trip.

What the paper leaves open, as chosen here (``docs/interpretations.md``):

- the gradients are averaged at every gradient step of SAC (one per environment step of each
  agent, as Table 4's single-process SAC), not once per episode;
- the run's steps count across agents: N agents each take 1/N of the schedule's steps (so also
  1/N of its random-action steps and of its gradient steps, each on N batches), and the
  reference updates and checkpoints fall at the same steps of the run as in a single process;
- the reference optimizer (Algorithm 1 and Algorithm 2) runs on agent 0, as on Fig. 10's main
  thread; its fitness episodes go to the agents' buffers in turn, so that their share of all the
  experience is the single process's, and under the paired rule each agent evaluates the
  episodes that go to its own buffer meanwhile (``fitness.SharedFitness``: the same episodes
  as agent 0 alone would compute; under the paper's rule agent 0 does, the others waiting).

With one agent this computes exactly what the single-process trainer does (tested).
"""

from __future__ import annotations

import datetime
import hashlib
import os
import select
import shutil
import socket
import tempfile
import time
from contextlib import nullcontext
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import torch
import torch.distributed as dist

from evogait.learn.config import RunConfig
from evogait.learn.sac import GradientBuffers
from evogait.learn.trainer import Trainer
from evogait.store import RunFolder

BARRIER_SPIN_S = 2e-3
"""How long an agent polls the barrier before it sleeps on it, when every agent has a core of
its own (waking a sleeping agent costs more than the wait itself, on a virtual machine most:
2 ms against 0.2 ms gave the parallel bench's 2 agents 1.05x the steps/s, 4 rounds side by side,
and no round that fell to 1.27x one process as one of 0.2 ms's did)."""
TEAM_TIMEOUT_S = 6 * 3600
"""How long an agent waits for the others at a synchronisation point before it gives up (the
reference update of a ``paper`` run keeps the others waiting for minutes)."""


def _views(flat: torch.Tensor, parameters: list[torch.Tensor]) -> list[torch.Tensor]:
    """Consecutive pieces of ``flat`` shaped like ``parameters``."""
    views, offset = [], 0
    for parameter in parameters:
        views.append(flat[offset : offset + parameter.numel()].view_as(parameter))
        offset += parameter.numel()
    return views


def _point_gradients(parameters: list[torch.Tensor], buffers: list[torch.Tensor]) -> None:
    for parameter, buffer in zip(parameters, buffers, strict=True):
        parameter.grad = buffer


def _group_key(parameters: list[torch.Tensor]) -> tuple[torch.Size, ...]:
    return tuple(parameter.shape for parameter in parameters)


@dataclass
class _SharedGroup:
    """One optimizer's gradients in shared memory: the agents' rows, in two sets that alternate
    (``sets[parity][rank]``), each row's views as the parameters, and this agent's mean."""

    sets: list[list[torch.Tensor]]
    own_views: list[list[torch.Tensor]]
    mean: torch.Tensor
    mean_views: list[torch.Tensor]


class SharedGradients(GradientBuffers):
    """The mean of the agents' gradients through shared memory, for two or more agents on one
    machine.

    Each agent's gradients are written straight into its row of a file-backed tensor (in
    ``/dev/shm`` where there is one: the row's views are the parameters' ``.grad`` while
    FastSAC writes them); the agent meets the others at a barrier and adds the rows in rank
    order into a mean of its own, whose views the optimizer then steps on, so that every agent
    steps on the same mean bit for bit. The barrier is made of pipes: each agent sends its rank
    to every other agent's FIFO and reads until it has one token from each; the kernel orders
    the writes to memory before the wake-up on every architecture. Two sets of rows alternate,
    so one barrier per average suffices: an agent writes into a set only after a later barrier,
    which every agent passes only once it has read that set."""

    def __init__(self, folder: Path, rank: int, size: int):
        self.folder, self.rank, self.size = folder, rank, size
        self.groups: dict[tuple[torch.Size, ...], _SharedGroup] = {}
        self.parity = 0
        self.passed = 0
        self.tokens = [0] * size
        self.inbox = os.open(folder / f"barrier-{rank}", os.O_RDWR)
        self.outboxes: list[int] = []
        self.spin_s = BARRIER_SPIN_S if size <= len(os.sched_getaffinity(0)) else 0.0

    def connect(self) -> None:
        """Open the other agents' FIFOs (once every agent has opened its own)."""
        self.outboxes = [
            os.open(self.folder / f"barrier-{k}", os.O_WRONLY)
            for k in range(self.size)
            if k != self.rank
        ]

    def _group(self, parameters: list[torch.Tensor]) -> _SharedGroup:
        """The shared rows of ``parameters``' gradients, mapped at first use (every agent maps
        the same file, named by the gradients' size; whoever maps it first creates it)."""
        key = _group_key(parameters)
        if key not in self.groups:
            n = sum(parameter.numel() for parameter in parameters)
            path = str(self.folder / f"gradients-{n}")
            rows = torch.from_file(path, shared=True, size=2 * self.size * n).view(2, self.size, n)
            sets = [list(rows[parity]) for parity in range(2)]
            mean = torch.empty(n)
            self.groups[key] = _SharedGroup(
                sets=sets,
                own_views=[_views(sets[parity][self.rank], parameters) for parity in range(2)],
                mean=mean,
                mean_views=_views(mean, parameters),
            )
        return self.groups[key]

    @staticmethod
    def create(folder: Path, size: int) -> None:
        """The FIFOs of ``size`` agents in ``folder`` (by the lead, before the others start)."""
        for k in range(size):
            os.mkfifo(folder / f"barrier-{k}")

    def expose(self, parameters: list[torch.Tensor]) -> None:
        """Let the gradients be written into this agent's row of the set in turn."""
        _point_gradients(parameters, self._group(parameters).own_views[self.parity])

    def average(self, parameters: list[torch.Tensor]) -> None:
        """Replace the gradients by the agents' mean."""
        group = self._group(parameters)
        self._barrier()
        rows = group.sets[self.parity]
        torch.add(rows[0], rows[1], out=group.mean)
        for row in rows[2:]:
            group.mean.add_(row)
        group.mean.div_(self.size)
        self.parity ^= 1
        _point_gradients(parameters, group.mean_views)

    def _barrier(self) -> None:
        self.passed += 1
        for fd in self.outboxes:
            os.write(fd, bytes([self.rank]))
        others = [k for k in range(self.size) if k != self.rank]
        spin_until = time.perf_counter() + self.spin_s
        while any(self.tokens[k] < self.passed for k in others):
            polling = time.perf_counter() < spin_until
            if polling and not select.select([self.inbox], [], [], 0)[0]:
                continue
            for sender in os.read(self.inbox, 4096):
                self.tokens[sender] += 1

    def close(self) -> None:
        for fd in [self.inbox, *self.outboxes]:
            os.close(fd)


class AllReducedGradients(GradientBuffers):
    """The mean of the agents' gradients by gloo's all-reduce, for agents across machines: each
    optimizer's gradients are views of one flat tensor of this agent's, reduced in place."""

    def __init__(self, size: int):
        self.size = size
        self.flats: dict[tuple[torch.Size, ...], tuple[torch.Tensor, list[torch.Tensor]]] = {}

    def expose(self, parameters: list[torch.Tensor]) -> None:
        key = _group_key(parameters)
        if key not in self.flats:
            flat = torch.empty(sum(parameter.numel() for parameter in parameters))
            self.flats[key] = flat, _views(flat, parameters)
        _point_gradients(parameters, self.flats[key][1])

    def average(self, parameters: list[torch.Tensor]) -> None:
        flat, _ = self.flats[_group_key(parameters)]
        dist.all_reduce(flat)
        flat.div_(self.size)


class GlooTeam:
    """The agents of one run as a ``torch.distributed`` gloo group (``team.Solo``'s
    interface): rank 0 is the lead agent. ``node`` names the agent's machine: when all agents
    share one, gradients are averaged through ``SharedGradients``, else by gloo's all-reduce;
    its files are named ``name`` (the run's, in its store: a killed session's are replaced by the
    next's, the lead holding the run's lock)."""

    def __init__(self, address: str, rank: int, size: int, node: str, name: str):
        dist.init_process_group(
            "gloo",
            init_method=f"tcp://{address}",
            rank=rank,
            world_size=size,
            timeout=datetime.timedelta(seconds=TEAM_TIMEOUT_S),
        )
        self.rank = rank
        self.size = size
        self.gradients: GradientBuffers
        """How the agents average their gradients (``FastSAC.gradients``)."""
        nodes = self.gather(node)
        folder = None
        if rank == 0 and nodes is not None and len(set(nodes)) == 1 and size > 1:
            shm = Path("/dev/shm") if Path("/dev/shm").is_dir() else Path(tempfile.gettempdir())
            folder = shm / f"evogait-agents-{name}"
            shutil.rmtree(folder, ignore_errors=True)
            folder.mkdir()
            SharedGradients.create(folder, size)
        folder = self.broadcast(folder)
        if folder is not None:
            shared = SharedGradients(folder, rank, size)
            self.barrier()
            shared.connect()
            self.gradients = shared
        else:
            self.gradients = AllReducedGradients(size)

    def share_parameters(self, module: torch.nn.Module) -> None:
        for tensor in module.state_dict().values():
            dist.broadcast(tensor, src=0)

    def broadcast(self, value: Any) -> Any:
        box = [value]
        dist.broadcast_object_list(box, src=0)
        return box[0]

    def gather(self, value: Any) -> list[Any] | None:
        """Every agent's ``value`` on the lead (in rank order); None on the others."""
        values: list[Any] | None = [None] * self.size if self.rank == 0 else None
        dist.gather_object(value, values, dst=0)
        return values

    def scatter(self, shares: list[Any]) -> Any:
        """The lead's ``shares[k]`` on agent k (the others' ``shares`` are ignored)."""
        box: list[Any] = [None]
        dist.scatter_object_list(box, shares if self.rank == 0 else None, src=0)
        return box[0]

    def barrier(self) -> None:
        dist.barrier()

    def close(self) -> None:
        """Leave the group without waiting for the others (one may have failed). The lead
        removes the shared memory: after a run's end every agent is done with it (the run ends
        on gathers that the lead passes only once every agent has reached them); after a
        failure the others are stopped, and a mapped file outlives its name."""
        if isinstance(self.gradients, SharedGradients):
            self.gradients.close()
            if self.rank == 0:
                shutil.rmtree(self.gradients.folder, ignore_errors=True)
        dist.destroy_process_group()


class Agent:
    """One agent of a parallel run, in a Ray actor: a ``Trainer`` on a ``GlooTeam``. The lead
    holds the run's training lock (``RunFolder.training_lock``) while it trains."""

    def __init__(self, config: dict[str, Any], root: str, rank: int, progress: bool):
        self.config = RunConfig.from_dict(config)
        self.folder = RunFolder(root, self.config.run_id)
        self.rank = rank
        self.progress = progress
        self.trainer: Trainer | None = None

    def rendezvous(self) -> str:
        """An address on this agent's node where the group can meet (the lead's)."""
        import ray

        with socket.socket() as s:
            s.bind(("", 0))
            port = s.getsockname()[1]
        return f"{ray.util.get_node_ip_address()}:{port}"

    def train(self, address: str, fitness_workers: int, share_fitness: bool) -> dict[str, Any]:
        """Join the group at ``address`` and train the run to its end (from its checkpoint)."""
        import ray

        node = ray.get_runtime_context().get_node_id()
        with self.folder.training_lock() if self.rank == 0 else nullcontext():
            store = hashlib.sha256(str(self.folder.path.resolve()).encode()).hexdigest()[:8]
            name = f"{self.config.run_id}-{store}"
            team = GlooTeam(address, self.rank, self.config.agents, node, name)
            try:
                self.trainer = Trainer(
                    self.config, self.folder, self.progress, fitness_workers, team, share_fitness
                )
                return self.trainer.resume_and_run()
            finally:
                if self.trainer is not None:
                    self.trainer.close()
                team.close()


def train_agents(
    config: RunConfig,
    folder: RunFolder,
    progress: bool,
    fitness_workers: int,
    share_fitness: bool = True,
):
    """Train ``config`` (``config.agents`` agents) into ``folder``: on the Ray cluster at
    ``$RAY_ADDRESS`` when set (a store path that every node shares), else on a Ray started for
    the call with one CPU per agent (more agents than cores are time-sliced). The agents share
    the reference updates' fitness episodes where the selection rule allows
    (``fitness.SharedFitness``; ``share_fitness=False``: the lead evaluates them alone, the
    same results more slowly). Returns the run's summary; the first agent to fail stops the
    others and its error is raised."""
    import ray

    started_here = not ray.is_initialized()
    if started_here:
        # Ray runs its workers at niceness 15 unless told otherwise: beside any other process
        # the agents would then starve (and a benchmark would measure the scheduler)
        os.environ.setdefault("RAY_worker_niceness", "0")
        cluster = os.environ.get("RAY_ADDRESS")
        cpus = None if cluster else max(config.agents, os.cpu_count() or 1)
        # "local": a Ray of this call's own, never another one that happens to run here
        address = cluster or "local"
        ray.init(address=address, num_cpus=cpus, log_to_driver=progress, include_dashboard=False)
    actor: Any = ray.remote(num_cpus=1)(Agent)
    root = str(folder.path.parent.parent.resolve())
    data = asdict(config)
    agents = [actor.remote(data, root, rank, progress) for rank in range(config.agents)]
    try:
        address = ray.get(agents[0].rendezvous.remote())
        runs = [a.train.remote(address, fitness_workers, share_fitness) for a in agents]
        pending = runs
        while pending:  # in the order they end, so that the first failure is raised at once
            (ready,), pending = ray.wait(pending, num_returns=1)
            try:
                ray.get(ready)
            except ray.exceptions.RayTaskError as e:
                raise e.as_instanceof_cause() from None
        return ray.get(runs[0])
    finally:
        for a in agents:
            ray.kill(a)
        if started_here:
            ray.shutdown()
