"""``python -m evogait collect SOURCE``: a campaign's stop. The complete runs of a working store
(trained outside the checkout, ``reproduce --results SOURCE``) are carried into the committed one
with what a reader needs of each: the run's folder without its checkpoint, its rendered training
notebook and its walking test of ``evaluation.RUN_WALKING_TEST``; the notebook is rendered and the
test run (and recorded in the working store too) where missing. Runs still training are left.
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from evogait.store import CorruptRunError, RunFolder, results_root
from evogait.study.evaluation import RUN_WALKING_TEST, stored_config, walking_folder, walking_record
from evogait.study.pipeline import rendered_run_notebook, train_run

LEFT_OUT = (RunFolder.CHECKPOINT, f"{RunFolder.CHECKPOINT}.*", ".*.tmp")
"""What of a run's folder stays in the working store: the full training state, from which only
the run itself resumes (``policy.pt`` holds the actor, all that evaluation needs), and the
temporary files of a write that a crash cut short."""


@dataclass(frozen=True)
class Collected:
    """What ``collect`` did: the paths it wrote into the committed store (for ``git add``), and
    the runs it left, each with why."""

    written: tuple[Path, ...]
    left: tuple[tuple[str, str], ...]


def collect(source, dest=None, only: Iterable[str] = (), say=print) -> Collected:
    """Carry every complete run of the store ``source`` that ``dest`` (default ``results/``)
    lacks into ``dest``, the runs whose id contains one of ``only`` when given. A run that
    ``dest`` already holds complete with the same policy is left as it is; one that it holds
    otherwise (incomplete, or with another policy) stops the collection before anything is
    copied, naming it. Each run's three parts are copied into a scratch folder of ``dest`` and
    moved into place, the run's folder last, so an interrupted collection leaves no run half
    there and is simply run again."""
    source, dest = results_root(source).resolve(), results_root(dest).resolve()
    if source == dest:
        raise ValueError(f"collect carries runs from one store into another; both are {source}")
    runs = source / "runs"
    if not runs.is_dir():
        raise ValueError(f"{source} is not a results store: it has no runs/ folder")
    patterns = list(only)
    ids = [
        p.name
        for p in sorted(runs.iterdir())
        if p.is_dir() and (not patterns or any(s in p.name for s in patterns))
    ]
    if patterns and not ids:
        raise ValueError(f"no run of {runs} matches {patterns}")
    wanted, left, conflicts = [], [], []
    for run_id in ids:
        there, here = RunFolder(source, run_id), RunFolder(dest, run_id)
        if not there.complete:
            try:
                step = there.provenance().get("steps_done")
            except CorruptRunError as e:
                step = f"unreadable: {e}"
            left.append((run_id, f"not complete (step {step}); left in {source}"))
        elif here.complete and here.policy_sha256() == there.policy_sha256():
            left.append((run_id, f"already in {dest}"))
        elif here.exists:
            state = "with another policy" if here.complete else "incomplete"
            conflicts.append(f"{here.path} ({state})")
        else:
            wanted.append(run_id)
    if conflicts:
        raise ValueError(
            f"{dest} already holds runs that differ from those of {source}; move them away to "
            "collect them (nothing was copied):\n  " + "\n  ".join(conflicts)
        )
    written: list[Path] = []
    for run_id in wanted:
        config = stored_config(run_id, source)
        if not rendered_run_notebook(source, run_id).exists():
            say(f"{run_id}: rendering its training notebook")
            outcome, _ = train_run(config, source, say)
            if not rendered_run_notebook(source, run_id).exists():
                raise RuntimeError(f"{run_id}: its training notebook was not rendered ({outcome})")
        say(f"{run_id}: its walking test ({RUN_WALKING_TEST.name(config)})")
        walking_record(config, source, RUN_WALKING_TEST)
        parts = {
            rendered_run_notebook(source, run_id): rendered_run_notebook(dest, run_id),
            walking_folder(config, source): walking_folder(config, dest),
            RunFolder(source, run_id).path: RunFolder(dest, run_id).path,
        }
        dest.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(prefix=".collecting-", dir=dest) as scratch:
            for origin, target in parts.items():
                staged = Path(scratch) / target.name
                if origin.is_dir():
                    shutil.copytree(origin, staged, ignore=shutil.ignore_patterns(*LEFT_OUT))
                else:
                    shutil.copy2(origin, staged)
                target.parent.mkdir(parents=True, exist_ok=True)
                if target.is_dir():  # a walking folder already there: its records are merged
                    for record in staged.iterdir():
                        record.replace(target / record.name)
                else:
                    staged.replace(target)
                written.append(target)
        say(f"{run_id}: collected into {dest}")
    return Collected(tuple(written), tuple(left))
