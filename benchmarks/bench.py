"""`make bench`: speed ratios measured side by side in one run. These machines are noisy (a
shared virtual machine: one rate can vary 2x from round to round), so every comparison
alternates its contenders over many short rounds and compares medians.

Environment: control steps/s of ``QuadrupedEnv`` against a bare PyBullet loop that steps the
same robot with the same substeps and the same PD law, and reads nothing else.

SAC update: the rate of a 256x256x256 float32 matrix product on one thread, the FLOP ceiling it
implies for one SAC update of Table 4's networks (the FLOPs of stable-baselines3's update,
counted below), and stable-baselines3's SAC and the framework's ``FastSAC`` in updates/s on the
same buffer, each as a fraction of the ceiling.

GA generation: one ``paper``-sized generation (40 candidates, N_EC_step of up-downstairs) in
this process and on every core, with identical fitness checked; and, as the bound that this
machine sets, one serial generation in each of as many processes at once.

Training: training steps/s of a group-2 run (Algorithm 3 with one reference update, its
fitness episodes included in the time) against stable-baselines3 SAC alone with the same
hyperparameters on a null environment of the same dimensions.

MKL's kernels on AMD (``evogait.cpu``): FastSAC's updates/s and the sgemm rate in fresh
processes with MKL's vendor check bypassed and kept, alternately; on other processors there is
nothing to compare.

Parallel agents (§4.7): the same group-2 run trained by one process and by two agents on Ray
(``--agents 2``), to the same number of steps with one reference update, in training steps/s of
the run's own clock (the agents' start-up on Ray is printed apart); and, as the bound that
this machine sets, as many single processes of the same run side by side, which share the
cores and the memory system as the agents do but never wait for one another.
"""

from __future__ import annotations

import evogait  # noqa: F401  # before torch: it picks MKL's kernels (evogait.cpu)

# isort: split
import json
import multiprocessing
import os
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import SAC
from stable_baselines3.common.vec_env import DummyVecEnv

from evogait.gait.reference import ReferenceGenerator
from evogait.learn.config import RunConfig, make_run_config
from evogait.learn.fitness import Candidate, FitnessEvaluator
from evogait.learn.model import base_reference, fitness_env_config, make_model
from evogait.learn.sac import FastSAC
from evogait.learn.trainer import Trainer
from evogait.sim.env import EnvConfig, QuadrupedEnv, connect_direct
from evogait.sim.robot import get_robot
from evogait.store import RunFolder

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


def sac_update_flops(obs_dim: int, action_dim: int, hidden: list[int], batch: int) -> float:
    """FLOPs of stable-baselines3's SAC update (2 FLOPs per multiply-add; matrix products
    only): actor forward on the states and the next states, actor backward; target critics
    forward; critics forward and backward (weights and hidden inputs); critics forward on the
    actor's actions and their full backward (SB3 also computes the weight gradients there)."""

    def macs(inputs, outputs):
        sizes = [inputs, *hidden, outputs]
        return sum(a * b for a, b in zip(sizes, sizes[1:], strict=False))

    actor = macs(obs_dim, 2 * action_dim)
    critic = 2 * macs(obs_dim + action_dim, 1)
    per_sample = 2 * actor + 2 * actor + critic + 3 * critic + 3 * critic
    return 2.0 * per_sample * batch


def sgemm_flops_per_s(size: int = 256, repeats: int = 200) -> float:
    a, b = torch.randn(size, size), torch.randn(size, size)
    a @ b
    start = time.perf_counter()
    for _ in range(repeats):
        a @ b
    return 2 * size**3 * repeats / (time.perf_counter() - start)


def _sac_with_full_buffer(cls, config):
    model = make_model(
        config, DummyVecEnv([lambda: NullEnv(500)]), buffer_size=20_000, algorithm_class=cls
    )
    rng = np.random.default_rng(0)
    for i in range(20_000):
        model.replay_buffer.add(
            rng.normal(size=(1, 49)).astype(np.float32),
            rng.normal(size=(1, 49)).astype(np.float32),
            rng.uniform(-1, 1, (1, 12)).astype(np.float32),
            rng.normal(size=1),
            np.array([i % 500 == 499]),
            [{}],
        )
    model._setup_learn(1)
    return model


SAC_ROUNDS, SAC_UPDATES_PER_ROUND = 25, 30


def bench_sac_update() -> None:
    torch.set_num_threads(1)
    config = make_run_config(2, "flat", 0, "paper")
    hidden = [config.schedule.hidden_units] * 2
    flops = sac_update_flops(49, 12, hidden, config.schedule.batch_size)
    models = {"SB3 SAC": _sac_with_full_buffer(SAC, config)}
    models["FastSAC"] = _sac_with_full_buffer(FastSAC, config)
    rates: dict[str, list[float]] = {name: [] for name in models}
    gemm: list[float] = []
    for _ in range(SAC_ROUNDS):
        gemm.append(sgemm_flops_per_s())
        for name, model in models.items():
            start = time.perf_counter()
            model.train(SAC_UPDATES_PER_ROUND, model.batch_size)
            rates[name].append(SAC_UPDATES_PER_ROUND / (time.perf_counter() - start))
    ceiling = statistics.median(gemm) / flops
    median = {name: statistics.median(r) for name, r in rates.items()}
    print(
        f"SAC update: Table 4 networks (2x{hidden[0]} tanh), batch "
        f"{config.schedule.batch_size}, 1 thread, {flops / 1e9:.3f} GFLOP per SB3 update; "
        f"{SAC_ROUNDS} alternating rounds of {SAC_UPDATES_PER_ROUND} updates, medians"
    )
    print(f"  sgemm 256^3             : {statistics.median(gemm) / 1e9:8.1f} GFLOP/s")
    print(f"  FLOP ceiling            : {ceiling:8.1f} updates/s")
    for name, rate in median.items():
        print(f"  {name:<24}: {rate:8.1f} updates/s = {rate / ceiling:.2f} of the ceiling")
    ratio = median["FastSAC"] / median["SB3 SAC"]
    print(f"  ratio FastSAC / SB3     : {ratio:8.2f}  (target >= 1.4; >= 0.6 of the ceiling)")


MKL_PROCESSES, MKL_UPDATES = 6, 150
_MKL_CHILD = """
import json, sys, time
sys.path.insert(0, sys.argv[1])
import bench
import torch
from evogait import cpu
from evogait.learn.config import make_run_config
from evogait.learn.sac import FastSAC
torch.set_num_threads(1)
model = bench._sac_with_full_buffer(FastSAC, make_run_config(2, "flat", 0, "paper"))
model.train(10, model.batch_size)
start = time.perf_counter()
model.train(int(sys.argv[2]), model.batch_size)
rate = int(sys.argv[2]) / (time.perf_counter() - start)
print(json.dumps({"kernels": cpu.MKL_KERNELS, "sgemm": bench.sgemm_flops_per_s(), "rate": rate}))
"""


def bench_mkl_kernels() -> None:
    from evogait import cpu

    if cpu.cpu_vendor() != "AuthenticAMD":
        print(f"MKL's kernels: a {cpu.cpu_vendor()} processor, nothing to compare")
        return
    here = os.path.dirname(os.path.abspath(__file__))
    results: dict[str, list[dict[str, Any]]] = {"bypassed": [], "kept": []}
    for _ in range(MKL_PROCESSES):
        for name in results:
            env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
            if name == "kept":
                env[cpu.KEEP_ENV_VAR] = "keep"
            done = subprocess.run(
                [sys.executable, "-c", _MKL_CHILD, here, str(MKL_UPDATES)],
                env=env,
                capture_output=True,
                text=True,
                check=True,
            )
            results[name].append(json.loads(done.stdout.strip().splitlines()[-1]))
    print(
        f"MKL's kernels on AMD: {MKL_PROCESSES} alternating fresh processes per choice, "
        f"{MKL_UPDATES} FastSAC updates each, medians"
    )
    median = {}
    for name, runs in results.items():
        median[name] = statistics.median(r["rate"] for r in runs)
        sgemm = statistics.median(r["sgemm"] for r in runs) / 1e9
        print(
            f"  vendor check {name:<9}: {median[name]:8.1f} updates/s, sgemm {sgemm:6.1f} GFLOP/s"
        )
        print(f"    ({runs[0]['kernels']})")
    print(f"  ratio bypassed / kept   : {median['bypassed'] / median['kept']:8.2f}")


GA_ROUNDS = 3


@dataclass
class GaGeneration:
    """One paper-sized GA generation with a frozen (untrained) Table 4 policy: its run's
    config, fitness environment, base reference, model and candidates."""

    config: RunConfig
    env: QuadrupedEnv
    base: ReferenceGenerator
    model: Any
    candidates: list[Candidate]

    @classmethod
    def build(cls) -> GaGeneration:
        torch.set_num_threads(1)
        config = make_run_config(2, "up_downstairs", 0, "paper")
        assert config.update is not None
        base = base_reference(config)
        env = QuadrupedEnv(fitness_env_config(config), base)
        model = make_model(config, DummyVecEnv([lambda: env]), buffer_size=1)
        population = config.update.make_optimizer(0, base.parameter_vector).ask()
        return cls(config, env, base, model, [(p, 12345) for p in population])

    def policy(self, obs: np.ndarray) -> np.ndarray:
        return self.model.predict(obs, deterministic=True)[0]

    def evaluate(self, evaluator: FitnessEvaluator) -> list:
        return evaluator.evaluate(self.model, self.candidates, self.policy)


_BOUND_PROCESS: dict[str, Any] = {}


def _start_bound_process(ready: Any) -> None:
    generation = GaGeneration.build()
    serial = FitnessEvaluator(generation.config, generation.env, generation.base)
    _BOUND_PROCESS.update(generation=generation, serial=serial, ready=ready)


def _timed_serial_generation() -> float:
    """One serial generation in a process of the GA bench's bound, timed from the moment that
    every process of the bound is ready (so each process takes exactly one)."""
    _BOUND_PROCESS["ready"].wait()
    start = time.perf_counter()
    _BOUND_PROCESS["generation"].evaluate(_BOUND_PROCESS["serial"])
    return time.perf_counter() - start


def bench_ga_generation() -> None:
    """A generation in this process and on every core, and the bound that this machine sets:
    as many serial generations at once in as many processes, which share the cores and the
    memory system as the workers do but never wait for one another."""
    generation = GaGeneration.build()
    workers = os.cpu_count() or 1
    config, env, base = generation.config, generation.env, generation.base
    evaluators = {1: FitnessEvaluator(config, env, base, 1)}
    evaluators[workers] = FitnessEvaluator(config, env, base, workers)
    evaluators[workers].evaluate(
        generation.model, generation.candidates[:workers], generation.policy
    )  # start the workers
    context = multiprocessing.get_context("spawn")
    bound_pool = ProcessPoolExecutor(
        workers,
        mp_context=context,
        initializer=_start_bound_process,
        initargs=(context.Barrier(workers),),
    )
    times: dict[int, list[float]] = {n: [] for n in evaluators}
    bound_rate: list[float] = []
    """Generations per second of the bound's processes together (they need not be as fast as
    one another: the two cores of a virtual machine often are not)."""
    fitness: dict[int, list[float]] = {}
    steps = 0
    with bound_pool:
        for _ in range(GA_ROUNDS):
            for n, evaluator in evaluators.items():
                start = time.perf_counter()
                episodes = generation.evaluate(evaluator)
                times[n].append(time.perf_counter() - start)
                fitness[n] = [e.fitness for e in episodes]
                steps = sum(e.steps for e in episodes)
            together = [bound_pool.submit(_timed_serial_generation) for _ in range(workers)]
            bound_rate.append(sum(1 / f.result() for f in together))
    for evaluator in evaluators.values():
        evaluator.close()
    env.close()
    serial, parallel = statistics.median(times[1]), statistics.median(times[workers])
    bound_speed_up = serial * statistics.median(bound_rate)
    identical = fitness[1] == fitness[workers]
    print(
        f"GA generation: {len(generation.candidates)} candidates, N_EC_step "
        f"{config.update.fitness_steps} on up_downstairs ({steps} steps), "
        f"{GA_ROUNDS} alternating rounds, medians"
    )
    print(f"  in this process         : {serial:8.1f} s")
    print(f"  on {workers} workers            : {parallel:8.1f} s   (same fitness: {identical})")
    print(
        f"  {workers} generations at once   : {1 / statistics.median(bound_rate):8.1f} s per "
        f"generation together, one per process (this machine's bound: {bound_speed_up:.2f}x)"
    )
    print(
        f"  speed-up                : {serial / parallel:8.2f}  (target >= 1.7 on 2 workers); "
        f"workers / bound {serial / parallel / bound_speed_up:.2f}"
    )


TRAIN_STEPS = 1500
WARMUP_STEPS = 300


TRAIN_ROUNDS = 2


def _framework_rate(config, workers: int) -> tuple[float, int]:
    with tempfile.TemporaryDirectory() as root:
        folder = RunFolder(root, config.run_id)
        folder.create(config.to_dict(), config.profile, config.seed)
        trainer = Trainer(config, folder, progress=False, fitness_workers=workers)
        start = time.perf_counter()
        trainer.run()
        rate = TRAIN_STEPS / (time.perf_counter() - start)
        ec = trainer.updater.transitions
        trainer.close()
    return rate, ec


def _sb3_alone_rate(config) -> float:
    env = DummyVecEnv([lambda: NullEnv(config.env.episode_steps)])
    sb3 = make_model(config, env, algorithm_class=SAC)
    start = time.perf_counter()
    sb3.learn(TRAIN_STEPS)
    return TRAIN_STEPS / (time.perf_counter() - start)


def register_bench_profile(name: str, steps: int) -> None:
    """A bench's own short profile of ``steps`` steps: Table 4's networks and batch, one
    reference update halfway (registered in this process, and in every Ray worker by its setup
    hook)."""
    from evogait.learn import config  # by reference: a worker unpickles this function by value

    config.PROFILES[name] = replace(
        config.PROFILES["quick"],
        total_steps=steps,
        learning_starts=WARMUP_STEPS,
        first_update_step=steps // 2,
        update_every_steps=10 * steps,
        ec_generations=1,
        ec_candidates=5,
        ec_steps_range=(100, 100),
        buffer_size=20_000,
        checkpoint_every_steps=10 * steps,
    )


def bench_training() -> None:
    torch.set_num_threads(1)
    register_bench_profile("bench", TRAIN_STEPS)
    config = make_run_config(2, "flat", 0, "bench")
    schedule = config.schedule
    workers = os.cpu_count() or 1
    rates: dict[str, list[float]] = {"sb3": [], "framework": [], "framework, workers": []}
    ec = 0
    for _ in range(TRAIN_ROUNDS):
        rates["sb3"].append(_sb3_alone_rate(config))
        rate, ec = _framework_rate(config, 1)
        rates["framework"].append(rate)
        rates["framework, workers"].append(_framework_rate(config, workers)[0])
    median = {name: statistics.median(r) for name, r in rates.items()}
    print(
        f"training: {TRAIN_STEPS} steps ({WARMUP_STEPS} random), 2x{schedule.hidden_units} tanh, "
        f"batch {schedule.batch_size}, 1 torch thread; one reference update ({ec} GA steps); "
        f"{TRAIN_ROUNDS} alternating rounds, medians"
    )
    print(f"  SB3 SAC on a null env   : {median['sb3']:8.1f} training steps/s")
    print(f"  evogait group 2 (GA in) : {median['framework']:8.1f} training steps/s")
    print(
        f"  the same, GA on {workers} workers: {median['framework, workers']:8.1f} training steps/s"
    )
    print(
        f"  ratio framework / null  : {median['framework'] / median['sb3']:8.2f}  (target >= 0.85)"
        f"; with the GA on {workers} workers {median['framework, workers'] / median['sb3']:.2f}"
    )


PARALLEL_STEPS = 4000
PARALLEL_ROUNDS = 3


def register_parallel_profile() -> None:
    """The parallel bench's profile (a plain function: Ray's setup hook takes no partial)."""
    register_bench_profile("bench-parallel", PARALLEL_STEPS)


def _parallel_bench_run(agents: int) -> tuple[float, float]:
    """One run of the parallel bench with ``agents`` agents, in a fresh store: the run's own
    wall time and that of the whole call (which includes the agents' start-up on Ray)."""
    from evogait.learn.training import train

    config = make_run_config(2, "flat", 0, "bench-parallel", agents=agents)
    with tempfile.TemporaryDirectory() as root:
        start = time.perf_counter()
        summary = train(config, root, progress=False).summary()
        return summary["wall_time_s"], time.perf_counter() - start


def bench_parallel() -> None:
    import ray

    register_parallel_profile()
    agents = 2
    os.environ.setdefault("RAY_worker_niceness", "0")
    ray.init(
        address="local",
        num_cpus=max(agents, os.cpu_count() or 1),
        include_dashboard=False,
        log_to_driver=False,
        runtime_env={"worker_process_setup_hook": register_parallel_profile},
    )
    rates: dict[int, list[float]] = {1: [], agents: []}
    independent: list[float] = []
    overhead: list[float] = []
    single_task = ray.remote(num_cpus=1)(_parallel_bench_run)
    try:
        for _ in range(PARALLEL_ROUNDS):
            walls = [wall for wall, _ in ray.get([single_task.remote(1) for _ in range(agents)])]
            independent.append(agents * PARALLEL_STEPS / max(walls))
            for n in rates:
                wall, elapsed = _parallel_bench_run(n)
                rates[n].append(PARALLEL_STEPS / wall)
                if n > 1:
                    overhead.append(elapsed - wall)
    finally:
        ray.shutdown()
    median = {n: statistics.median(r) for n, r in rates.items()}
    ceiling = statistics.median(independent)
    print(
        f"parallel agents (§4.7): {PARALLEL_STEPS} steps of group 2 on flat, one reference update "
        f"(the agents share its fitness episodes); {PARALLEL_ROUNDS} alternating rounds, medians"
    )
    print(f"  one process             : {median[1]:8.1f} training steps/s")
    print(f"  {agents} agents on Ray         : {median[agents]:8.1f} training steps/s")
    print(
        f"  {agents} single runs at once   : {ceiling:8.1f} training steps/s (no waiting for "
        f"one another: this machine's bound for {agents} agents)"
    )
    print(f"  agents' start-up on Ray : {statistics.median(overhead):8.1f} s per run, apart")
    print(f"  speed-up                : {median[agents] / median[1]:8.2f}  (target >= 1.5)")
    print(
        f"  bound / one process     : {ceiling / median[1]:8.2f}; agents / bound "
        f"{median[agents] / ceiling:.2f} (the cost of waiting at every gradient step and at "
        "every list of fitness episodes)"
    )


BENCHES = {
    "environment": bench_environment,
    "sac": bench_sac_update,
    "mkl": bench_mkl_kernels,
    "ga": bench_ga_generation,
    "training": bench_training,
    "parallel": bench_parallel,
}

if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("benches", nargs="*", help=f"some of {', '.join(BENCHES)} (default: all)")
    chosen = parser.parse_args().benches or list(BENCHES)
    if unknown := [name for name in chosen if name not in BENCHES]:
        parser.error(f"unknown bench {', '.join(unknown)}; choose from {', '.join(BENCHES)}")
    for name in chosen:
        BENCHES[name]()
