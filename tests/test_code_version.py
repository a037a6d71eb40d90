"""``evogait.store.code_version``: every run's provenance names the commit and whether the code
differed from it; the results store's own files, which a notebook rewrites while it trains, are
not a change of the code."""

import subprocess
from pathlib import Path

import pytest

from evogait.store import REPO_RESULTS, code_version


def _git(repo: Path, *args: str) -> str:
    command = ["git", "-c", "user.name=test", "-c", "user.email=test@example.invalid", *args]
    return subprocess.run(command, cwd=repo, capture_output=True, text=True, check=True).stdout


@pytest.fixture
def checkout(tmp_path):
    (tmp_path / "evogait").mkdir()
    (tmp_path / "evogait" / "env.py").write_text("STEPS = 1\n")
    (tmp_path / REPO_RESULTS / "notebooks").mkdir(parents=True)
    (tmp_path / REPO_RESULTS / "notebooks" / "13.ipynb").write_text("{}\n")
    _git(tmp_path, "init", "--quiet")
    _git(tmp_path, "add", ".")
    _git(tmp_path, "commit", "--quiet", "-m", "first")
    return tmp_path


def test_a_clean_checkout_names_its_commit(checkout):
    version = code_version(checkout)
    assert version == {
        "commit": _git(checkout, "rev-parse", "HEAD").strip(),
        "uncommitted_changes": False,
    }


def test_a_rewritten_notebook_in_the_store_is_not_a_code_change(checkout):
    (checkout / REPO_RESULTS / "notebooks" / "13.ipynb").write_text('{"cells": []}\n')
    assert code_version(checkout)["uncommitted_changes"] is False


def test_an_edited_module_is_a_code_change(checkout):
    (checkout / "evogait" / "env.py").write_text("STEPS = 2\n")
    assert code_version(checkout)["uncommitted_changes"] is True


def test_outside_a_git_checkout_nothing_is_claimed(tmp_path):
    assert code_version(tmp_path / "nowhere") == {"commit": None, "uncommitted_changes": None}
