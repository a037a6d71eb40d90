"""``python -m evogait export RUN_ID``: a stored run as a controller that runs without the training
stack (``learn.controller.Controller``): the actor as ONNX, built from its weights, and
``controller.json`` with everything else a robot needs to drive it (the reference generator's
state, the observation's layout and scaling, the action's scale, joint limits, PD gains, the
control period) and the run it came from.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import onnx
import torch
from onnx import TensorProto, helper, numpy_helper

from evogait.learn.config import RunConfig
from evogait.learn.controller import FORMAT, MANIFEST, file_sha256
from evogait.sim.env import OBSERVATION_CLIP, OBSERVATION_LAYOUT, QuadrupedEnv
from evogait.sim.robot import get_robot
from evogait.store import CorruptRunError, RunFolder, write_json
from evogait.study.evaluation import actor_state, load_reference

ACTOR_FILE = "actor.onnx"
OBSERVATION_UNITS = {
    "base_linear_velocity": "m/s, base frame",
    "joint_velocities": "rad/s, joint order",
    "roll_pitch_yaw": "rad",
    "roll_pitch_yaw_rates": "rad/s, base frame",
    "foot_contacts": "1 down, 0 up, leg order FR FL RR RL",
    "foot_contact_forces": "N in the base frame divided by the robot's weight m·g",
    "foot_positions": "m, base frame",
}
"""The units of each block of ``env.OBSERVATION_LAYOUT`` before its scale."""
ONNX_OPSET = 17
ONNX_ACTIVATIONS = {"tanh": "Tanh", "relu": "Relu"}


def actor_layers(weights: dict[str, torch.Tensor]) -> list[tuple[np.ndarray, np.ndarray]]:
    """The deterministic actor's linear layers in order, (weight, bias): SAC's ``latent_pi``
    then ``mu`` (its ``log_std`` head left out), or TD3's and DDPG's ``mu`` network."""
    names = [k.removesuffix(".weight") for k in weights if k.endswith(".weight")]
    layers = [n for n in names if n.startswith(("latent_pi.", "mu"))]
    if not layers:
        raise CorruptRunError(f"no actor layers among the policy's weights {sorted(weights)}")
    return [
        (weights[f"{n}.weight"].double().numpy(), weights[f"{n}.bias"].double().numpy())
        for n in layers
    ]


def actor_onnx(layers: list[tuple[np.ndarray, np.ndarray]], activation: str) -> onnx.ModelProto:
    """The deterministic action tanh(mu(latent(observation))) as an ONNX graph: a Gemm per
    layer, ``activation`` between them, tanh at the end (float32, batch × observation in)."""
    nodes, initializers = [], []
    x = "observation"
    for i, (weight, bias) in enumerate(layers):
        w, b = f"layer{i}.weight", f"layer{i}.bias"
        initializers += [
            numpy_helper.from_array(weight.astype(np.float32), w),
            numpy_helper.from_array(bias.astype(np.float32), b),
        ]
        nodes.append(helper.make_node("Gemm", [x, w, b], [f"layer{i}"], transB=1))
        x = f"layer{i}"
        last = i == len(layers) - 1
        op = "Tanh" if last else ONNX_ACTIVATIONS[activation]
        out = "action" if last else f"hidden{i}"
        nodes.append(helper.make_node(op, [x], [out]))
        x = out
    graph = helper.make_graph(
        nodes,
        "evogait_actor",
        [
            helper.make_tensor_value_info(
                "observation", TensorProto.FLOAT, ["batch", layers[0][0].shape[1]]
            )
        ],
        [
            helper.make_tensor_value_info(
                "action", TensorProto.FLOAT, ["batch", layers[-1][0].shape[0]]
            )
        ],
        initializers,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", ONNX_OPSET)])
    onnx.checker.check_model(model)
    return model


def manifest(config: RunConfig, root=None) -> dict[str, Any]:
    """``controller.json`` of a complete run, the actor's entry left for ``export_controller``."""
    folder = RunFolder(root, config.run_id)
    reference = load_reference(config, root)
    robot = get_robot(config.env.robot)
    env = QuadrupedEnv(config.env, reference)
    try:
        env.reset(seed=0)
        lower, upper = env.joint_limits_rad
    finally:
        env.close()
    dim = config.env.observation_dim
    layout: list[tuple[str, int, float]] = []
    for block in OBSERVATION_LAYOUT:
        if sum(n for _, n, _ in layout) >= dim:
            break
        layout.append(block)
    return {
        "format": FORMAT,
        "run_id": config.run_id,
        "profile": config.profile,
        "seed": config.seed,
        "group": config.group,
        "terrain": config.terrain,
        "algorithm": config.algorithm,
        "policy_sha256": file_sha256(folder.file(RunFolder.POLICY)),
        "observation": {
            "dim": dim,
            "layout": [list(block) for block in layout],
            "units": {name: OBSERVATION_UNITS[name] for name, _, _ in layout},
            "clip": OBSERVATION_CLIP,
        },
        "action": {"scale_rad": config.env.action_scale_rad, "range": [-1.0, 1.0]},
        "joints": {
            "names": list(robot.joint_names),
            "lower_rad": lower.tolist(),
            "upper_rad": upper.tolist(),
        },
        "pd": {
            "kp": robot.kp_per_joint.tolist(),
            "kd": robot.kd_per_joint.tolist(),
            "torque_limit_nm": robot.torque_limit_nm,
        },
        "control_period_s": config.env.control_period_s,
        "reference": {
            "robot": config.env.robot,
            "config": config.reference.to_dict(),
            "parameters": reference.parameter_vector.tolist(),
            "cpg": {
                "period_s": reference.period_s,
                "alpha_per_s": config.reference.hopf_alpha_per_s,
            },
            "rbfn": {
                "centres": reference.network.centres.tolist(),
                "variance": reference.network.variance,
                "weights": reference.network.weights.tolist(),
                "bias": reference.network.bias.tolist(),
            },
        },
    }


def export_controller(config: RunConfig, out: str | Path, root=None) -> Path:
    """Write the run's controller into the folder ``out`` (replaced whole, atomically): the
    actor's ONNX file and ``controller.json``. Returns the folder."""
    out = Path(out)
    data = manifest(config, root)
    weights = torch.load(RunFolder(root, config.run_id).file(RunFolder.POLICY), weights_only=True)
    model = actor_onnx(actor_layers(actor_state(weights)), config.sac.activation)
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        onnx.save(model, staging / ACTOR_FILE)
        data["actor"] = {"file": ACTOR_FILE, "sha256": file_sha256(staging / ACTOR_FILE)}
        write_json(staging / MANIFEST, data)
        for path in staging.iterdir():
            path.chmod(0o644)
        staging.chmod(0o755)
        if out.exists():
            shutil.rmtree(out)
        staging.rename(out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return out
