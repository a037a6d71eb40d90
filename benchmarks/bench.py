"""`make bench`: speed ratios measured side by side in one run (these machines are noisy).

Environment: control steps/s of ``QuadrupedEnv`` against a bare PyBullet loop that steps the
same robot with the same substeps and the same PD law, and reads nothing else. The two are timed
in alternation, several rounds each, and the median of each is compared.

Training: training steps/s of a group-2 run (Algorithm 3 with one reference update, its
fitness episodes included in the time) against stable-baselines3 SAC alone with the same
hyperparameters on a null environment of the same dimensions.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from dataclasses import replace

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.vec_env import DummyVecEnv

from evogait.env import EnvConfig, QuadrupedEnv, connect_direct
from evogait.experiments import PROFILES, make_run_config
from evogait.robot import get_robot
from evogait.store import RunFolder
from evogait.training import Trainer, make_model

STEPS_PER_ROUND = 300
ROUNDS = 5


def bare_loop_steps_per_s(config: EnvConfig, steps: int) -> float:
    """The same robot, substeps and PD law in plain PyBullet calls."""
    spec = get_robot(config.robot)
    c = connect_direct()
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


class NullEnv(gym.Env):
    """Observation and action spaces of the 49-D environment; does nothing."""

    def __init__(self, episode_steps: int):
        self.observation_space = gym.spaces.Box(-10.0, 10.0, (49,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (12,), dtype=np.float32)
        self._episode_steps, self._t = episode_steps, 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._t = 0
        return np.zeros(49, dtype=np.float32), {}

    def step(self, action):
        self._t += 1
        return np.zeros(49, dtype=np.float32), 0.0, False, self._t >= self._episode_steps, {}


TRAIN_STEPS = 1500
WARMUP_STEPS = 300


def bench_training() -> None:
    torch.set_num_threads(1)
    # The bench's own short profile: Table 4's networks and batch, one reference update.
    PROFILES["bench"] = replace(
        PROFILES["quick"],
        total_steps=TRAIN_STEPS,
        learning_starts=WARMUP_STEPS,
        first_update_step=TRAIN_STEPS // 2,
        update_every_steps=10 * TRAIN_STEPS,
        ec_generations=1,
        ec_candidates=5,
        ec_steps_range=(100, 100),
        buffer_size=20_000,
        checkpoint_every_steps=10 * TRAIN_STEPS,
    )
    config = make_run_config(2, "flat", 0, "bench")
    schedule = config.schedule
    with tempfile.TemporaryDirectory() as root:
        folder = RunFolder(root, config.run_id)
        folder.create(config.to_dict(), config.profile, config.seed)
        trainer = Trainer(config, folder, progress=False)
        start = time.perf_counter()
        trainer.run()
        framework_rate = TRAIN_STEPS / (time.perf_counter() - start)
        ec = trainer.ec_transitions
        trainer.close()
    null = make_model(config, DummyVecEnv([lambda: NullEnv(config.env.episode_steps)]))
    start = time.perf_counter()
    null.learn(TRAIN_STEPS)
    null_rate = TRAIN_STEPS / (time.perf_counter() - start)
    print(
        f"training: {TRAIN_STEPS} steps ({WARMUP_STEPS} random), 2x{schedule.hidden_units} tanh, "
        f"batch {schedule.batch_size}, 1 torch thread; one reference update ({ec} GA steps)"
    )
    print(f"  SB3 SAC on a null env   : {null_rate:8.1f} training steps/s")
    print(f"  evogait group 2 (GA in) : {framework_rate:8.1f} training steps/s")
    print(f"  ratio framework / null  : {framework_rate / null_rate:8.2f}  (target >= 0.8)")


if __name__ == "__main__":
    bench_environment()
    bench_training()
