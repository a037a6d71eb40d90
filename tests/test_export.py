"""``python -m evogait export``: a stored run as a controller that runs without torch or PyBullet
(``learn.controller.Controller``), equal to the library's own policy and reference."""

import json
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
import torch
from stable_baselines3.common.vec_env import DummyVecEnv

from evogait.__main__ import main
from evogait.learn.controller import MANIFEST, Controller, ControllerError
from evogait.learn.model import make_model
from evogait.sim.env import QuadrupedEnv
from evogait.store import REPO_ROOT, RunFolder
from evogait.study.evaluation import actor_state, load_policy, stored_config
from evogait.study.export import export_controller

COMMITTED = sorted(p.parent.name for p in (REPO_ROOT / "results" / "runs").glob("*/summary.json"))


@pytest.fixture(scope="module")
def exported(smoke_store, tmp_path_factory):
    root, config = smoke_store
    return export_controller(config, tmp_path_factory.mktemp("export") / "controller", root)


def test_the_controller_computes_the_librarys_joint_targets(smoke_store, exported):
    """200 steps of the run's policy and reference in the simulator, recorded; the exported
    controller, given the same observations, gives the same joint targets within 1e-5 rad."""
    root, config = smoke_store
    model, reference = load_policy(config, root)
    env = QuadrupedEnv(replace(config.env, episode_steps=200), reference)
    observations, targets = [], []
    obs, _ = env.reset(seed=3)
    for _ in range(200):
        action, _ = model.predict(obs, deterministic=True)
        observations.append(obs)
        obs, _, terminated, truncated, info = env.step(action)
        targets.append(info["joint_targets_rad"])
        if terminated or truncated:
            break
    env.close()
    controller = Controller(exported)
    ours = np.array([controller.step(o) for o in observations])
    np.testing.assert_allclose(ours, np.array(targets), atol=1e-5, rtol=0)
    assert len(ours) == 200, f"the smoke policy fell after {len(ours)} steps"


def test_the_observation_is_built_from_raw_blocks_as_the_environment_does(exported):
    controller = Controller(exported)
    blocks = {name: np.full(size, 2.0) for name, size, _ in controller.layout}
    blocks["joint_velocities"] = np.full(12, 400.0)  # × 0.05 = 20, clipped to 10
    observation = controller.observation(blocks)
    assert observation.shape == (controller.observation_dim,) and observation.dtype == np.float32
    np.testing.assert_allclose(observation[:3], 2.0)
    np.testing.assert_allclose(observation[3:15], 10.0)
    np.testing.assert_allclose(observation[18:21], 0.5)  # rates × 0.25
    with pytest.raises(ValueError, match="'foot_contacts' needs 4 values"):
        controller.observation({**blocks, "foot_contacts": np.zeros(3)})


def test_the_exported_folder_runs_in_a_process_without_torch_or_pybullet(exported):
    script = (
        "import sys, numpy as np\n"
        "from evogait.learn.controller import Controller\n"
        f"c = Controller({str(exported)!r})\n"
        "t = c.step(np.zeros(c.observation_dim, dtype=np.float32))\n"
        "assert t.shape == (12,)\n"
        "print(sorted(m for m in ('torch', 'pybullet', 'stable_baselines3') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def _copy(exported, tmp_path):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(exported, copy)
    return copy


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (lambda f: (f / MANIFEST).unlink(), "does not exist: not an exported controller"),
        (lambda f: (f / MANIFEST).write_text("{not json"), "is not readable JSON"),
        (lambda f: _edit(f, format="other/9"), "format 'other/9', this code runs"),
        (lambda f: _edit(f, drop="pd"), r"lacks \['pd'\]"),
        (lambda f: (f / "actor.onnx").write_bytes(b"\0" * 16), "does not match the SHA-256"),
        (lambda f: (f / "actor.onnx").unlink(), "names the actor 'actor.onnx', which is not in"),
        (lambda f: _edit(f, rbfn_bias=[1.0, 1.0]), "RBFN bias that this code fits differ"),
        (lambda f: _edit(f, parameters=[0.0]), "the reference's state is malformed"),
    ],
)
def test_a_corrupt_or_mismatched_folder_is_a_clear_error(exported, tmp_path, damage, message):
    folder = _copy(exported, tmp_path)
    damage(folder)
    with pytest.raises(ControllerError, match=message):
        Controller(folder)


def _edit(folder, format=None, drop=None, rbfn_bias=None, parameters=None):
    path = folder / MANIFEST
    manifest = json.loads(path.read_text())
    if format is not None:
        manifest["format"] = format
    if drop is not None:
        del manifest[drop]
    if rbfn_bias is not None:
        manifest["reference"]["rbfn"]["bias"] = rbfn_bias
    if parameters is not None:
        manifest["reference"]["parameters"] = parameters
    path.write_text(json.dumps(manifest))


@pytest.mark.parametrize("run_id", COMMITTED)
def test_every_committed_run_exports_and_acts_as_its_torch_actor(run_id, tmp_path):
    config = stored_config(run_id)
    folder = export_controller(config, tmp_path / run_id)
    controller = Controller(folder)
    assert controller.manifest["run_id"] == run_id
    env = QuadrupedEnv(config.env)
    model = make_model(config, DummyVecEnv([lambda: env]), buffer_size=1)
    weights = torch.load(RunFolder(None, run_id).file(RunFolder.POLICY), weights_only=True)
    model.actor.load_state_dict(actor_state(weights))
    observations = np.random.default_rng(0).uniform(-2, 2, (32, config.env.observation_dim))
    expected = model.predict(observations.astype(np.float32), deterministic=True)[0]
    ours = np.array([controller.action(o) for o in observations])
    np.testing.assert_allclose(ours, expected, atol=1e-5, rtol=0)
    env.close()


def test_the_export_command_names_an_unknown_run_and_the_known_ones(tmp_path, capsys):
    assert main(["export", "g9-nowhere", "--results", str(tmp_path)]) == 2
    assert "no run 'g9-nowhere'" in capsys.readouterr().err
