"""`make bench`: speed ratios measured side by side in one run (these machines are noisy).

Environment: control steps/s of ``QuadrupedEnv`` against a bare PyBullet loop that steps the
same robot with the same substeps and the same PD law, and reads nothing else. The two are timed
in alternation, several rounds each, and the median of each is compared.
"""

from __future__ import annotations

import statistics
import time

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from evogait.env import EnvConfig, QuadrupedEnv
from evogait.robot import get_robot

STEPS_PER_ROUND = 300
ROUNDS = 5


def bare_loop_steps_per_s(config: EnvConfig, steps: int) -> float:
    """The same robot, substeps and PD law in plain PyBullet calls."""
    spec = get_robot(config.robot)
    c = BulletClient(connection_mode=pybullet.DIRECT)
    c.setGravity(0, 0, -9.81)
    c.setPhysicsEngineParameter(fixedTimeStep=config.substep_s)
    c.createMultiBody(0, c.createCollisionShape(c.GEOM_PLANE))
    body = c.loadURDF(str(spec.urdf_path()), [0, 0, 0.27], flags=c.URDF_USE_INERTIA_FROM_FILE)
    names = {c.getJointInfo(body, i)[1].decode(): i for i in range(c.getNumJoints(body))}
    ids = [names[n] for n in spec.joint_names]
    target = spec.standing_pose_rad
    for j, q in zip(ids, target, strict=True):
        c.resetJointState(body, j, q)
    c.setJointMotorControlArray(body, ids, c.VELOCITY_CONTROL, forces=[0.0] * 12)
    kp, kd, limit = spec.kp_per_joint, spec.kd_per_joint, spec.torque_limit_nm
    start = time.perf_counter()
    for _ in range(steps):
        for _ in range(config.substeps):
            states = c.getJointStates(body, ids)
            q = np.fromiter((s[0] for s in states), float, 12)
            dq = np.fromiter((s[1] for s in states), float, 12)
            tau = np.clip(kp * (target - q) - kd * dq, -limit, limit)
            c.setJointMotorControlArray(body, ids, c.TORQUE_CONTROL, forces=tau)
            c.stepSimulation()
    elapsed = time.perf_counter() - start
    c.disconnect()
    return steps / elapsed


def env_steps_per_s(config: EnvConfig, steps: int) -> float:
    env = QuadrupedEnv(config)
    env.reset(seed=0)
    action = np.zeros(12)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    elapsed = time.perf_counter() - start
    env.close()
    return steps / elapsed


def bench_environment() -> None:
    config = EnvConfig(episode_steps=10**9)
    env_rates, bare_rates = [], []
    for _ in range(ROUNDS):
        bare_rates.append(bare_loop_steps_per_s(config, STEPS_PER_ROUND))
        env_rates.append(env_steps_per_s(config, STEPS_PER_ROUND))
    env_rate, bare_rate = statistics.median(env_rates), statistics.median(bare_rates)
    print(f"environment: {config.substeps} substeps of {config.substep_s * 1e3:.0f} ms per step")
    print(f"  bare PyBullet + PD loop : {bare_rate:8.0f} control steps/s")
    print(f"  QuadrupedEnv.step       : {env_rate:8.0f} control steps/s")
    print(f"  ratio env / bare        : {env_rate / bare_rate:8.2f}  (target >= 0.6)")


if __name__ == "__main__":
    bench_environment()
