"""§4.7's parallel agents (``evogait.learn.parallel``) under the smoke profile: one agent is the
single-process run, two share the run's steps and stay one network, a killed run resumes."""

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest
import torch

from evogait.learn.config import make_run_config
from evogait.learn.parallel import train_agents
from evogait.learn.training import train
from evogait.store import CorruptRunError, RunFolder, RunLockedError, list_runs


def _same_run(a: RunFolder, b: RunFolder) -> None:
    assert a.episodes().equals(b.episodes())
    assert a.candidates().equals(b.candidates())
    pa, pb = (torch.load(f.file(RunFolder.POLICY), weights_only=True) for f in (a, b))
    assert pa.keys() == pb.keys() and all(torch.equal(pa[k], pb[k]) for k in pa)


def test_one_agent_on_ray_computes_the_single_process_run(tmp_path):
    config = make_run_config(2, "flat", 0, "smoke")
    alone = train(config, root=tmp_path / "alone", progress=False)
    folder = RunFolder(tmp_path / "team", config.run_id)
    folder.create(config.to_dict(), config.profile, config.seed)
    train_agents(config, folder, progress=False, fitness_workers=1)
    _same_run(folder, alone)


def test_two_agents_share_the_runs_steps_and_updates_but_not_their_experience(tmp_path):
    config = make_run_config(2, "flat", 0, "smoke", agents=2)
    assert (
        "-a2-" in config.run_id and "agents" not in make_run_config(2, "flat", 0, "smoke").to_dict()
    )
    folder = train(config, root=tmp_path, progress=False)
    summary = folder.summary()
    assert summary["training_steps"] == 300
    episodes = folder.episodes()
    assert set(episodes["agent"]) == {0, 1}
    # each agent its own random stream: the learner must not reseed agent 1 with the run's seed
    first, second = (episodes.loc[episodes["agent"] == a, "return"].to_numpy() for a in (0, 1))
    n = min(len(first), len(second))
    assert n > 0 and not np.allclose(first[:n], second[:n])
    assert list(episodes["episode"]) == list(range(len(episodes)))
    assert episodes["end_step"].is_monotonic_increasing and (episodes["end_step"] % 2 == 0).all()
    assert [r["step"] for r in folder.references()] == [100, 200]
    assert summary["replay_buffer_size"] == 300 + summary["ec_transitions"]
    assert folder.provenance()["sessions"][-1]["agents"] == 2
    assert list(list_runs(tmp_path)["agents"]) == [2]


def test_agents_sharing_the_fitness_episodes_compute_what_the_lead_alone_does(tmp_path):
    config = make_run_config(2, "flat", 0, "smoke", agents=2)
    assert config.update is not None and config.update.selection == "paired"
    runs = []
    for share in (True, False):
        folder = RunFolder(tmp_path / f"share-{share}", config.run_id)
        folder.create(config.to_dict(), config.profile, config.seed)
        train_agents(config, folder, progress=False, fitness_workers=1, share_fitness=share)
        assert folder.provenance()["sessions"][-1]["shared_fitness"] is share
        runs.append(folder)
    _same_run(*runs)
    assert runs[0].summary()["replay_buffer_size"] == runs[1].summary()["replay_buffer_size"]


AGENT_AVERAGING = """
import sys, torch
from evogait.learn.parallel import GlooTeam
address, rank, node, name, out = sys.argv[1], int(sys.argv[2]), *sys.argv[3:]
team = GlooTeam(address, rank, 2, node, name)
groups = [[torch.nn.Parameter(torch.zeros(3, 4)), torch.nn.Parameter(torch.zeros(4))],
          [torch.nn.Parameter(torch.zeros(5))]]
means = []
for step in range(3):
    for parameters in groups:
        team.gradients.expose(parameters)
        for i, p in enumerate(parameters):
            p.grad.copy_(torch.full_like(p, (rank + 1) * 10**step + i))  # written in place
        team.gradients.average(parameters)
        means.append([p.grad.clone() for p in parameters])
torch.save({"means": means, "kind": type(team.gradients).__name__}, out)
team.close()
"""


@pytest.mark.parametrize(
    "nodes, kind", [(("a", "a"), "SharedGradients"), (("a", "b"), "AllReducedGradients")]
)
def test_agents_step_on_the_mean_of_the_gradients_they_write(tmp_path, nodes, kind):
    """Agents on one machine average through shared memory, across machines by all-reduce;
    either way each step's gradients become the mean (3 steps of 2 optimizers each)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        address = f"127.0.0.1:{s.getsockname()[1]}"
    script = tmp_path / "agent.py"
    script.write_text(AGENT_AVERAGING)
    outs = [tmp_path / f"agent-{rank}.pt" for rank in range(2)]
    name = f"test-{os.getpid()}-{kind}"
    agents = [
        subprocess.Popen(
            [sys.executable, str(script), address, str(rank), nodes[rank], name, str(out)]
        )
        for rank, out in enumerate(outs)
    ]
    assert [agent.wait(timeout=120) for agent in agents] == [0, 0]
    results = [torch.load(out) for out in outs]
    assert [r["kind"] for r in results] == [kind, kind]
    for k, means in enumerate(results[0]["means"]):
        step = k // 2
        for i, mean in enumerate(means):
            assert torch.equal(mean, torch.full_like(mean, 1.5 * 10**step + i))
            assert torch.equal(mean, results[1]["means"][k][i])


def test_uneven_agents_are_refused_with_the_valid_counts():
    with pytest.raises(ValueError, match=r"learning_starts not a multiple of 4.*\[1, 2, 5"):
        make_run_config(2, "flat", 0, "smoke", agents=4)
    with pytest.raises(ValueError, match="td3 has none"):
        make_run_config(2, "flat", 0, "smoke", algorithm="td3", agents=2)


def test_a_killed_parallel_run_resumes_and_matches_an_uninterrupted_one(tmp_path):
    config = make_run_config(2, "flat", 3, "smoke", agents=2)
    whole = train(config, root=tmp_path / "whole", progress=False)
    root = tmp_path / "killed"
    command = [sys.executable, "-m", "evogait", "train", "--group", "2", "--seed", "3"]
    proc = subprocess.Popen(
        [*command, "--agents", "2", "--results", str(root)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # its Ray goes down with it
    )
    folder = RunFolder(root, config.run_id)
    while folder.latest_checkpoint() is None and proc.poll() is None:  # pytest-timeout guards
        time.sleep(0.05)
    lead = folder.lock_holder()  # the lead agent holds the run's lock while it trains
    assert lead is not None
    os.kill(lead["pid"], signal.SIGKILL)  # a worker killed mid-run ...
    os.killpg(proc.pid, signal.SIGKILL)  # ... and its driver with its Ray
    proc.wait()
    while True:  # the other agent, orphaned, ends when it sees its Ray gone
        try:
            with folder.training_lock():
                break
        except RunLockedError:
            time.sleep(0.1)
    checkpoint = folder.latest_checkpoint()
    assert not folder.complete and checkpoint is not None
    killed_at = json.loads((checkpoint / "agent-1" / "agent.json").read_text())["num_timesteps"]

    damaged = RunFolder(tmp_path / "damaged", config.run_id)
    shutil.copytree(folder.path, damaged.path)
    shutil.rmtree(damaged.latest_checkpoint() / "agent-1")
    with pytest.raises(CorruptRunError, match="agent-1"):
        train(config, root=damaged.path.parent.parent, progress=False)

    resumed = train(config, root=root, progress=False)
    _same_run(resumed, whole)
    sessions = resumed.provenance()["sessions"]
    assert [s["from_step"] for s in sessions] == [0, 2 * killed_at]
