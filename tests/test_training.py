"""Algorithm 3 under the smoke profile: groups, schedule, locking, buffer, determinism, resume."""

import io
import json
import os
import signal
import socket
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch

from evogait.learn.config import GROUPS, PROFILES, make_run_config
from evogait.learn.trainer import Trainer, UpdatePlan
from evogait.learn.training import train
from evogait.store import REPO_ROOT, CorruptRunError, RunFolder, RunLockedError, list_runs


@pytest.mark.parametrize("group", sorted(GROUPS))
def test_every_group_trains_under_smoke(tmp_path, group):
    config = make_run_config(group, "flat", 0, "smoke")
    folder = train(config, root=tmp_path, progress=False)
    summary = folder.summary()
    assert summary["training_steps"] == PROFILES["smoke"].total_steps
    episodes = folder.episodes()
    assert len(episodes) == summary["episodes"] > 0
    assert {f"reward_{t}" for t in ("velocity", "energy", "base_motion")} <= set(episodes)
    weights = torch.load(folder.file(RunFolder.POLICY), weights_only=True)
    assert "mu.weight" in weights and not any("critic" in k for k in weights)  # the actor alone
    references = folder.references()
    if GROUPS[group].reference_update is None:
        assert references == [] and summary["ec_transitions"] == 0
    else:
        assert [r["step"] for r in references] == UpdatePlan(config).update_steps() == [100, 200]
        candidates = folder.candidates()
        u = config.update
        searched = PROFILES["smoke"].ec_generations * PROFILES["smoke"].ec_candidates
        reevaluated = (u.reevaluated_candidates + 1) * u.reevaluation_starts
        assert len(candidates) == 2 * (1 + searched + reevaluated)
        assert (candidates["phase"] == "reevaluation").sum() == 2 * reevaluated
        assert candidates["transitions"].sum() == summary["ec_transitions"]
        # the best candidate an update found is among those it re-evaluates, for every optimizer
        vector = candidates.filter(regex=r"^v\d+$").columns
        for _, rows in candidates.groupby("update"):
            looked = rows[rows["phase"] != "reevaluation"]
            best = looked.loc[looked["fitness"].idxmax(), vector].to_numpy(float)
            again = rows.loc[rows["phase"] == "reevaluation", vector].to_numpy(float)
            assert (again == best).all(axis=1).any()
        total = summary["training_steps"] + summary["ec_transitions"]
        assert summary["replay_buffer_size"] == total
    prov = folder.provenance()
    assert prov["status"] == "complete" and prov["profile"] == "smoke" and prov["seed"] == 0
    assert prov["packages"]["stable_baselines3"] and prov["wall_time_s"] > 0


def test_training_leaves_no_logger_folder_in_the_temporary_folder(tmp_path, monkeypatch):
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    train(make_run_config(0, "flat", 0, "smoke"), root=tmp_path / "store", progress=False)
    assert not any(p.name.startswith("SB3-") for p in scratch.iterdir())


def _trainer_before_first_update(root):
    """A group-2 smoke trainer that has trained up to its first reference update (step 100)."""
    config = make_run_config(2, "flat", 0, "smoke")
    folder = RunFolder(root, config.run_id)
    folder.create(config.to_dict(), "smoke", 0)
    trainer = Trainer(config, folder, progress=False)
    trainer.model.learn(100, callback=trainer.recorder, reset_num_timesteps=False)
    return trainer


def test_reference_update_locks_the_policy_and_fills_the_buffer(tmp_path):
    trainer = _trainer_before_first_update(tmp_path)
    before = {k: v.clone() for k, v in trainer.model.policy.state_dict().items()}
    size = trainer.model.replay_buffer.size()
    trainer.update_reference(100)
    after = trainer.model.policy.state_dict()
    assert all(torch.equal(before[k], after[k]) for k in before)  # bit-equal
    added = sum(c["transitions"] for c in trainer.updater.candidates)
    assert trainer.model.replay_buffer.size() == size + added == size + trainer.updater.transitions
    trainer.close()


def test_same_seed_gives_identical_metrics(tmp_path):
    config = make_run_config(2, "flat", 3, "smoke")
    a = train(config, root=tmp_path / "a", progress=False)
    b = train(config, root=tmp_path / "b", progress=False)
    assert a.episodes().equals(b.episodes())
    assert a.candidates().equals(b.candidates())


SETUP_FIRST_COMMIT = "e5c7ecace6d6d9e4da23910daeaae6e8c614065b"
"""The first commit of set-up 4: a run killed under its code must resume under any later commit
of the set-up (the campaign's runs span sessions and commits). Pin the next set-up's first commit
when ``config.SETUP_VERSION`` is raised."""


def _package_of(commit: str, into: Path) -> Path:
    """``evogait/`` as it was at ``commit``, extracted into ``into`` (put it on PYTHONPATH)."""
    archive = subprocess.run(
        ["git", "archive", commit, "evogait"], cwd=REPO_ROOT, capture_output=True, check=True
    ).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(into, filter="data")
    return into


def _has_commit(commit: str) -> bool:
    found = subprocess.run(
        ["git", "cat-file", "-e", f"{commit}^{{commit}}"], cwd=REPO_ROOT, capture_output=True
    )
    return found.returncode == 0


@pytest.mark.parametrize("killed_under", ["this commit", "the set-up's first commit"])
def test_a_killed_run_resumes_and_matches_an_uninterrupted_one(tmp_path, killed_under):
    """A run killed after a checkpoint, by this code or by the set-up's first commit, resumes
    under this code to what one uninterrupted run computes."""
    env = dict(os.environ)
    if killed_under != "this commit":
        if not _has_commit(SETUP_FIRST_COMMIT):
            pytest.skip(f"{SETUP_FIRST_COMMIT[:7]} is not in this clone's history (shallow?)")
        env["PYTHONPATH"] = str(_package_of(SETUP_FIRST_COMMIT, tmp_path / "code"))
    config = make_run_config(2, "flat", 1, "smoke")
    reference = train(config, root=tmp_path / "whole", progress=False)
    root = tmp_path / "killed"
    script = (
        "from evogait.learn.config import make_run_config; "
        "from evogait.learn.training import train; "
        f"train(make_run_config(2, 'flat', 1, 'smoke'), root={str(root)!r}, progress=False)"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", script],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
        cwd=tmp_path,
    )
    folder = RunFolder(root, config.run_id)
    while folder.latest_checkpoint() is None and proc.poll() is None:  # pytest-timeout guards
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not folder.complete and folder.latest_checkpoint() is not None
    killed_at = json.loads((folder.latest_checkpoint() / "state.json").read_text())["num_timesteps"]
    resumed = train(config, root=root, progress=False)
    assert resumed.complete
    assert resumed.episodes().equals(reference.episodes())
    assert resumed.candidates().equals(reference.candidates())
    assert resumed.summary()["replay_buffer_size"] == reference.summary()["replay_buffer_size"]
    weights = [
        torch.load(f.file(RunFolder.POLICY), weights_only=True) for f in (resumed, reference)
    ]
    assert all(torch.equal(weights[0][k], weights[1][k]) for k in weights[1])
    sessions = resumed.provenance()["sessions"]
    assert [s["from_step"] for s in sessions] == [0, killed_at]
    # the extracted package is no git checkout: its session names no commit, this one's does
    assert (sessions[0]["commit"] == sessions[1]["commit"]) == (killed_under == "this commit")
    assert {s["learner"] for s in sessions} == {"sac"}


def test_a_lock_lent_by_an_exited_process_says_who_still_holds_it(tmp_path):
    folder = RunFolder(tmp_path, make_run_config(0, "flat", 0, "smoke").run_id)
    exited = subprocess.Popen([sys.executable, "-c", "pass"])
    exited.wait()
    with folder.training_lock() as fd:  # as if an exited reproduce had lent it to its notebook
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps({"host": socket.gethostname(), "pid": exited.pid}).encode(), 0)
        with pytest.raises(RunLockedError, match=f"process {exited.pid} .* \\(which has exited; "):
            with folder.training_lock():
                pass


def test_a_run_being_trained_is_refused_and_a_killed_holders_lock_is_free(tmp_path):
    config = make_run_config(0, "flat", 0, "smoke")
    folder = RunFolder(tmp_path, config.run_id)
    with folder.training_lock():
        assert folder.lock_holder()["pid"] == os.getpid()
        with pytest.raises(RunLockedError, match=f"being trained by process {os.getpid()}"):
            train(config, root=tmp_path, progress=False)
    assert folder.lock_holder() is None and not folder.complete
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time; from evogait.store import RunFolder\n"
            f"with RunFolder({str(tmp_path)!r}, {config.run_id!r}).training_lock():\n"
            "    print('locked', flush=True); time.sleep(600)",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    assert holder.stdout.readline().strip() == "locked"
    assert folder.lock_holder()["pid"] == holder.pid
    holder.kill()
    holder.wait()
    assert folder.lock_holder() is None, "the lock of a killed holder is free, not waited on"
    assert train(config, root=tmp_path, progress=False).complete


def test_a_complete_run_is_skipped(tmp_path):
    config = make_run_config(1, "flat", 0, "smoke")
    folder = train(config, root=tmp_path, progress=False)
    stamp = folder.file(RunFolder.SUMMARY).stat().st_mtime_ns
    train(config, root=tmp_path, progress=False)
    assert folder.file(RunFolder.SUMMARY).stat().st_mtime_ns == stamp
    runs = list_runs(tmp_path)
    assert list(runs["status"]) == ["complete"] and runs["run_id"][0] == config.run_id


def test_a_tampered_run_folder_is_refused_not_reused(tmp_path):
    config = make_run_config(1, "flat", 0, "smoke")
    folder = train(config, root=tmp_path, progress=False)
    cfg = json.loads(folder.file(RunFolder.CONFIG).read_text())
    cfg["seed"] = 99
    folder.file(RunFolder.CONFIG).write_text(json.dumps(cfg))
    with pytest.raises(CorruptRunError, match="does not match the requested run"):
        train(config, root=tmp_path, progress=False)
    folder.file(RunFolder.CONFIG).write_text("{not json")
    with pytest.raises(CorruptRunError, match="not valid JSON"):
        train(config, root=tmp_path, progress=False)
    assert folder.file(RunFolder.SUMMARY).exists()  # nothing was deleted
    assert "corrupt" in list_runs(tmp_path)["status"][0]


def test_a_truncated_checkpoint_table_is_reported(tmp_path):
    trainer = _trainer_before_first_update(tmp_path)
    config, folder = trainer.config, trainer.folder
    trainer._end_training_episode()
    trainer.update_reference(100)
    trainer.checkpoint()
    trainer.close()
    folder.file(RunFolder.CANDIDATES).write_text("update,step\n")
    with pytest.raises(CorruptRunError, match="candidates.csv has 0 rows"):
        train(config, root=tmp_path, progress=False)


@pytest.mark.parametrize(
    "args, message",
    [
        ((9, "flat", 0, "smoke"), r"unknown group 9; choose one of \[0, 1, 2, 3, 4, 5\]"),
        ((2, "mars", 0, "smoke"), "unknown terrain 'mars'"),
        ((2, "flat", 0, "huge"), r"unknown profile 'huge'; choose one of \['paper', 'quick'"),
    ],
)
def test_bad_names_are_clear_errors(args, message):
    with pytest.raises(ValueError, match=message):
        make_run_config(*args)


def test_run_id_depends_on_the_resolved_config():
    a = make_run_config(2, "flat", 0, "smoke")
    assert a.run_id.startswith("g2-flat-sac-s0-smoke-")
    assert a.run_id == make_run_config(2, "flat", 0, "smoke").run_id
    assert a.run_id != make_run_config(2, "flat", 0, "smoke", desired_speed_m_s=1.5).run_id
    assert np.all([c.isalnum() or c in "-_." for c in a.run_id])


def test_common_random_numbers_give_identical_fitness(tmp_path):
    """``paired``: the same start seed gives the same fitness, another seed another start."""
    trainer = _trainer_before_first_update(tmp_path)
    v = trainer.reference.parameter_vector
    policy = trainer.updater.fitness_policy(trainer.model)
    first, again, other = trainer.fitness.evaluate(trainer.model, [(v, 7), (v, 7), (v, 8)], policy)
    assert (first.fitness, first.steps) == (again.fitness, again.steps)
    np.testing.assert_array_equal(first.observations, again.observations)
    assert other.fitness != first.fitness
    trainer.close()


def test_fitness_on_two_workers_equals_fitness_in_process(tmp_path):
    """Parallel fitness episodes change nothing: every candidate's fitness, the replay buffer's
    transitions (through the weights SAC learns from them) and the accepted references."""
    config = make_run_config(2, "flat", 0, "smoke")
    serial = train(config, root=tmp_path / "serial", progress=False)
    parallel = train(config, root=tmp_path / "parallel", progress=False, fitness_workers=2)
    pd.testing.assert_frame_equal(serial.candidates(), parallel.candidates())
    assert serial.references() == parallel.references()
    a, b = (torch.load(f.file(RunFolder.POLICY), weights_only=True) for f in (serial, parallel))
    for name in a:
        torch.testing.assert_close(a[name], b[name], rtol=0, atol=0)


def test_the_paper_rule_refuses_parallel_fitness(tmp_path):
    config = make_run_config(2, "flat", 0, "smoke", selection="paper")
    with pytest.raises(ValueError, match="need the 'paired' selection rule"):
        train(config, root=tmp_path, progress=False, fitness_workers=2)
    assert list_runs(tmp_path).empty, "refused before any folder is made"


def test_paired_updates_log_their_decision_and_margin(tmp_path):
    config = make_run_config(2, "flat", 0, "smoke")
    folder = train(config, root=tmp_path, progress=False)
    candidates = folder.candidates()
    for record in folder.references():
        assert record["selection"] == "paired"
        gains = np.array(record["gains"])
        assert len(gains) == config.update.reevaluation_starts
        assert record["accepted"] == bool(np.all(gains > 0))
        assert record["margin"] == pytest.approx(gains.mean())
        rows = candidates[(candidates["update"] == record["update"])]
        # the baseline and every searched candidate of an update share one start state
        shared = rows[rows["phase"] != "reevaluation"]["start_seed"]
        assert shared.nunique() == 1
        fresh = rows[rows["phase"] == "reevaluation"]["start_seed"]
        assert fresh.nunique() == config.update.reevaluation_starts
        assert not set(fresh) & set(shared)


def test_the_paper_rule_accepts_the_best_that_beats_one_baseline(tmp_path):
    config = make_run_config(2, "flat", 0, "smoke", selection="paper")
    folder = train(config, root=tmp_path, progress=False)
    candidates = folder.candidates()
    assert set(candidates["phase"]) == {"baseline", "search"}
    assert (candidates["start_seed"] == -1).all()
    for record in folder.references():
        assert record["accepted"] == (record["best_fitness"] > record["baseline_fitness"])
        assert record["margin"] == pytest.approx(
            record["best_fitness"] - record["baseline_fitness"]
        )


def test_a_failed_run_is_marked_failed_with_its_error_and_resumes(tmp_path, monkeypatch):
    config = make_run_config(1, "flat", 0, "smoke")

    def crash(self):
        raise RuntimeError("simulated crash")

    monkeypatch.setattr(Trainer, "run", crash)
    with pytest.raises(RuntimeError, match="simulated crash"):
        train(config, root=tmp_path, progress=False)
    status = list_runs(tmp_path)["status"][0]
    assert status.startswith("failed") and "RuntimeError: simulated crash" in status
    monkeypatch.undo()
    train(config, root=tmp_path, progress=False)
    runs = list_runs(tmp_path)
    assert list(runs["status"]) == ["complete"]
    assert list(runs["V_d"]) == [0.5] and list(runs["pushes"]) == [False]
