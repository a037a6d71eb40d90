"""The set-up's fingerprints: a fixed tiny training (group 2, flat, smoke, seed 0) pinned by a
hash of everything it produces (episodes, candidates, references, final weights), and the
terrains' contacts, which the flat training never meets: the robot set down across each of the
first three risers or slopes of two terrains and walked 6 s by φ0 and small random actions, and
what the terrain says of its height across its width, beyond the side edges included. A code
change that alters either alters what runs compute: it must raise ``config.SETUP_VERSION``
(which enters every run id, so runs of two set-ups never share an id or a table) and pin the new
fingerprints in ``tests/data/setup_fingerprint.json``.

Floating-point kernels differ between processors: numpy dispatches its loops to the widest
instruction set it finds (AVX2, AVX-512, Ice Lake's or Sapphire Rapids' AVX-512), MKL and torch
theirs. So the scripts run in a subprocess on one set of kernels every x86-64 processor with AVX2
has — numpy's AVX2 loops, torch's scalar kernels, MKL's reproducible path, one thread — and each
fingerprint has one pin. (Pinned per vector width, the AVX-512 pin of an AMX Xeon
failed on a Zen 5 EPYC; with numpy's AVX-512 loops turned off, the Zen 5 computes the pins a
Zen 3 did.)"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from evogait.cpu import cpu_flags
from evogait.learn.config import SETUP_VERSION

PINNED = Path(__file__).parent / "data" / "setup_fingerprint.json"
GENERIC_KERNELS = {
    "ATEN_CPU_CAPABILITY": "default",
    "MKL_CBWR": "COMPATIBLE",
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR",
}
"""torch's scalar kernels, MKL's reproducible code path and numpy's AVX2 loops, on one thread."""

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

_DROP_ON_TERRAINS_AND_HASH = """
import hashlib, numpy as np
from dataclasses import replace
from evogait.learn.config import make_run_config
from evogait.learn.model import base_reference
from evogait.sim.env import QuadrupedEnv
from evogait.sim.terrain import WIDTH_M
digest = hashlib.sha256()
for terrain in ("up_downstairs", "upslope_downstairs"):
    config = make_run_config(2, terrain, 0, "smoke")
    env = QuadrupedEnv(replace(config.env, episode_steps=400), base_reference(config))
    xs, ys = np.linspace(-1.0, 6.0, 71), np.linspace(-WIDTH_M, WIDTH_M, 41)
    digest.update(env.terrain.height_m(xs[:, None], ys[None, :]).tobytes())
    actions = np.random.default_rng(0).uniform(-0.2, 0.2, (300, 12))
    for crossing in env.terrain.features()[:3]:
        env.reset(seed=0)
        x = crossing.x_start_m - 0.05
        z = float(max(env.terrain.height_m([x - 0.3, x + 0.3]))) + 0.28
        env._client.resetBasePositionAndOrientation(env._body, [x, 0.0, z], [0, 0, 0, 1])
        for action in actions:
            _, reward, terminated, _, info = env.step(action)
            digest.update(np.append(info["base_position_m"], reward).tobytes())
            digest.update(str(info.get("termination_reason")).encode())
            if terminated:
                break
    env.close()
print(digest.hexdigest())
"""


def fingerprint_of(script: str, root: Path) -> str:
    """The hash that ``script`` prints, run in a subprocess on generic kernels in ``root``."""
    env = {**os.environ, **GENERIC_KERNELS}
    done = subprocess.run(
        [sys.executable, "-c", script, str(root)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return done.stdout.strip().splitlines()[-1]


@pytest.mark.parametrize(
    ("what", "script"), [("training", _TRAIN_AND_HASH), ("terrain", _DROP_ON_TERRAINS_AND_HASH)]
)
def test_the_set_up_computes_what_its_version_pins(what, script, tmp_path):
    if "avx2" not in cpu_flags():
        pytest.skip("the fingerprints are pinned on numpy's AVX2 loops; this processor has no AVX2")
    pinned = json.loads(PINNED.read_text())
    fingerprint = fingerprint_of(script, tmp_path)
    assert pinned["setup"] == SETUP_VERSION, (
        f"SETUP_VERSION is {SETUP_VERSION} but {PINNED.name} pins set-up {pinned['setup']}: "
        f"pin this set-up's {what} fingerprint ({fingerprint})"
    )
    assert fingerprint == pinned[what], (
        f"the {what} fingerprint is not set-up {SETUP_VERSION}'s: raise config.SETUP_VERSION "
        f"and pin {what}: {fingerprint} (or undo the change)"
    )
    assert fingerprint_of(script, tmp_path / "again") == fingerprint  # and it is repeatable
