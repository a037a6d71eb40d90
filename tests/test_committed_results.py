"""The run folders committed under ``results/runs`` are whole, finished runs of this code: each
holds every file of a complete run, its configuration reproduces its id, and its provenance names
a clean commit of this repository's history; and ``results/README.md`` gives each run the wall
time and final reward that its own files hold."""

import json
import subprocess
from collections import defaultdict
from pathlib import Path

import pytest

from evogait.learn.config import RunConfig
from evogait.study.data import final_reward

REPO = Path(__file__).resolve().parents[1]
COMPLETE_RUN_FILES = {
    "config.json",
    "provenance.json",
    "summary.json",
    "episodes.csv",
    "candidates.csv",
    "references.json",
    "reference.json",
    "policy.pt",
}


def _git(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["git", *args], cwd=REPO, capture_output=True, text=True)


def _committed_runs() -> dict[str, set[str]]:
    """The files git tracks in each run folder (none outside a git checkout)."""
    listing = _git("ls-files", "results/runs")
    runs: dict[str, set[str]] = defaultdict(set)
    for line in listing.stdout.splitlines() if listing.returncode == 0 else []:
        run_id, _, name = line.removeprefix("results/runs/").partition("/")
        runs[run_id].add(name)
    return dict(runs)


COMMITTED_RUNS = _committed_runs()
SHALLOW_CLONE = _git("rev-parse", "--is-shallow-repository").stdout.strip() == "true"
"""A shallow clone lacks the older commits that the provenance files name."""


@pytest.mark.parametrize(("run_id", "files"), sorted(COMMITTED_RUNS.items()))
def test_a_committed_run_is_complete_and_traceable(run_id, files):
    assert COMPLETE_RUN_FILES <= files, f"{run_id} lacks {sorted(COMPLETE_RUN_FILES - files)}"
    folder = REPO / "results" / "runs" / run_id
    config = RunConfig.from_dict(json.loads((folder / "config.json").read_text()))
    assert config.run_id == run_id
    provenance = json.loads((folder / "provenance.json").read_text())
    assert provenance["status"] == "complete"
    assert provenance["profile"] == config.profile != "smoke"
    assert provenance["uncommitted_changes"] is False
    if SHALLOW_CLONE:
        return
    commit = provenance["commit"]
    assert _git("cat-file", "-e", f"{commit}^{{commit}}").returncode == 0, (
        f"{run_id} was trained from {commit}, which is not in this repository's history"
    )


def _results_readme_run_rows() -> list[dict[str, str]]:
    """The rows of ``results/README.md``'s tables that name a run in their first cell, as
    ``{column header: cell}``."""
    rows, header = [], None
    for line in (REPO / "results" / "README.md").read_text(encoding="utf-8").splitlines():
        if not line.startswith("|"):
            header = None
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if header is None:
            header = cells
        elif cells[0].startswith("`") and cells[0].strip("`") in COMMITTED_RUNS:
            rows.append(dict(zip(header, cells, strict=True)))
    return rows


def _number(cell: str) -> float:
    return float(cell.removesuffix(" s").replace("−", "-"))


@pytest.mark.parametrize(
    "row",
    [r for r in _results_readme_run_rows() if {"wall time", "final reward"} <= r.keys()],
    ids=lambda r: r["run"].strip("`"),
)
def test_results_readme_gives_each_run_its_own_wall_time_and_final_reward(row):
    run_id = row["run"].strip("`")
    folder = REPO / "results" / "runs" / run_id
    config = RunConfig.from_dict(json.loads((folder / "config.json").read_text()))
    provenance = json.loads((folder / "provenance.json").read_text())
    assert _number(row["wall time"]) == round(provenance["wall_time_s"]), run_id
    assert _number(row["final reward"]) == round(final_reward(config, REPO / "results"), 1), run_id


def test_notebook_13_reads_the_committed_parallel_measurement_back():
    """Notebook 13 measures §4.7 at a seed of its own: a ``make reproduce`` over the grid's seeds
    must find its committed runs complete (read back) rather than train new ones for hours."""
    import papermill

    from evogait.study.scaling import parallel_store

    measured = json.loads((REPO / "results" / "tables" / "parallel_quick.json").read_text())
    declared = papermill.inspect_notebook(str(REPO / "notebooks" / "13_parallel_training.ipynb"))
    assert "seeds" not in declared
    seed = int(declared["seed"]["default"])
    assert {m["seed"] for m in measured.values()} == {seed}
    runs = parallel_store("quick", REPO / "results") / "runs"
    for terrain in measured:
        assert list(runs.glob(f"g2-{terrain}-sac-s{seed}-quick-*")), terrain
