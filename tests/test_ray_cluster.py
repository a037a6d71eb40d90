"""``make reproduce`` on a Ray cluster: two nodes on this machine (Ray's cluster utilities), two
smoke runs through ``RAY_ADDRESS``, one on each node."""

import os
import re
import subprocess
import sys

from ray.cluster_utils import Cluster

from evogait.learn.config import make_run_config
from evogait.store import RunFolder

NODE = {"num_cpus": 1, "object_store_memory": 100 * 1024**2}


def test_two_smoke_runs_train_on_the_two_nodes_of_a_ray_cluster(tmp_path):
    cluster = Cluster(initialize_head=True, head_node_args=NODE)
    try:
        cluster.add_node(**NODE)
        cluster.wait_for_nodes()
        ids = [make_run_config(g, "flat", 0, "smoke").run_id for g in (0, 1)]
        command = [sys.executable, "-m", "evogait", "reproduce", "--profile", "smoke"]
        command += ["--results", str(tmp_path), "--no-analysis", "--only", *ids]
        done = subprocess.run(
            command,
            env={**os.environ, "RAY_ADDRESS": cluster.address},
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert done.returncode == 0, done.stdout + done.stderr
        nodes = set(re.findall(r"done \(node ([0-9a-f]{8})\)", done.stdout))
        assert len(nodes) == 2, f"each node trains one run:\n{done.stdout}"
        for run_id in ids:
            assert RunFolder(tmp_path, run_id).complete
    finally:
        cluster.shutdown()
