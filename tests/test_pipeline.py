"""`make reproduce`: the grid through papermill, skipping complete runs, clear errors."""

import json
import shutil
import subprocess
import sys

import nbformat
import pytest

from evogait.learn.config import make_run_config
from evogait.store import REPO_ROOT, RunFolder
from evogait.study import pipeline
from evogait.study.experiments import (
    STUDY_SEEDS,
    TERRAIN_READINGS,
    fig5_runs,
    grid_progress,
    study_grid,
)
from evogait.study.pipeline import reproduce
from evogait.study.stats import MIN_SEEDS


def test_grid_covers_the_papers_comparisons():
    grid = study_grid("smoke", (0, 1))
    ids = [c.run_id for c in grid]
    assert len(ids) == len(set(ids)) == 2 * (37 + 4)  # 4 runs of the flight reading of h
    assert {c.algorithm for c in grid} == {"sac", "ddpg", "td3"}
    assert {c.env.desired_speed_m_s for c in grid} == {0.5, 1.5, 2.5}
    assert any(c.env.pushes for c in grid)
    assert {c.group for c in grid} == set(range(6))
    # ordered by claim: §4.3's groups 1 and 2 on the Fig. 5 terrains first, for every seed
    first = grid[: 2 * 2 * 7]
    assert {(c.group, c.seed) for c in first} == {(g, s) for g in (1, 2) for s in (0, 1)}
    assert [c.seed for c in first] == [0] * 14 + [1] * 14
    assert {c.h_reading for c in first} == {"riser"}
    flight = [c for c in grid if c.h_reading == "flight"]
    assert grid[28:36] == flight and {c.group for c in flight} == {1, 2}
    pairs = {(c.terrain, c.h_reading) for c in grid[:36]}  # what the analyses enumerate
    assert pairs == set(TERRAIN_READINGS) and len(TERRAIN_READINGS) == 7 + 2
    assert len(STUDY_SEEDS) == MIN_SEEDS  # the study's seeds give verdicts that are not indicative
    fig5 = [c for c in grid if c.group in (0, 1, 2, 5) and c.algorithm == "sac"]
    fig5 = [c for c in fig5 if c.env.desired_speed_m_s == 0.5 and not c.env.pushes]
    assert fig5_runs("smoke", (0, 1)) == fig5 and len(fig5) == 2 * (4 * 7 + 4)


def test_grid_progress_lists_the_grid_in_order_with_each_runs_status(smoke_store, tmp_path):
    root, config = smoke_store  # group 2 on flat ground, complete
    RunFolder(root, "g1-flat-sac-s0-smoke-00000000").path.mkdir()  # not of the grid: not listed
    progress = grid_progress("smoke", (0,), root)
    assert list(progress["run_id"]) == [c.run_id for c in study_grid("smoke", (0,))]
    done = progress.set_index("run_id").loc[config.run_id]
    assert done["status"] == "complete" and done["steps"] == config.schedule.total_steps
    rest = progress[progress["run_id"] != config.run_id]
    assert set(rest["status"]) == {"not started"} and (rest["steps"] == 0).all()


def test_reproduce_trains_through_papermill_then_skips(tmp_path, capsys):
    config = make_run_config(1, "flat", 0, "smoke")
    reproduce("smoke", (0,), tmp_path, only=[config.run_id], analysis=False)
    folder = RunFolder(tmp_path, config.run_id)
    assert folder.complete
    assert (tmp_path / "notebooks" / "runs" / f"{config.run_id}.ipynb").exists()
    assert (tmp_path / "logs" / f"{config.run_id}.log").exists()
    stamp = folder.file(RunFolder.SUMMARY).stat().st_mtime_ns
    capsys.readouterr()
    reproduce("smoke", (0,), tmp_path, only=[config.run_id], analysis=False)
    assert "complete, skipped" in capsys.readouterr().out
    assert folder.file(RunFolder.SUMMARY).stat().st_mtime_ns == stamp  # no training
    (tmp_path / "notebooks" / "runs" / f"{config.run_id}.ipynb").unlink()
    # a complete run copied in without its notebook is rendered, and its seconds, not a
    # training's, stay out of the estimate of the time left
    assert pipeline.train_run(config, tmp_path) == ("rendered", None)
    assert folder.file(RunFolder.SUMMARY).stat().st_mtime_ns == stamp


def test_the_notebooks_rendered_alone_come_last_and_claims_last_of_all():
    alone = pipeline.RENDERED_ALONE
    assert pipeline.ANALYSIS_NOTEBOOKS[-len(alone) :] == alone
    assert alone[-1] == "99_claims.ipynb"


def test_two_concurrent_reproduce_calls_never_train_a_run_twice(tmp_path):
    """Two ``make reproduce`` processes on one store, each with two workers, share out the runs:
    each run is trained by exactly one of them (one training session, from step 0)."""
    ids = [make_run_config(g, "flat", 0, "smoke").run_id for g in (0, 1, 2)]
    command = [sys.executable, "-m", "evogait", "reproduce", "--profile", "smoke"]
    command += ["--results", str(tmp_path), "--no-analysis", "--workers", "2", "--only", *ids]
    calls = [
        subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        for _ in range(2)
    ]
    outputs = [call.communicate()[0] for call in calls]
    assert [call.returncode for call in calls] == [0, 0], outputs
    for run_id in ids:
        folder = RunFolder(tmp_path, run_id)
        assert folder.complete, outputs
        assert [s["from_step"] for s in folder.provenance()["sessions"]] == [0], outputs
        assert folder.lock_holder() is None


FLAKY_KERNEL = """import pathlib, sys
started = pathlib.Path(__file__).with_name("started")
if not started.exists():  # the first start dies, as one handed a port already taken
    started.touch()
    sys.exit(1)
from ipykernel import kernelapp
kernelapp.launch_new_instance()
"""


@pytest.mark.parametrize("fails_in_a_cell", [False, True])
def test_a_kernel_that_dies_before_the_first_cell_is_started_again(
    tmp_path, monkeypatch, fails_in_a_cell
):
    """A kernel that dies before it answers (two papermill processes starting at once can be
    handed one port) is started again; a notebook that then fails in a cell is not run again."""
    kernel = tmp_path / "jupyter" / "kernels" / "python3"
    kernel.mkdir(parents=True)
    (tmp_path / "kernel.py").write_text(FLAKY_KERNEL)
    spec = {
        "argv": [sys.executable, str(tmp_path / "kernel.py"), "-f", "{connection_file}"],
        "display_name": "dies at its first start",
        "language": "python",
    }
    (kernel / "kernel.json").write_text(json.dumps(spec))
    monkeypatch.setenv("JUPYTER_PATH", str(tmp_path / "jupyter"))
    monkeypatch.setattr(pipeline, "NOTEBOOKS", tmp_path)
    cell = "raise ValueError('in a cell')" if fails_in_a_cell else "print('ran')"
    nbformat.write(
        nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(cell)]), tmp_path / "one.ipynb"
    )
    output, log = tmp_path / "out" / "one.ipynb", tmp_path / "one.log"
    if fails_in_a_cell:
        with pytest.raises(RuntimeError, match=f"notebook one.ipynb failed .*see {log}"):
            pipeline.execute_notebook("one.ipynb", output, {}, 60, log)
    else:
        pipeline.execute_notebook("one.ipynb", output, {}, 60, log)
        assert nbformat.read(output, as_version=4).cells[0].outputs[0]["text"] == "ran\n"
    logged = log.read_text()
    assert logged.count("Input Notebook:") == 2  # the start that died and one more
    assert "no kernel answered (start 1 of 3); starting another" in logged


def test_reproduce_rejects_bad_input(tmp_path):
    with pytest.raises(ValueError, match="unknown profile 'fast'"):
        reproduce("fast", (0,), tmp_path)
    with pytest.raises(ValueError, match="no run of the grid matches"):
        reproduce("smoke", (0,), tmp_path, only=["g9-moon"])


def test_analysis_notebooks_render_again_only_when_their_inputs_change(
    tmp_path, capsys, monkeypatch
):
    monkeypatch.setattr(pipeline, "ANALYSIS_NOTEBOOKS", ("12_table5_algorithms.ipynb",))
    output = tmp_path / "notebooks" / "12_table5_algorithms_smoke.ipynb"
    reproduce("smoke", (0,), tmp_path, only=["g1-flat"])
    stamp = output.stat().st_mtime_ns
    capsys.readouterr()
    reproduce("smoke", (0,), tmp_path, only=["g1-flat"])
    assert "its inputs are unchanged, not re-rendered" in capsys.readouterr().out
    assert output.stat().st_mtime_ns == stamp
    reproduce("smoke", (0,), tmp_path, only=["g0-flat"])  # a new complete run in the store
    assert "rendering 12_table5_algorithms.ipynb" in capsys.readouterr().out
    assert output.stat().st_mtime_ns != stamp
    # a change of the library's code in a subpackage
    library = tmp_path / "library"
    shutil.copytree(pipeline.LIBRARY, library, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(pipeline, "LIBRARY", library)
    reproduce("smoke", (0,), tmp_path, only=["g0-flat"])
    assert "its inputs are unchanged, not re-rendered" in capsys.readouterr().out
    terrain = library / "sim" / "terrain.py"
    terrain.write_text(terrain.read_text() + "\n# a change\n")
    reproduce("smoke", (0,), tmp_path, only=["g0-flat"])
    assert "rendering 12_table5_algorithms.ipynb" in capsys.readouterr().out


def test_paths_inside_the_repository_are_passed_relative(tmp_path):
    inside = REPO_ROOT / "results"
    assert pipeline._in_repo(inside / "notebooks" / "x.ipynb") == "results/notebooks/x.ipynb"
    assert pipeline._seen_from_notebooks(inside) == "../results"
    assert pipeline._seen_from_notebooks(tmp_path) == str(tmp_path.resolve())


def test_the_training_notebook_takes_every_parameter_of_a_run():
    """Each choice that names a run (the h reading included) reaches the training notebook,
    which resolves the same id from them."""
    import papermill

    from evogait.study.pipeline import NOTEBOOKS, TRAINING_NOTEBOOK, run_parameters

    declared = papermill.inspect_notebook(str(NOTEBOOKS / TRAINING_NOTEBOOK))
    config = make_run_config(1, "up_downstairs", 0, "smoke", h_reading="flight")
    parameters = run_parameters(config, REPO_ROOT / "results")
    assert set(parameters) <= set(declared)
    choices = {k: v for k, v in parameters.items() if k not in ("run_id", "results")}
    assert make_run_config(**choices).run_id == config.run_id
