"""Train one run into the results store: skip it when complete, resume it when partial, refuse a
folder that holds another configuration; one agent (``trainer.Trainer``) or §4.7's several
(``parallel.train_agents``)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from evogait.learn.config import RunConfig
from evogait.learn.fitness import FitnessEvaluator
from evogait.learn.trainer import Trainer
from evogait.store import (
    RunFolder,
    RunLockedError,
)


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
        if config.agents == 1:
            with _marked_failed_on_error(folder):
                trainer = Trainer(config, folder, progress, fitness_workers)
                try:
                    trainer.resume_and_run()
                finally:
                    trainer.close()
            return folder
    # Several agents: the lead agent holds the lock while it trains, so that an agent outliving
    # a killed driver for a moment can never meet the run resumed.
    from evogait.learn.parallel import train_agents

    with _marked_failed_on_error(folder):
        train_agents(config, folder, progress, fitness_workers)
    return folder


@contextmanager
def _marked_failed_on_error(folder: RunFolder) -> Iterator[None]:
    """A run whose training raises is marked failed with its error (not one that another
    process is training)."""
    try:
        yield
    except RunLockedError:
        raise
    except Exception as e:
        folder.update_provenance(status="failed", error=f"{type(e).__name__}: {e}")
        raise
