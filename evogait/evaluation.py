"""§4.6: deterministic rollouts of a stored run (its final policy and reference) and the walking
measures computed from them."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.vec_env import DummyVecEnv

from .env import EnvConfig, QuadrupedEnv
from .experiments import RunConfig
from .store import CorruptRunError, RunFolder, read_json
from .training import base_reference, make_model


def load_policy(config: RunConfig, root=None):
    """The final policy and reference of a complete run; a missing or incomplete run is an
    error that says so."""
    folder = RunFolder(root, config.run_id)
    if not folder.exists:
        raise CorruptRunError(f"no run {config.run_id} in {folder.path.parent}")
    folder.check_config(config.to_dict())
    if not folder.complete:
        raise CorruptRunError(f"run {config.run_id} is not complete; train it first")
    light = replace(config, schedule=replace(config.schedule, buffer_size=1))
    env = QuadrupedEnv(config.env, base_reference(config.env))
    model = make_model(light, DummyVecEnv([lambda: env]))
    try:
        weights = torch.load(folder.file(RunFolder.POLICY), weights_only=True)
    except (OSError, RuntimeError) as e:
        raise CorruptRunError(f"{folder.file(RunFolder.POLICY)} is unreadable ({e})") from None
    model.policy.load_state_dict(weights)
    params = np.array(read_json(folder.file("reference.json"))["parameters"])
    env.close()
    return model, base_reference(config.env).with_parameters(params)


def rollout(
    model, reference, env_config: EnvConfig, steps: int, seed: int = 0
) -> dict[str, np.ndarray]:
    """One deterministic episode of ``steps`` control steps (or until it ends), per-step traces."""
    env = QuadrupedEnv(replace(env_config, episode_steps=steps), reference)
    obs, info = env.reset(seed=seed)
    keys = (
        "time_s",
        "base_position_m",
        "base_velocity_m_s",
        "roll_pitch_yaw_rad",
        "joint_positions_rad",
        "joint_velocities_rad_s",
        "joint_targets_rad",
        "torques_nm",
        "power_w",
        "foot_positions_m",
        "contacts",
        "push_force_n",
    )
    trace: dict[str, list] = {k: [] for k in keys}
    start = info["base_position_m"].copy()
    reason = None
    for _ in range(steps):
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        for k in keys:
            trace[k].append(info[k])
        if terminated or truncated:
            reason = info["termination_reason"]
            break
    env.close()
    out = {k: np.asarray(v) for k, v in trace.items()}
    out["start_position_m"] = start
    out["termination_reason"] = np.array(reason or "")
    return out


def average_forward_speed(trace: dict[str, np.ndarray]) -> float:
    """Distance travelled along +x divided by the time taken [m/s]."""
    distance = trace["base_position_m"][-1, 0] - trace["start_position_m"][0]
    return float(distance / trace["time_s"][-1])


EVALUATION_JOINT_NOISE_RAD = 0.05
"""Start-pose noise that makes the deterministic evaluation episodes differ from one another."""


def walking_test(
    config: RunConfig, root=None, episodes: int = 10, duration_s: float = 20.0
) -> dict[str, Any]:
    """The criterion for "it walks": deterministic policy episodes of ``duration_s`` at the
    run's desired speed, each from a differently perturbed standing pose; falls and speed."""
    model, reference = load_policy(config, root)
    steps = round(duration_s / config.env.control_period_s)
    env_config = replace(config.env, initial_joint_noise_rad=EVALUATION_JOINT_NOISE_RAD)
    speeds, falls = [], 0
    for seed in range(episodes):
        trace = rollout(model, reference, env_config, steps, seed=seed)
        falls += str(trace["termination_reason"]) not in ("timeout", "")
        speeds.append(average_forward_speed(trace))
    return {
        "run_id": config.run_id,
        "episodes": episodes,
        "duration_s": duration_s,
        "desired_speed_m_s": config.env.desired_speed_m_s,
        "falls": int(falls),
        "mean_speed_m_s": float(np.mean(speeds)),
        "speeds_m_s": [round(s, 3) for s in speeds],
    }
