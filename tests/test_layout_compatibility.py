"""Runs made before the package was cut into layers stay the study's: their ids are unchanged, and
a run checkpointed by that code resumes under this one to what an uninterrupted run computes.

``data/old_layout_run/`` is a smoke run of group 2 on flat ground, seed 1, killed after its
first checkpoint (step 100) by the flat package of commit a90c616, whose MKL kept its own
kernels; both trainings here run with those kernels (``evogait.cpu``), in a process of their
own, so that what is compared is the code alone.
"""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import torch

from evogait import cpu
from evogait.learn.config import make_run_config
from evogait.store import REPO_ROOT, RunFolder, read_json

OLD_LAYOUT_RUN = Path(__file__).parent / "data" / "old_layout_run"


def _train_with_mkls_own_kernels(root: Path) -> RunFolder:
    code = (
        "import sys; from evogait.learn.config import make_run_config; "
        "from evogait.learn.training import train; "
        "train(make_run_config(2, 'flat', 1, 'smoke'), root=sys.argv[1], progress=False)"
    )
    env = {**os.environ, cpu.KEEP_ENV_VAR: "keep", "OMP_NUM_THREADS": "1"}
    subprocess.run([sys.executable, "-c", code, str(root)], env=env, check=True)
    return RunFolder(root, make_run_config(2, "flat", 1, "smoke").run_id)


def test_committed_runs_keep_their_ids():
    """The run ids of committed runs are the hashes of their configurations, as they were."""
    config = make_run_config(2, "flat", 0, "quick")
    assert config.run_id == "g2-flat-sac-s0-quick-d2412f5a"
    assert (REPO_ROOT / "results" / "runs" / config.run_id / "config.json").exists()
    assert make_run_config(2, "flat", 1, "smoke").run_id == "g2-flat-sac-s1-smoke-de5263b2"


def test_a_checkpoint_of_the_flat_layout_resumes_to_the_uninterrupted_run(tmp_path):
    config = make_run_config(2, "flat", 1, "smoke")
    (old,) = OLD_LAYOUT_RUN.iterdir()
    assert old.name == config.run_id
    root = tmp_path / "resumed"
    shutil.copytree(old, root / "runs" / old.name)
    resumed = _train_with_mkls_own_kernels(root)
    whole = _train_with_mkls_own_kernels(tmp_path / "whole")
    assert resumed.complete
    assert resumed.episodes().equals(whole.episodes())
    assert resumed.candidates().equals(whole.candidates())
    assert read_json(resumed.file(RunFolder.REFERENCES)) == read_json(
        whole.file(RunFolder.REFERENCES)
    )
    weights = [torch.load(f.file(RunFolder.POLICY), weights_only=True) for f in (resumed, whole)]
    assert weights[0].keys() == weights[1].keys()
    assert all(torch.equal(weights[0][k], weights[1][k]) for k in weights[0])
    sessions = resumed.provenance()["sessions"]
    assert [(s["from_step"], s["learner"]) for s in sessions] == [
        (0, "evogait.sac.FastSAC"),  # the flat layout named the class
        (100, "sac"),
    ]
