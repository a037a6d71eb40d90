"""``make reproduce``: the study's grid through papermill, then every figure, table and claim.

Each run of ``experiments.study_grid`` is trained by executing ``notebooks/01_train.ipynb`` with
its parameters in a papermill process of its own (execution timeout, output logged to
``results/logs/``), ``workers`` of them at a time (one per core by default); a complete run is
skipped, an interrupted one resumes from its checkpoint, and one that another process is
training (its folder's training lock, ``store.RunFolder.training_lock``) is left to it.
A run complete in the store but without its rendered notebook (trained from the command line) is
only rendered. The analysis notebooks then render from the store alone into
``results/notebooks/``; one whose inputs (its source and parameters, the library's code, the
store's complete runs, the notebooks before it) have not changed since it was last rendered is
not rendered again.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import threading
import time
from collections.abc import Iterable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from .experiments import PROFILES, RunConfig, study_grid
from .store import (
    LOCK_LENT_BY_ENV_VAR,
    REPO_ROOT,
    RunFolder,
    RunLockedError,
    read_json,
    results_root,
    write_json,
)

NOTEBOOKS = REPO_ROOT / "notebooks"
TRAINING_NOTEBOOK = "01_train.ipynb"
ANALYSIS_NOTEBOOKS = (
    "02_reference_generator.ipynb",
    "05_training_rewards.ipynb",
    "06_walking_performance.ipynb",
    "08_terrain_power_wsm.ipynb",
    "11_reward_constituents.ipynb",
    "12_table5_algorithms.ipynb",
    "99_claims.ipynb",
)
"""Rendered after the grid, in this order (the claims read what the others record)."""
TRAINING_TIMEOUT_S = {"smoke": 900, "quick": 6 * 3600, "paper": 48 * 3600}
"""Papermill's per-cell execution timeout of a training notebook, per profile."""
ANALYSIS_TIMEOUT_S = 3600


def run_parameters(config: RunConfig, root: Path) -> dict:
    """The training notebook's parameters for one run of the grid: the run's choices and its
    id, which the notebook checks against the configuration it resolves."""
    return {
        "group": config.group,
        "terrain": config.terrain,
        "seed": config.seed,
        "profile": config.profile,
        "algorithm": config.algorithm,
        "desired_speed_m_s": config.desired_speed_m_s,
        "pushes": config.pushes,
        "selection": "paired" if config.update is None else config.update.selection,
        "run_id": config.run_id,
        "results": _seen_from_notebooks(root),
    }


def execute_notebook(
    name: str, output: Path, parameters: dict, timeout_s: int, log: Path, env: dict | None = None
) -> None:
    """One papermill process for one notebook (with ``env`` added to its environment); its
    output goes to ``log``; failure raises."""
    output.parent.mkdir(parents=True, exist_ok=True)
    log.parent.mkdir(parents=True, exist_ok=True)
    command = [
        sys.executable,
        "-m",
        "papermill",
        _in_repo(NOTEBOOKS / name),
        _in_repo(output),
        "--cwd",
        str(NOTEBOOKS),
        "--kernel",
        "python3",
        "--log-output",
        "--execution-timeout",
        str(timeout_s),
        "--no-progress-bar",
    ]
    for key, value in parameters.items():
        command += ["-p", key, str(value)] if not isinstance(value, str) else ["-r", key, value]
    with open(log, "w") as f:
        done = subprocess.run(
            command,
            stdout=f,
            stderr=subprocess.STDOUT,
            cwd=REPO_ROOT,
            env={**os.environ, **(env or {})},
        )
    if done.returncode != 0:
        raise RuntimeError(f"notebook {name} failed (exit {done.returncode}); see {log}")


def _in_repo(path: Path) -> str:
    """``path`` relative to the repository when it lies inside it (papermill runs there), so
    that rendered notebooks name no machine's absolute paths; else absolute."""
    path = Path(path).resolve()
    return str(path.relative_to(REPO_ROOT)) if path.is_relative_to(REPO_ROOT) else str(path)


def _seen_from_notebooks(path: Path) -> str:
    """``path`` as the notebooks' kernels (working directory ``notebooks/``) should see it:
    relative inside the repository, absolute outside it."""
    path = Path(path).resolve()
    return os.path.relpath(path, NOTEBOOKS) if path.is_relative_to(REPO_ROOT) else str(path)


def _select(grid: list[RunConfig], only: Iterable[str]) -> list[RunConfig]:
    patterns = list(only)
    if not patterns:
        return grid
    chosen = [c for c in grid if any(p in c.run_id for p in patterns)]
    if not chosen:
        ids = "\n  ".join(c.run_id for c in grid)
        raise ValueError(f"no run of the grid matches {patterns}; the grid is:\n  {ids}")
    return chosen


def reproduce(
    profile: str,
    seeds: Iterable[int] = (0,),
    root=None,
    only: Iterable[str] = (),
    analysis: bool = True,
    workers: int | None = None,
) -> None:
    """Train what the grid still lacks on ``workers`` processes at a time (default: one per
    core), then render the analysis notebooks. A failed run does not stop the others; the
    failures are reported together at the end of the training phase."""
    if profile not in PROFILES:
        raise ValueError(f"unknown profile {profile!r}; choose one of {sorted(PROFILES)}")
    workers = workers or os.cpu_count() or 1
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    seeds = tuple(seeds)
    root = results_root(root).resolve()
    grid = _select(study_grid(profile, seeds), only)
    started = time.perf_counter()
    printing = threading.Lock()

    def say(text: str) -> None:
        with printing:
            print(f"{text} ({time.perf_counter() - started:.0f} s elapsed)", flush=True)

    def run(i: int, config: RunConfig) -> str | None:
        folder = RunFolder(root, config.run_id)
        rendered = root / "notebooks" / "runs" / f"{config.run_id}.ipynb"
        head = f"[{i}/{len(grid)}] {config.run_id}"
        if folder.complete and rendered.exists():
            say(f"{head}: complete, skipped")
            return None
        try:
            with folder.training_lock():
                if folder.complete and rendered.exists():  # finished by the lock's last holder
                    say(f"{head}: complete, skipped")
                    return None
                action = (
                    "rendering"
                    if folder.complete
                    else ("resuming" if folder.latest_checkpoint() is not None else "training")
                )
                log = root / "logs" / f"{config.run_id}.log"
                say(f"{head}: {action} (progress in {log})")
                execute_notebook(
                    TRAINING_NOTEBOOK,
                    rendered,
                    run_parameters(config, root),
                    TRAINING_TIMEOUT_S[profile],
                    log,
                    env={LOCK_LENT_BY_ENV_VAR: str(os.getpid())},
                )
        except RunLockedError as e:
            say(f"{head}: left to the process that trains it ({e})")
            return None
        except RuntimeError as e:
            say(f"{head}: failed")
            return f"{config.run_id}: {e}"
        say(f"{head}: done")
        return None

    with ThreadPoolExecutor(workers) as pool:
        failures = [f for f in pool.map(run, range(1, len(grid) + 1), grid) if f is not None]
    if failures:
        raise RuntimeError(f"{len(failures)} run(s) failed:\n  " + "\n  ".join(failures))
    if not analysis:
        return
    common = {
        "profile": profile,
        "seeds": ",".join(map(str, seeds)),
        "seed": seeds[0],
        "results": _seen_from_notebooks(root),
    }
    record = root / "notebooks" / f"rendered_inputs_{profile}.json"
    rendered_from = read_json(record) if record.exists() else {}
    chain = _store_fingerprint(root)
    for name in ANALYSIS_NOTEBOOKS:
        stem = Path(name).stem
        output = root / "notebooks" / f"{stem}_{profile}.ipynb"
        parameters = _accepted(name, common)
        chain = _fingerprint(chain, (NOTEBOOKS / name).read_bytes(), json.dumps(parameters))
        if output.exists() and rendered_from.get(name) == chain:
            print(f"{name}: its inputs are unchanged, not re-rendered", flush=True)
            continue
        print(f"rendering {name}", flush=True)
        execute_notebook(
            name, output, parameters, ANALYSIS_TIMEOUT_S, root / "logs" / f"{stem}_{profile}.log"
        )
        rendered_from[name] = chain
        write_json(record, rendered_from)
    print(f"done in {time.perf_counter() - started:.0f} s; results in {root}", flush=True)


def _fingerprint(*parts: str | bytes) -> str:
    digest = hashlib.sha256()
    for part in parts:
        digest.update(part.encode() if isinstance(part, str) else part)
        digest.update(b"\0")
    return digest.hexdigest()


def _store_fingerprint(root: Path) -> str:
    """What the analysis notebooks read besides themselves: the library's code and every
    complete run of the store (its id and summary). A notebook's fingerprint chains this with
    its own source and parameters and with the notebooks rendered before it, whose outputs the
    later ones may read."""
    code = [p.read_bytes() for p in sorted((REPO_ROOT / "evogait").glob("*.py"))]
    runs = root / "runs"
    summaries = [
        (folder.name, (folder / RunFolder.SUMMARY).read_bytes())
        for folder in (sorted(runs.iterdir()) if runs.exists() else [])
        if (folder / RunFolder.SUMMARY).exists()
    ]
    return _fingerprint(*code, *(part for run in summaries for part in run))


def _accepted(name: str, parameters: dict) -> dict:
    """The subset of ``parameters`` that the notebook's ``parameters`` cell declares."""
    import papermill

    declared = papermill.inspect_notebook(str(NOTEBOOKS / name))
    return {k: v for k, v in parameters.items() if k in declared}
