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

from evogait.learn.config import PROFILES, RunConfig
from evogait.store import (
    LOCK_LENT_BY_ENV_VAR,
    REPO_ROOT,
    RunFolder,
    RunLockedError,
    read_json,
    results_root,
    write_json,
)
from evogait.study.experiments import study_grid

NOTEBOOKS = REPO_ROOT / "notebooks"
LIBRARY = REPO_ROOT / "evogait"
"""The library's code, every subpackage of it, whose change renders the analysis notebooks anew."""
TRAINING_NOTEBOOK = "01_train.ipynb"
ANALYSIS_NOTEBOOKS = (
    "02_reference_generator.ipynb",
    "05_training_rewards.ipynb",
    "06_walking_performance.ipynb",
    "08_terrain_power_wsm.ipynb",
    "11_reward_constituents.ipynb",
    "12_table5_algorithms.ipynb",
    "14_robustness.ipynb",
    "13_parallel_training.ipynb",
    "99_claims.ipynb",
)
"""Rendered after the grid; each one's fingerprint covers those before it in this order."""
RENDERED_ALONE = ("13_parallel_training.ipynb", "99_claims.ipynb")
"""The last analysis notebooks, rendered one after the other with nothing beside them: §4.7's
measurement times its trainings alone, and the claims read what every notebook records. The
others read nothing of one another and render side by side, one per worker (a walking test or
trace that two of them need is computed once: ``evaluation.walking_record``)."""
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
        "h_reading": config.h_reading,
        "run_id": config.run_id,
        "results": _seen_from_notebooks(root),
    }


KERNEL_STARTS = 3
"""How often a notebook's kernel is started before its failure to start is a failure: the
launching process picks a kernel's ports and frees them for the kernel to bind, so two
papermill processes starting at once can be handed the same port and one kernel dies
("Address already in use", nteract/papermill#511). No cell has run then, so starting again
loses nothing."""
KERNEL_STARTED = "Executing notebook with kernel:"
"""What papermill logs once the kernel has answered, before the first cell."""


def execute_notebook(
    name: str,
    output: Path,
    parameters: dict,
    timeout_s: int,
    log: Path,
    env: dict | None = None,
    pass_fds: tuple[int, ...] = (),
) -> None:
    """One papermill process for one notebook (with ``env`` added to its environment and the
    file descriptors ``pass_fds`` inherited); its output goes to ``log``; failure raises. A
    kernel that dies before the first cell is started again (``KERNEL_STARTS``)."""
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
    log.write_text("")
    for start in range(1, KERNEL_STARTS + 1):
        logged_before = log.stat().st_size
        with open(log, "a") as f:
            done = subprocess.run(
                command,
                stdout=f,
                stderr=subprocess.STDOUT,
                cwd=REPO_ROOT,
                env={**os.environ, **(env or {})},
                pass_fds=pass_fds,
            )
        if done.returncode == 0 or KERNEL_STARTED in _logged_since(log, logged_before):
            break
        if start < KERNEL_STARTS:
            with open(log, "a") as f:
                f.write(
                    f"\nno kernel answered (start {start} of {KERNEL_STARTS}); starting another\n"
                )
    if done.returncode != 0:
        raise RuntimeError(f"notebook {name} failed (exit {done.returncode}); see {log}")


def _logged_since(log: Path, offset: int) -> str:
    with open(log, "rb") as f:
        f.seek(offset)
        return f.read().decode(errors="replace")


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


class _Progress:
    """One line per run that starts or ends, with the elapsed time and, once runs trained from
    their first step have ended, an estimate of the time left (their mean time × runs left ÷
    workers; a run only rendered or resumed says nothing of a whole run's time)."""

    def __init__(self, total: int, workers: int):
        self.total, self.workers = total, workers
        self.started = time.perf_counter()
        self.finished = 0
        self.trained_s: list[float] = []
        self._lock = threading.Lock()

    def say(self, text: str) -> None:
        with self._lock:
            print(f"{text} ({time.perf_counter() - self.started:.0f} s elapsed)", flush=True)

    def finish(self, head: str, outcome: str, trained_s: float | None) -> None:
        with self._lock:
            self.finished += 1
            if trained_s is not None:
                self.trained_s.append(trained_s)
            left = self.total - self.finished
            eta = ""
            if self.trained_s and left:
                mean = sum(self.trained_s) / len(self.trained_s)
                eta = f", about {mean * left / self.workers / 60:.0f} min left"
            elapsed = time.perf_counter() - self.started
            print(
                f"{head}: {outcome} [{self.finished}/{self.total} runs{eta}; "
                f"{elapsed:.0f} s elapsed]",
                flush=True,
            )


LEFT_TO_ANOTHER = "left to the process that trains it"


def rendered_run_notebook(root: Path, run_id: str) -> Path:
    """Where a run's rendered training notebook lives in the store ``root``."""
    return root / "notebooks" / "runs" / f"{run_id}.ipynb"


def train_run(config: RunConfig, root: Path, say=print) -> tuple[str, float | None]:
    """Train (or resume, or only render) one run of the grid through its notebook, under the
    run's training lock: papermill inherits the locked descriptor (so the lock lives as long as
    the process that trains), and the notebook's kernel borrows it. Returns the outcome
    ("complete, skipped", "rendered", "resumed, done", "done", ``LEFT_TO_ANOTHER`` ..., or
    "failed: ...") and, for a run trained from its first step ("done"), the seconds it took."""
    folder = RunFolder(root, config.run_id)
    rendered = rendered_run_notebook(root, config.run_id)
    if folder.complete and rendered.exists():
        return "complete, skipped", None
    try:
        with folder.training_lock() as lock:
            if folder.complete and rendered.exists():  # finished by the lock's last holder
                return "complete, skipped", None
            action = (
                "rendering"
                if folder.complete
                else ("resuming" if folder.latest_checkpoint() is not None else "training")
            )
            log = root / "logs" / f"{config.run_id}.log"
            say(f"{config.run_id}: {action} (progress in {log})")
            start = time.perf_counter()
            execute_notebook(
                TRAINING_NOTEBOOK,
                rendered,
                run_parameters(config, root),
                TRAINING_TIMEOUT_S[config.profile],
                log,
                env={LOCK_LENT_BY_ENV_VAR: str(os.getpid())},
                pass_fds=() if lock is None else (lock,),
            )
    except RunLockedError as e:
        return f"{LEFT_TO_ANOTHER} ({e})", None
    except Exception as e:  # a run's failure must not stop the others
        return f"failed: {type(e).__name__}: {e}", None
    if action == "training":
        return "done", time.perf_counter() - start
    return ("rendered" if action == "rendering" else "resumed, done"), None


def _train_on_ray(config: RunConfig, root: str) -> tuple[str, float | None, str]:
    """A Ray task: ``train_run`` on whichever node runs it; also says which node that was."""
    import ray

    outcome, seconds = train_run(config, Path(root))
    return outcome, seconds, ray.get_runtime_context().get_node_id()[:8]


def _task_result(ray, ready) -> tuple[str, float | None, str]:
    try:
        return ray.get(ready)
    except ray.exceptions.RayError as e:  # the task's worker or node died
        return f"failed: {type(e).__name__}: {e}", None, "?"


def reproduce(
    profile: str,
    seeds: Iterable[int] = (0,),
    root=None,
    only: Iterable[str] = (),
    analysis: bool = True,
    workers: int | None = None,
    address: str | None = None,
) -> None:
    """Train what the grid still lacks, then render the analysis notebooks.

    Runs train ``workers`` at a time on this machine (default: one per core), or, with
    ``address`` (or ``$RAY_ADDRESS``), as tasks of one CPU each on that Ray cluster, whose nodes
    must see the store at the same path. A failed run does not stop the others; the failures
    are reported together at the end of the training phase."""
    if profile not in PROFILES:
        raise ValueError(f"unknown profile {profile!r}; choose one of {sorted(PROFILES)}")
    workers = workers or os.cpu_count() or 1
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    address = address or os.environ.get("RAY_ADDRESS")
    seeds = tuple(seeds)
    root = results_root(root).resolve()
    grid = _select(study_grid(profile, seeds), only)
    heads = {c.run_id: f"[{i}/{len(grid)}] {c.run_id}" for i, c in enumerate(grid, 1)}
    outcomes: dict[str, str] = {}
    if address:
        progress = _Progress(len(grid), _ray_workers(address))
        for run_id, (outcome, seconds, node) in _run_on_ray(grid, root, address):
            progress.finish(heads[run_id], f"{outcome} (node {node})", seconds)
            outcomes[run_id] = outcome
    else:
        progress = _Progress(len(grid), workers)

        def one(config: RunConfig) -> None:
            outcome, seconds = train_run(config, root, progress.say)
            progress.finish(heads[config.run_id], outcome, seconds)
            outcomes[config.run_id] = outcome

        pool = ThreadPoolExecutor(workers)
        try:
            list(pool.map(one, grid))
        finally:  # on Ctrl-C no queued run starts (running notebooks get the signal too)
            pool.shutdown(wait=True, cancel_futures=True)
    failures = [f"{i}: {o}" for i, o in outcomes.items() if o.startswith("failed")]
    if failures:
        raise RuntimeError(f"{len(failures)} run(s) failed:\n  " + "\n  ".join(failures))
    elsewhere = [i for i, o in outcomes.items() if o.startswith(LEFT_TO_ANOTHER)]
    if elsewhere and analysis:
        print(
            f"{len(elsewhere)} run(s) are being trained by other processes; the analysis "
            "notebooks are rendered once they are complete (run make reproduce again)",
            flush=True,
        )
        return
    started = progress.started
    if not analysis:
        return
    common = {
        "profile": profile,
        "seeds": ",".join(map(str, seeds)),
        "results": _seen_from_notebooks(root),
    }
    record = root / "notebooks" / f"rendered_inputs_{profile}.json"
    rendered_from = read_json(record) if record.exists() else {}
    chain = _store_fingerprint(root)
    fingerprints, parameters = {}, {}
    for name in ANALYSIS_NOTEBOOKS:
        parameters[name] = _accepted(name, common)
        chain = _fingerprint(chain, (NOTEBOOKS / name).read_bytes(), json.dumps(parameters[name]))
        fingerprints[name] = chain
    recording = threading.Lock()

    def render(name: str) -> None:
        stem = Path(name).stem
        output = root / "notebooks" / f"{stem}_{profile}.ipynb"
        if output.exists() and rendered_from.get(name) == fingerprints[name]:
            progress.say(f"{name}: its inputs are unchanged, not re-rendered")
            return
        progress.say(f"rendering {name}")
        log = root / "logs" / f"{stem}_{profile}.log"
        execute_notebook(name, output, parameters[name], ANALYSIS_TIMEOUT_S, log)
        with recording:
            rendered_from[name] = fingerprints[name]
            write_json(record, rendered_from)

    alone = [name for name in ANALYSIS_NOTEBOOKS if name in RENDERED_ALONE]
    with ThreadPoolExecutor(workers) as pool:
        list(pool.map(render, [name for name in ANALYSIS_NOTEBOOKS if name not in alone]))
    for name in alone:
        render(name)
    print(f"done in {time.perf_counter() - started:.0f} s; results in {root}", flush=True)


def _connect_to_ray(address: str):
    """Ray, connected to the cluster at ``address`` (once per process)."""
    try:
        import ray
    except ImportError:
        raise RuntimeError(
            "a Ray cluster address was given but Ray is not installed; "
            "install it (pip install 'ray==<the version in environment.lock>') or drop the address"
        ) from None
    if not ray.is_initialized():
        ray.init(address=address, log_to_driver=False)
    return ray


def _ray_workers(address: str) -> int:
    ray = _connect_to_ray(address)
    return max(1, int(ray.cluster_resources().get("CPU", 1)))


def _run_on_ray(grid: list[RunConfig], root: Path, address: str):
    """Yield (run id, (outcome, seconds, node)) as the cluster's tasks finish."""
    ray = _connect_to_ray(address)
    task = ray.remote(num_cpus=1)(_train_on_ray)
    pending = {task.remote(config, str(root)): config.run_id for config in grid}
    try:
        while pending:
            (ready,), _ = ray.wait(list(pending), num_returns=1)
            yield pending.pop(ready), _task_result(ray, ready)
    finally:
        ray.shutdown()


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
    code = [
        part
        for path in sorted(LIBRARY.rglob("*.py"))
        for part in (path.relative_to(LIBRARY).as_posix(), path.read_bytes())
    ]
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
