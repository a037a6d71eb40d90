"""The set-up's fingerprint: a fixed tiny training (group 2, flat, smoke, seed 0) pinned by a
hash of everything it produces (episodes, candidates, references, final weights). A code change
that alters it alters what every run computes: it must raise ``config.SETUP_VERSION``
(which enters every run id, so runs of two set-ups never share an id or a table) and pin the new
fingerprint in ``tests/data/setup_fingerprint.json``.

Floating-point kernels differ between processor families (AVX-512 against AVX2), so the training
runs in a subprocess on generic kernels, and the fingerprint is pinned per processor kind."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from evogait.learn.config import SETUP_VERSION

PINNED = Path(__file__).parent / "data" / "setup_fingerprint.json"
GENERIC_KERNELS = {
    "ATEN_CPU_CAPABILITY": "default",
    "MKL_CBWR": "COMPATIBLE",
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
}
"""torch's scalar kernels and MKL's reproducible code path, on one thread."""

_TRAIN_AND_HASH = """
import hashlib, sys, torch
from evogait.learn.config import make_run_config
from evogait.learn.training import train
folder = train(make_run_config(2, "flat", 0, "smoke"), root=sys.argv[1], progress=False)
digest = hashlib.sha256()
for name in ("episodes.csv", "candidates.csv", "references.json", "reference.json"):
    digest.update(folder.file(name).read_bytes())
weights = torch.load(folder.file("policy.pt"), weights_only=True)
for key in sorted(weights):
    digest.update(key.encode() + weights[key].numpy().tobytes())
print(digest.hexdigest())
"""


def processor_kind() -> str:
    """``avx512`` or ``avx2``: the vector width that picks numpy's and MKL's kernels."""
    flags = Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else ""
    return "avx512" if " avx512f" in flags else "avx2"


def setup_fingerprint(root: Path) -> str:
    env = {**os.environ, **GENERIC_KERNELS}
    done = subprocess.run(
        [sys.executable, "-c", _TRAIN_AND_HASH, str(root)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return done.stdout.strip().splitlines()[-1]


def test_the_set_up_computes_what_its_version_pins(tmp_path):
    pinned = json.loads(PINNED.read_text())
    fingerprint = setup_fingerprint(tmp_path)
    kind = processor_kind()
    assert pinned["setup"] == SETUP_VERSION, (
        f"SETUP_VERSION is {SETUP_VERSION} but {PINNED.name} pins set-up {pinned['setup']}: "
        f"pin this set-up's fingerprint ({kind}: {fingerprint})"
    )
    if kind not in pinned["fingerprints"]:
        pytest.skip(f"no fingerprint pinned for {kind} processors yet; pin {fingerprint}")
    assert fingerprint == pinned["fingerprints"][kind], (
        "the tiny training computes something else than set-up "
        f"{SETUP_VERSION} did: raise config.SETUP_VERSION and pin {kind}: {fingerprint} "
        "(or undo the change)"
    )
    assert setup_fingerprint(tmp_path / "again") == fingerprint  # and it is repeatable
