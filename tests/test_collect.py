"""``collect``: complete runs of a working store carried into the committed one with their
rendered notebook and walking test, without their checkpoint; runs still training left; a
committed store that already holds a different folder of a run refused before anything moves."""

import shutil

import pytest

from evogait.store import RunFolder
from evogait.study import evaluation
from evogait.study.collect import collect


def test_a_complete_run_is_carried_with_its_notebook_and_walking_test(smoke_store, tmp_path):
    source, config = smoke_store  # trained by train(): no rendered notebook, no walking test
    (RunFolder(source, config.run_id).path / "checkpoint").mkdir()  # as a crash could leave
    dest = tmp_path / "committed"
    collected = collect(source, dest, say=lambda _: None)
    run = RunFolder(dest, config.run_id)
    notebook = dest / "notebooks" / "runs" / f"{config.run_id}.ipynb"
    walking = evaluation.walking_folder(config, dest)
    assert set(collected.written) == {run.path, notebook, walking}
    assert run.complete and not (run.path / "checkpoint").exists()
    assert notebook.stat().st_size > 0
    record = evaluation.walking_record(config, dest, evaluation.RUN_WALKING_TEST, compute=False)
    assert record is not None and record["episodes"] == 10 and record["duration_s"] == 20.0
    kept = evaluation.walking_record(config, source, evaluation.RUN_WALKING_TEST, compute=False)
    assert kept == record  # recorded in the working store too
    again = collect(source, dest, say=lambda _: None)
    assert again.written == () and again.left == ((config.run_id, f"already in {dest}"),)


def test_a_different_folder_in_the_committed_store_stops_the_collection(smoke_store, tmp_path):
    source, config = smoke_store
    dest = tmp_path / "committed"
    half = RunFolder(dest, config.run_id)
    shutil.copytree(RunFolder(source, config.run_id).path, half.path)
    (half.path / RunFolder.SUMMARY).unlink()  # an incomplete copy
    before = sorted(p.name for p in half.path.iterdir())
    with pytest.raises(ValueError, match="nothing was copied") as refused:
        collect(source, dest, say=lambda _: None)
    assert f"{half.path} (incomplete)" in str(refused.value)
    assert sorted(p.name for p in half.path.iterdir()) == before
    assert not (dest / "notebooks").exists() and not (dest / "walking").exists()


def test_a_run_still_training_is_left_in_the_working_store(smoke_store, tmp_path):
    source, config = smoke_store
    training = tmp_path / "working"
    shutil.copytree(RunFolder(source, config.run_id).path, training / "runs" / config.run_id)
    (training / "runs" / config.run_id / RunFolder.SUMMARY).unlink()
    (training / "runs" / "g2-flat-sac-s1-smoke-0badf01d").mkdir()  # a folder left unreadable
    collected = collect(training, tmp_path / "committed", say=lambda _: None)
    assert collected.written == ()
    (run_id, why), (broken, unreadable) = collected.left  # in the order of their ids
    assert run_id == config.run_id and why.startswith(
        f"not complete (step {config.schedule.total_steps})"
    )
    assert broken == "g2-flat-sac-s1-smoke-0badf01d" and "unreadable" in unreadable
    assert not (tmp_path / "committed" / "runs").exists()


def test_bad_stores_and_selections_are_named(smoke_store, tmp_path):
    source, _ = smoke_store
    with pytest.raises(ValueError, match="both are"):
        collect(source, source)
    with pytest.raises(ValueError, match="has no runs/ folder"):
        collect(tmp_path / "nothing", tmp_path / "committed")
    with pytest.raises(ValueError, match=r"no run of .* matches \['g9-'\]"):
        collect(source, tmp_path / "committed", only=["g9-"])
