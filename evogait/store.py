"""The results store: one folder per run under ``results/runs/<run-id>/``, written atomically.

A run folder holds ``config.json`` (the resolved configuration), ``provenance.json`` (commit,
package versions, machine, profile, seed, wall time, status), ``episodes.csv`` (one row per
training episode, every reward term summed), ``candidates.csv`` (every fitness evaluation of every
reference update), ``references.json`` (the reference chosen at each update), ``policy.pt`` (the
final actor's ``state_dict``, loadable with ``torch.load(weights_only=True)``: all that evaluating
the policy needs), ``summary.json``
(written last: its presence marks a complete run) and, while training, ``checkpoint/``.
Nothing is pickled: JSON, CSV, ``.npz`` without objects and torch state dicts.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import platform
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from importlib import metadata
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import pandas as pd

from evogait import cpu

REPO_ROOT = Path(__file__).resolve().parents[1]
REPO_RESULTS = "results"
"""The default results store, relative to the repository's root."""
RESULTS_ENV_VAR = "EVOGAIT_RESULTS"
T = TypeVar("T")


class CorruptRunError(RuntimeError):
    """A run folder that cannot be trusted; it is reported, never reused or deleted."""


class RunLockedError(RuntimeError):
    """The run is being trained by another live process."""


LOCK_LENT_BY_ENV_VAR = "EVOGAIT_LOCK_LENT_BY"
"""The process id that holds a run's lock on behalf of this process (``make reproduce`` takes
a run's lock, then launches the notebook that trains it)."""


def results_root(root: str | Path | None = None) -> Path:
    """The store's root: ``root``, else ``$EVOGAIT_RESULTS``, else ``results/`` in the repo."""
    if root is not None:
        return Path(root)
    return Path(os.environ.get(RESULTS_ENV_VAR, REPO_ROOT / REPO_RESULTS))


def made_once(folder: Path, recorded: Callable[[], T | None], make: Callable[[], T]) -> T:
    """What ``recorded()`` finds in ``folder``, else what ``make()`` makes (and writes there),
    so that processes wanting the same result at once make it once: ``make`` runs under an
    exclusive ``flock`` on the folder itself (created if missing; the operating system releases
    it when its holder dies), and ``recorded`` is asked again once the lock is held."""
    if (found := recorded()) is not None:
        return found
    folder.mkdir(parents=True, exist_ok=True)
    fd = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        found = recorded()
        return found if found is not None else make()
    finally:
        os.close(fd)


def atomic_write(path: Path, write: Callable[[Path], object]) -> None:
    """Write through a temporary file in the same folder, then rename over ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(Path(tmp))
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_json(path: Path, data: Any) -> None:
    atomic_write(path, lambda p: p.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n"))


def read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise CorruptRunError(f"{path} is missing") from None
    except json.JSONDecodeError as e:
        raise CorruptRunError(f"{path} is not valid JSON ({e})") from None


def write_table(path: Path, rows: list[dict[str, Any]]) -> None:
    atomic_write(path, lambda p: pd.DataFrame(rows).to_csv(p, index=False))


def read_table(path: Path) -> pd.DataFrame:
    """A CSV table of the store; an empty frame when the file has no rows yet."""
    if not path.exists():
        return pd.DataFrame()
    try:
        return pd.read_csv(path)
    except pd.errors.EmptyDataError:
        return pd.DataFrame()
    except (pd.errors.ParserError, UnicodeDecodeError) as e:
        raise CorruptRunError(f"{path} is not a readable CSV table ({e})") from None


def write_arrays(path: Path, arrays: dict[str, np.ndarray]) -> None:
    def write(p: Path) -> None:
        with open(p, "wb") as f:
            np.savez(f, allow_pickle=False, **arrays)

    atomic_write(path, write)


def read_arrays(path: Path) -> dict[str, np.ndarray]:
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except (OSError, ValueError) as e:
        raise CorruptRunError(f"{path} is not a readable array file ({e})") from None


def provenance(profile: str, seed: int) -> dict[str, Any]:
    """Where and with what a run was computed."""
    packages = ("numpy", "torch", "stable_baselines3", "gymnasium", "pybullet", "pandas")
    return {
        **code_version(),
        "python": sys.version.split()[0],
        "packages": {name: _version(name) for name in packages},
        "machine": machine(),
        "profile": profile,
        "seed": seed,
    }


def machine() -> dict[str, Any]:
    """The computer, with its CPU model and vector width (speeds on two models differ by 2x or
    more, and one model name covers processors of both widths), and the boot it runs in: one
    virtual machine of one CPU model ran the same fitness episodes 3.3x slower in one session
    than in another, so only times taken within one boot compare."""
    return {
        "platform": platform.platform(),
        "processor": cpu.cpuinfo_field("model name") or platform.processor() or platform.machine(),
        "vector_extensions": cpu.vector_extensions(),
        "cpu_count": os.cpu_count(),
        "mkl_kernels": cpu.MKL_KERNELS,
        "boot_id": boot_id(),
    }


def boot_id() -> str | None:
    """The kernel's identifier of this boot (Linux), new at every start of the machine; None
    where the system has none."""
    try:
        return Path("/proc/sys/kernel/random/boot_id").read_text().strip() or None
    except OSError:
        return None


def machine_label(machine: Any) -> str | None:
    """A recorded machine as a reader names it: ``AMD EPYC (avx512)``; the processor alone for
    runs recorded before the vector width was; None where nothing usable was recorded."""
    if not isinstance(machine, dict) or not isinstance(machine.get("processor"), str):
        return None
    width = machine.get("vector_extensions")
    return f"{machine['processor']} ({width})" if isinstance(width, str) else machine["processor"]


def code_version(repo: Path = REPO_ROOT) -> dict[str, Any]:
    """The commit of the checkout and whether tracked files other than the results store's
    differ from it: a notebook that writes its output into ``results/`` while it trains (§4.7's)
    has not changed the code that trains. Both None outside a git checkout."""
    changed = _git(
        "status",
        "--porcelain",
        "--untracked-files=no",
        "--",
        ".",
        f":(exclude){REPO_RESULTS}",
        repo=repo,
    )
    return {
        "commit": _git("rev-parse", "HEAD", repo=repo),
        "uncommitted_changes": None if changed is None else bool(changed),
    }


def _git(*args: str, repo: Path = REPO_ROOT) -> str | None:
    try:
        out = subprocess.run(
            ["git", *args], cwd=repo, capture_output=True, text=True, check=True, timeout=10
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip()


def _version(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


class RunFolder:
    """One run's folder in the store."""

    CONFIG = "config.json"
    PROVENANCE = "provenance.json"
    EPISODES = "episodes.csv"
    CANDIDATES = "candidates.csv"
    REFERENCES = "references.json"
    POLICY = "policy.pt"
    SUMMARY = "summary.json"
    CHECKPOINT = "checkpoint"

    def __init__(self, root: str | Path | None, run_id: str):
        self.run_id = run_id
        self.path = results_root(root) / "runs" / run_id
        self.lock_path = results_root(root) / "locks" / f"{run_id}.lock"
        """The run's training lock (outside its folder, which may not exist yet)."""

    def file(self, name: str) -> Path:
        return self.path / name

    @property
    def exists(self) -> bool:
        return self.path.exists()

    @property
    def complete(self) -> bool:
        return self.file(self.SUMMARY).exists()

    def create(self, config: dict[str, Any], profile: str, seed: int) -> None:
        """Start a new run folder with its configuration and provenance."""
        self.path.mkdir(parents=True, exist_ok=True)
        write_json(self.file(self.CONFIG), config)
        write_json(
            self.file(self.PROVENANCE),
            {**provenance(profile, seed), "status": "running", "wall_time_s": 0.0},
        )

    def check_config(self, config: dict[str, Any]) -> None:
        """The folder must hold exactly this configuration, else it is not this run."""
        stored = read_json(self.file(self.CONFIG))
        if stored != json.loads(json.dumps(config)):
            raise CorruptRunError(
                f"{self.file(self.CONFIG)} does not match the requested run {self.run_id}; "
                "the folder was changed by hand or belongs to another version of the code. "
                "Move it away to recompute the run."
            )

    def record_session(self, **fields: Any) -> None:
        """Append one training session (a start or a resume) to the provenance: the step it
        starts from, the commit and the machine that computed it, and ``fields``."""
        sessions = self.provenance().get("sessions", [])
        session = {**code_version(), "machine": machine(), **fields}
        self.update_provenance(sessions=[*sessions, session])

    def update_provenance(self, **fields: Any) -> None:
        write_json(self.file(self.PROVENANCE), {**self.provenance(), **fields})

    def provenance(self) -> dict[str, Any]:
        return read_json(self.file(self.PROVENANCE))

    def config(self) -> dict[str, Any]:
        return read_json(self.file(self.CONFIG))

    def summary(self) -> dict[str, Any]:
        if not self.complete:
            raise CorruptRunError(f"run {self.run_id} is not complete (no {self.SUMMARY})")
        return read_json(self.file(self.SUMMARY))

    def episodes(self) -> pd.DataFrame:
        return read_table(self.file(self.EPISODES))

    def candidates(self) -> pd.DataFrame:
        return read_table(self.file(self.CANDIDATES))

    def policy_sha256(self) -> str:
        """SHA-256 of the run's final policy weights (``policy.pt``): what tells two copies of
        a run, or a record made of another policy, apart."""
        return hashlib.sha256(self.file(self.POLICY).read_bytes()).hexdigest()

    def references(self) -> list[dict[str, Any]]:
        path = self.file(self.REFERENCES)
        return read_json(path) if path.exists() else []

    # -- checkpoints: a folder swapped in whole, its state.json written last --------------------
    @property
    def checkpoint_path(self) -> Path:
        return self.path / self.CHECKPOINT

    def write_checkpoint(self, write: Callable[[Path], None]) -> None:
        """``write(folder)`` fills a fresh folder, which then replaces the checkpoint."""
        new = self.path / f"{self.CHECKPOINT}.new"
        old = self.path / f"{self.CHECKPOINT}.old"
        shutil.rmtree(new, ignore_errors=True)
        new.mkdir(parents=True)
        write(new)
        if not (new / "state.json").exists():
            raise RuntimeError("a checkpoint must end by writing state.json")
        shutil.rmtree(old, ignore_errors=True)
        if self.checkpoint_path.exists():
            os.replace(self.checkpoint_path, old)
        os.replace(new, self.checkpoint_path)
        shutil.rmtree(old, ignore_errors=True)

    def latest_checkpoint(self) -> Path | None:
        """The newest complete checkpoint folder (also one left by a crash mid-swap), or None."""
        for name in (self.CHECKPOINT, f"{self.CHECKPOINT}.old"):
            folder = self.path / name
            if (folder / "state.json").exists():
                return folder
        return None

    @contextmanager
    def training_lock(self) -> Iterator[int | None]:
        """Held while this process trains the run, so that no two processes (on this machine,
        or on machines sharing the store) train it at once: an exclusive ``flock`` on
        ``lock_path``, which the operating system releases when its holders are gone, so a
        crashed holder's lock is never waited on. Yields the locked file descriptor, which the
        holder may pass to a child process (``reproduce`` passes it to the papermill process
        that trains the run, whose kernel then borrows the lock: ``LOCK_LENT_BY_ENV_VAR``);
        yields None to a borrower."""
        path = self.lock_path
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _read_holder(path)
                if _lent_to_me(holder):
                    yield None
                    return
                raise RunLockedError(
                    f"run {self.run_id} is being trained by {_describe(holder)} (lock {path})"
                ) from None
            os.ftruncate(fd, 0)
            me = {"host": socket.gethostname(), "pid": os.getpid(), "since": time.time()}
            os.write(fd, json.dumps(me).encode())
            yield fd
        finally:
            os.close(fd)

    def lock_holder(self) -> dict[str, Any] | None:
        """Who holds the training lock (host, pid, since), or None when nobody does."""
        path = self.lock_path
        if not path.exists():
            return None
        fd = os.open(path, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return _read_holder(path)
        finally:
            os.close(fd)
        return None

    def remove_checkpoint(self) -> None:
        for name in (self.CHECKPOINT, f"{self.CHECKPOINT}.old", f"{self.CHECKPOINT}.new"):
            shutil.rmtree(self.path / name, ignore_errors=True)


def _read_holder(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return {"host": "?", "pid": "?"}  # being written


def _describe(holder: dict[str, Any]) -> str:
    """The lock's holder in words. A holder on this host that has exited lent the lock to a
    process it started (``reproduce`` to a run's notebook), which still trains the run."""
    pid, host = holder.get("pid"), holder.get("host")
    text = f"process {pid} on {host}"
    if host == socket.gethostname() and isinstance(pid, int):
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            text += " (which has exited; a process it started, the run's notebook, still holds it)"
        except PermissionError:
            pass  # alive, another user's
    return text


def _lent_to_me(holder: dict[str, Any]) -> bool:
    """The lock is held, for this process, by the process that launched it."""
    lender = os.environ.get(LOCK_LENT_BY_ENV_VAR, "")
    return (
        lender.isdigit()
        and holder.get("pid") == int(lender)
        and holder.get("host") == socket.gethostname()
    )


def list_runs(root: str | Path | None = None) -> pd.DataFrame:
    """One row per run folder: id, group, terrain, algorithm, V_d, pushes, agents, seed,
    profile, status (complete, resumable, started, failed with its error, or corrupt), wall time."""
    rows = []
    runs = results_root(root) / "runs"
    for folder in sorted(runs.iterdir()) if runs.exists() else []:
        if not folder.is_dir():
            continue
        run = RunFolder(root, folder.name)
        row: dict[str, Any] = {"run_id": folder.name}
        try:
            cfg, prov = run.config(), run.provenance()
            row.update({k: cfg[k] for k in ("group", "terrain", "algorithm")})
            row["V_d"] = cfg["env"]["desired_speed_m_s"]
            row["pushes"] = cfg["env"]["pushes"]
            row["agents"] = cfg.get("agents", 1)  # written only when several
            row.update({k: cfg[k] for k in ("seed", "profile")})
            status = (
                "complete"
                if run.complete
                else ("resumable" if run.latest_checkpoint() else "started")
            )
            if not run.complete and prov.get("status") == "failed":
                status = f"failed ({status}): {prov.get('error')}"
            row.update(status=status, wall_time_s=prov.get("wall_time_s"))
            row["steps"] = prov.get("steps_done")
        except (CorruptRunError, KeyError) as e:
            row.update(status=f"corrupt: {e}")
        rows.append(row)
    return pd.DataFrame(rows)


def markdown_table(table: pd.DataFrame) -> str:
    """A pipe table of ``table`` (empty cells for missing values)."""
    cells = table.astype(object).where(table.notna(), "")
    lines = ["| " + " | ".join(map(str, table.columns)) + " |"]
    lines.append("|" + "---|" * len(table.columns))
    lines += [
        "| " + " | ".join(str(v).replace("|", "\\|") for v in row) + " |"
        for row in cells.itertuples(index=False)
    ]
    return "\n".join(lines) + "\n"


def write_report_table(folder: Path, stem: str, table: pd.DataFrame) -> None:
    """A table of the study as ``<stem>.csv`` and ``<stem>.md`` in ``folder``, atomically."""
    atomic_write(folder / f"{stem}.csv", lambda p: table.to_csv(p, index=False))  # dtypes kept
    atomic_write(folder / f"{stem}.md", lambda p: p.write_text(markdown_table(table)))
