"""§4.6: deterministic rollouts of a stored run (its final policy and reference), walking tests
recorded in the store (speed tracking, power, WSM, the disturbance test, features passed), per-step
traces and a gait video. The measures themselves are ``sim.measures``.

Centre of gravity: ``rollout`` records the whole body's centre of mass (``com_position_m``), the
mass-weighted mean of every link's centre of mass read from PyBullet after each step.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal, overload

import numpy as np
import pandas as pd
import torch
from stable_baselines3.common.vec_env import DummyVecEnv

from evogait import paper
from evogait.gait.reference import ReferenceGenerator
from evogait.learn.config import RunConfig, make_run_config
from evogait.learn.model import base_reference, make_model
from evogait.sim.env import EnvConfig, QuadrupedEnv
from evogait.sim.measures import (
    FEATURE_COUNTS,
    foot_positions_in_hip_frames,
    walking_measures,
    wsm_trace_m,
)
from evogait.sim.robot import NUM_JOINTS
from evogait.store import (
    CorruptRunError,
    RunFolder,
    atomic_write,
    made_once,
    read_arrays,
    read_json,
    results_root,
    write_arrays,
    write_json,
)

VIDEO_RENDER_EVERY_STEPS = 2
"""``record_video`` renders one frame every this many control steps (0.04 s: 25 frames/s)."""


def _complete_run(config: RunConfig, root=None) -> RunFolder:
    """The folder of a complete run holding exactly ``config``; otherwise a ``CorruptRunError``
    that names the run."""
    folder = RunFolder(root, config.run_id)
    if not folder.exists:
        raise CorruptRunError(f"no run {config.run_id} in {folder.path.parent}")
    folder.check_config(config.to_dict())
    if not folder.complete:
        raise CorruptRunError(f"run {config.run_id} is not complete; train it first")
    return folder


def stored_config(run_id: str, root=None) -> RunConfig:
    """The configuration of a run in the store, by its id; an unknown id names the runs there."""
    folder = RunFolder(root, run_id)
    if not folder.file(RunFolder.CONFIG).exists():
        runs = results_root(root) / "runs"
        known = sorted(p.name for p in runs.iterdir()) if runs.exists() else []
        raise CorruptRunError(f"no run {run_id!r} in {runs}; the store holds {known}")
    config = RunConfig.from_dict(read_json(folder.file(RunFolder.CONFIG)))
    if config.run_id != run_id:
        raise CorruptRunError(f"{folder.path} holds the configuration of {config.run_id}")
    return config


def final_reference_parameters(config: RunConfig, root=None) -> np.ndarray:
    """The final reference's v_a (``reference.json``) of a complete run."""
    folder = _complete_run(config, root)
    return np.array(read_json(folder.file("reference.json"))["parameters"])


def load_reference(config: RunConfig, root=None) -> ReferenceGenerator:
    """The final reference (v_a of ``reference.json``) of a complete run."""
    return base_reference(config).with_parameters(final_reference_parameters(config, root))


def reference_updates(config: RunConfig, root=None) -> pd.DataFrame:
    """The reference in force from the start (φ0, step 0) and after each of a complete run's
    updates (``references.json``): the step, whether the update kept its reference (no
    candidate accepted; False for φ0), and the swing of the reference then in force
    (``ReferenceGenerator.swing_heights_m``: ``swing_apex_m`` above the standing foot,
    ``swing_lift_m`` above the stance), which shows how the updates reshaped the swing."""
    initial = base_reference(config)
    phi0 = {"update": 0, "step": 0, "accepted": True, "parameters": initial.parameter_vector}
    rows = []
    for u in (phi0, *_complete_run(config, root).references()):
        reference = initial.with_parameters(np.asarray(u["parameters"], dtype=float))
        apex, lift = reference.swing_heights_m()
        rows.append(
            {
                "update": int(u["update"]),
                "step": int(u["step"]),
                "kept": not u["accepted"],
                "swing_apex_m": apex,
                "swing_lift_m": lift,
            }
        )
    return pd.DataFrame(rows)


def actor_state(weights: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """The actor's weights from a ``policy.pt``: the actor's own state (what runs write) or,
    from the runs that saved the whole policy, its ``actor.`` entries."""
    prefix = "actor."
    if any(k.startswith(prefix) for k in weights):
        return {k.removeprefix(prefix): v for k, v in weights.items() if k.startswith(prefix)}
    return weights


def load_policy(config: RunConfig, root=None):
    """The final policy and reference of a complete run; a missing or incomplete run is an
    error that says so."""
    folder = _complete_run(config, root)
    env = QuadrupedEnv(config.env, base_reference(config))
    model = make_model(config, DummyVecEnv([lambda: env]), buffer_size=1)
    try:
        weights = torch.load(folder.file(RunFolder.POLICY), weights_only=True)
    except (OSError, RuntimeError) as e:
        raise CorruptRunError(f"{folder.file(RunFolder.POLICY)} is unreadable ({e})") from None
    try:
        model.actor.load_state_dict(actor_state(weights))
    except RuntimeError as e:
        raise CorruptRunError(
            f"{folder.file(RunFolder.POLICY)} holds no actor of this run ({e})"
        ) from None
    env.close()
    return model, load_reference(config, root)


class ZeroResidual:
    """A stand-in for a run's policy whose residual is always zero: the joints follow the
    reference alone (Eq. (10) with Δq = 0), which shows what the reference gait does without its
    policy (a GA reference was chosen with the policy in the loop: the two are fitted to each
    other, and their difference is not the policy's share)."""

    def predict(self, obs, deterministic: bool = True) -> tuple[np.ndarray, None]:
        return np.zeros(NUM_JOINTS, dtype=np.float32), None


class SampledActions:
    """A run's policy acting as in training: each action drawn from SAC's squashed Gaussian
    (``predict(deterministic=False)``) instead of its mean; the draws follow torch's global
    generator, which ``walking_test`` seeds per episode."""

    def __init__(self, model):
        self.model = model

    def predict(self, obs, deterministic: bool = True) -> tuple[np.ndarray, None]:
        return self.model.predict(obs, deterministic=False)


TRACE_KEYS = (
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
"""The per-step entries of the environment's ``info`` that ``rollout`` records."""


def _episode(
    model, reference, env_config: EnvConfig, steps: int, seed: int, render_every: int = 0
) -> tuple[dict[str, np.ndarray], list[tuple[float, np.ndarray]]]:
    """One deterministic episode: the per-step trace and, when ``render_every`` > 0, the frames
    (time, RGB image) of the start and of every ``render_every``-th step after it."""
    env = QuadrupedEnv(
        replace(env_config, episode_steps=steps),
        reference,
        render_mode="rgb_array" if render_every else None,
    )
    frames: list[tuple[float, np.ndarray]] = []
    try:
        obs, info = env.reset(seed=seed)
        trace: dict[str, list] = {k: [] for k in (*TRACE_KEYS, "com_position_m", "reward")}
        start = info["base_position_m"].copy()
        reason = None
        for step in range(steps):
            if render_every and step % render_every == 0:
                frames.append((step * env_config.control_period_s, env.render()))
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            for k in TRACE_KEYS:
                trace[k].append(info[k])
            trace["com_position_m"].append(env.centre_of_mass_m())
            trace["reward"].append(reward)
            if terminated or truncated:
                reason = info["termination_reason"]
                if render_every and terminated:
                    frames.append((info["time_s"], env.render()))
                break
    finally:
        env.close()
    out = {k: np.asarray(v) for k, v in trace.items()}
    out["start_position_m"] = start
    out["termination_reason"] = np.array(reason or "")
    return out, frames


def rollout(
    model, reference, env_config: EnvConfig, steps: int, seed: int = 0
) -> dict[str, np.ndarray]:
    """One deterministic episode of ``steps`` control steps (or until it ends), per-step traces:
    the ``TRACE_KEYS`` of the environment's ``info``, the body's ``com_position_m`` and the
    step's ``reward`` (Table 1's sum, as training receives it)."""
    return _episode(model, reference, env_config, steps, seed)[0]


EVALUATION_JOINT_NOISE_RAD = 0.05
"""Start-pose noise that makes the deterministic evaluation episodes differ from one another."""


def walking_test(
    config: RunConfig,
    root=None,
    episodes: int = 10,
    duration_s: float = 20.0,
    pushes: bool | None = None,
    conditions: Mapping[str, Any] | None = None,
    first_seed: int = 0,
    sampled_actions: bool = False,
) -> dict[str, Any]:
    """The criterion for "it walks": deterministic policy episodes of ``duration_s`` at the
    run's desired speed, each from a differently perturbed standing pose (episode ``i`` uses
    seed ``first_seed + i``, so two runs tested alike meet the same pushes); falls, speed, mean
    power (Eq. (12)), mean WSM and each episode's ``return`` (its rewards' sum, as a training
    episode's). ``pushes`` (None: the run's own setting) switches §4.6's
    pushes; ``conditions`` change the environment (``EnvConfig.varied``: a terrain, a joint
    noise, a ``Variation``) for a test outside the training conditions. With
    ``sampled_actions`` the policy samples its actions as in training (``SampledActions``;
    episode ``i``'s draws seeded by its seed, whatever torch's generator held before, which is
    restored after each episode)."""
    model, reference = load_policy(config, root)
    steps = round(duration_s / config.env.control_period_s)
    env_config = _test_env_config(config, pushes, conditions)
    terrain = env_config.terrain_profile()
    actor = SampledActions(model) if sampled_actions else model
    measures = []
    for seed in range(first_seed, first_seed + episodes):
        with torch.random.fork_rng():
            torch.manual_seed(seed)
            trace = rollout(actor, reference, env_config, steps, seed=seed)
        episode_return = float(trace["reward"].sum())
        measures.append({**walking_measures(trace, terrain), "return": episode_return})
    speeds = [m["average_speed_m_s"] for m in measures]
    per_episode = (
        "distance_m",
        "average_speed_m_s",
        "mean_power_w",
        "mean_wsm_m",
        "fell",
        "termination_reason",
        "return",
        *FEATURE_COUNTS,
    )
    return {
        "run_id": config.run_id,
        "episodes": episodes,
        "duration_s": duration_s,
        "desired_speed_m_s": config.env.desired_speed_m_s,
        "pushes": env_config.pushes,
        **(
            {"conditions": dict(conditions or {}), "first_seed": first_seed}
            if conditions or first_seed
            else {}
        ),
        **({"sampled_actions": True} if sampled_actions else {}),
        "falls": sum(m["fell"] for m in measures),
        "mean_speed_m_s": float(np.mean(speeds)),
        "speeds_m_s": [round(s, 3) for s in speeds],
        "mean_power_w": float(np.mean([m["mean_power_w"] for m in measures])),
        "mean_wsm_m": float(np.nanmean([m["mean_wsm_m"] for m in measures])),
        "per_episode": [
            _jsonable({k: round(m[k], 4) if isinstance(m[k], float) else m[k] for k in per_episode})
            for m in measures
        ],
    }


def _pushes_tag(pushes: bool) -> str:
    """The part of a walking record's file name that says whether the test had pushes."""
    return f"pushes_{'on' if pushes else 'off'}"


def _test_env_config(
    config: RunConfig, pushes: bool | None, conditions: Mapping[str, Any] | None
) -> EnvConfig:
    """The environment of a walking test of ``config``: its own, from perturbed standing poses,
    with ``pushes`` (None: the run's setting) and ``conditions`` (``EnvConfig.varied``)."""
    env_config = replace(config.env, initial_joint_noise_rad=EVALUATION_JOINT_NOISE_RAD)
    if pushes is not None:
        env_config = replace(env_config, pushes=bool(pushes))
    return env_config.varied(**(conditions or {}))


@dataclass(frozen=True)
class WalkingTestSettings:
    """How a walking test runs (``walking_test``); its record in the store is named by them."""

    episodes: int = 10
    duration_s: float = 20.0
    pushes: bool | None = None
    """§4.6's pushes during the test; None: the run's own setting."""
    conditions: tuple[tuple[str, Any], ...] = ()
    """(name, value) changes of the environment outside the training conditions
    (``EnvConfig.varied``); none for §4.6's tests."""
    first_seed: int = 0
    """Seed of the first episode (the others follow it)."""
    sampled_actions: bool = False
    """The policy's actions sampled as in training (``SampledActions``) instead of its mean."""

    def __post_init__(self) -> None:
        if self.episodes < 1 or not self.duration_s > 0:
            raise ValueError(
                f"a walking test needs at least 1 episode of positive duration, got "
                f"{self.episodes} × {self.duration_s} s"
            )
        EnvConfig().varied(**dict(self.conditions))  # names and ranges are checked here

    def name(self, config: RunConfig) -> str:
        """The record's file stem for ``config``: episodes, duration and the pushes it meets,
        and a digest of the conditions and first seed when the test has any."""
        pushes = config.env.pushes if self.pushes is None else self.pushes
        stem = f"test-e{self.episodes}-d{self.duration_s:g}s-{_pushes_tag(pushes)}"
        stem += "-sampled" if self.sampled_actions else ""
        if not self.conditions and self.first_seed == 0:
            return stem
        blob = json.dumps([sorted(self.conditions), self.first_seed]).encode()
        return f"{stem}-c{hashlib.sha256(blob).hexdigest()[:10]}"


STUDY_WALKING_TEST = WalkingTestSettings(10, paper.WALKING_WINDOW_S)
"""The walking test the claims are judged on: 10 episodes over §4.6's 6 s window."""
STUDY_PUSH_TEST = replace(STUDY_WALKING_TEST, pushes=True)
"""The same with pushes, met alike by the policies trained with and without them."""
TRAINING_EPISODE_S = EnvConfig().episode_steps * EnvConfig().control_period_s
"""A quick or paper training episode's length (500 control steps of 0.02 s; the smoke
profile's are shorter), the span of the action tests."""
MEAN_ACTION_TEST = WalkingTestSettings(5, TRAINING_EPISODE_S)
"""5 episodes of a training episode's length with the policy's mean action: what its training
episodes would measure without their exploration (``data.action_readings``,
``data.mean_action_reward``)."""
SAMPLED_ACTION_TEST = replace(MEAN_ACTION_TEST, sampled_actions=True)
"""The same episodes with the actions sampled as in training: beside ``MEAN_ACTION_TEST``, what
the final window's training episodes measure of a policy (``action_readings``)."""
RUN_WALKING_TEST = WalkingTestSettings()
"""The test each complete run gets before it is committed (``python -m evogait evaluate
--record``): 10 episodes of 20 s, time to meet the terrain's features again and again."""


def walking_folder(config: RunConfig, root=None) -> Path:
    """Where the walking records and traces of a run live: ``walking/<run id>/`` beside
    ``runs/`` in the store (derived files, rebuilt when the run's policy changes)."""
    return results_root(root) / "walking" / config.run_id


def _policy_digest(config: RunConfig, root=None) -> str:
    """SHA-256 of the run's final policy weights: a record of another policy is stale."""
    return _complete_run(config, root).policy_sha256()


@overload
def walking_record(
    config: RunConfig,
    root=None,
    settings: WalkingTestSettings = ...,
    compute: Literal[True] = ...,
    measures: tuple[str, ...] = ...,
) -> dict[str, Any]: ...
@overload
def walking_record(
    config: RunConfig,
    root=None,
    settings: WalkingTestSettings = ...,
    *,
    compute: bool,
    measures: tuple[str, ...] = ...,
) -> dict[str, Any] | None: ...
def walking_record(
    config: RunConfig,
    root=None,
    settings: WalkingTestSettings = STUDY_WALKING_TEST,
    compute: bool = True,
    measures: tuple[str, ...] = (),
) -> dict[str, Any] | None:
    """The walking test of a complete run under ``settings``, from its record in the store, or
    run and recorded (atomically) when missing or stale; with
    ``compute=False`` None instead of running it (and for a run that is not complete). A record
    is stale when made with another policy or on another geometry of the test's terrain, or when
    an episode lacks one of the per-episode ``measures`` the caller reads (a record made before
    the test took it: ``return``)."""
    folder = walking_folder(config, root)
    path = folder / f"{settings.name(config)}.json"
    if not compute and not RunFolder(root, config.run_id).complete:
        return None
    digest = _policy_digest(config, root)
    test_env = _test_env_config(config, settings.pushes, dict(settings.conditions))
    made_on = test_env.terrain_profile().digest()

    def recorded() -> dict[str, Any] | None:
        record = read_json(path) if path.exists() else None
        valid = (
            isinstance(record, dict)
            and record.get("policy_sha256") == digest
            and record.get("terrain_sha256") == made_on
            and isinstance(episodes := record.get("per_episode"), list)
            and len(episodes) == settings.episodes
            and all(set(measures) <= set(e) for e in episodes)
        )
        return record if valid else None

    def make() -> dict[str, Any]:
        record = walking_test(
            config,
            root,
            settings.episodes,
            settings.duration_s,
            settings.pushes,
            dict(settings.conditions),
            settings.first_seed,
            settings.sampled_actions,
        )
        record["policy_sha256"] = digest
        record["terrain_sha256"] = made_on
        write_json(path, _jsonable(record))
        return record

    return made_once(folder, recorded, make) if compute else recorded()


def walking_trace(
    config: RunConfig,
    root=None,
    duration_s: float = paper.WALKING_WINDOW_S,
    pushes: bool | None = None,
    reference_only: bool = False,
) -> dict[str, np.ndarray]:
    """``evaluate_run``'s trace of a complete run (seed 0), from the store when it holds one of
    the same policy, final reference and settings, else simulated and written there
    (``walking_folder``); with ``reference_only``, that of its final reference alone
    (``ZeroResidual``). A trace stored before ``rollout`` recorded the step's reward has no
    ``reward``."""
    resolved = config.env.pushes if pushes is None else pushes
    folder = walking_folder(config, root)
    alone = "-reference_only" if reference_only else ""
    path = folder / f"trace-d{duration_s:g}s-{_pushes_tag(resolved)}{alone}.npz"
    digest = np.array(_policy_digest(config, root))
    parameters = final_reference_parameters(config, root)

    def recorded() -> dict[str, np.ndarray] | None:
        trace = read_arrays(path) if path.exists() else None
        valid = (
            trace is not None
            and str(trace.get("policy_sha256")) == str(digest)
            and "reference_parameters" in trace
            and np.array_equal(trace["reference_parameters"], parameters)
        )
        return trace if valid else None

    def make() -> dict[str, np.ndarray]:
        trace = evaluate_run(
            config, root, pushes=pushes, duration_s=duration_s, reference_only=reference_only
        )
        trace["policy_sha256"] = digest
        write_arrays(path, trace)
        return trace

    return made_once(folder, recorded, make)


def evaluate_run(
    config: RunConfig,
    root=None,
    pushes: bool | None = None,
    duration_s: float = 6.0,
    reference_only: bool = False,
) -> dict[str, np.ndarray]:
    """§4.6's test of a complete run: one deterministic episode of ``duration_s`` seconds of its
    final policy (with ``reference_only``, of ``ZeroResidual``) on its reference and terrain;
    ``rollout``'s trace plus ``wsm_m`` (n,), ``terrain_height_m`` (n,) under the base,
    ``foot_positions_hip_m`` (n, 4, 3) and the final reference's ``reference_parameters``.
    ``power_w`` (n,) is Eq. (12) averaged over each step's substeps.

    ``pushes`` (None: the run's own setting) switches §4.6's external pushes on or off; the
    episode starts from the environment's seed-0 pose.
    A missing or incomplete run raises ``CorruptRunError`` naming the run.
    """
    if not duration_s > 0:
        raise ValueError(f"duration_s must be positive, got {duration_s}")
    if reference_only:
        model, reference = ZeroResidual(), load_reference(config, root)
    else:
        model, reference = load_policy(config, root)
    env_config = config.env if pushes is None else replace(config.env, pushes=bool(pushes))
    steps = max(1, round(duration_s / env_config.control_period_s))
    trace = rollout(model, reference, env_config, steps, seed=0)
    trace["wsm_m"] = wsm_trace_m(trace)
    base = trace["base_position_m"]
    trace["terrain_height_m"] = env_config.terrain_profile().height_m(base[:, 0], base[:, 1])
    trace["foot_positions_hip_m"] = foot_positions_in_hip_frames(trace, env_config.robot)
    trace["reference_parameters"] = reference.parameter_vector
    return trace


def record_video(
    config: RunConfig,
    root=None,
    path: str | Path = "gait.gif",
    duration_s: float = 4.0,
    fps: int = 25,
    seed: int = 0,
) -> int:
    """A gait video of a complete run's final policy as an animated GIF at ``path`` (written
    atomically): a frame of ``env.render()`` at the start and every ``VIDEO_RENDER_EVERY_STEPS``
    control steps, stamped with the time, shown at ``fps`` frames per second (25 is real time),
    plus the last state if the robot falls. Returns the number of frames."""
    from PIL import Image, ImageDraw

    if not duration_s > 0 or not fps > 0:
        raise ValueError(f"duration_s and fps must be positive, got {duration_s} and {fps}")
    model, reference = load_policy(config, root)
    steps = max(1, round(duration_s / config.env.control_period_s))
    _, frames = _episode(
        model, reference, config.env, steps, seed, render_every=VIDEO_RENDER_EVERY_STEPS
    )
    images = []
    for time_s, rgb in frames:
        image = Image.fromarray(np.ascontiguousarray(rgb))
        ImageDraw.Draw(image).text((6, 6), f"t = {time_s:.2f} s", fill=(0, 0, 0))
        images.append(image)

    def write(tmp: Path) -> None:
        images[0].save(
            tmp,
            format="GIF",
            save_all=True,
            append_images=images[1:],
            duration=round(1000 / fps),
            loop=0,
        )

    atomic_write(Path(path), write)
    return len(images)


def _jsonable(value: Any) -> Any:
    """``value`` with NaN and infinities as None and numpy scalars as Python numbers."""
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def gait_video(config: RunConfig, root=None, duration_s: float = 4.0) -> tuple[Path, int]:
    """The run's gait GIF, ``videos/<run id>.gif`` in the store, and its frame count: made by
    ``record_video`` unless the store holds one of the same policy and duration."""
    path = results_root(root) / "videos" / f"{config.run_id}.gif"
    note_path = walking_folder(config, root) / "video.json"
    digest = _policy_digest(config, root)
    if path.exists() and note_path.exists():
        note = read_json(note_path)
        if note.get("policy_sha256") == digest and note.get("duration_s") == duration_s:
            return path, int(note["frames"])
    frames = record_video(config, root, path, duration_s)
    write_json(note_path, {"policy_sha256": digest, "duration_s": duration_s, "frames": frames})
    return path, frames


def walking_summary(records: Mapping[str, Mapping[str, Any] | None]) -> pd.DataFrame:
    """One row per condition (``records`` maps a label to a ``walking_record`` or None for a
    run not yet made): the test, falls, mean speed, power, WSM and the features passed; a run
    not yet made has its measures empty."""
    rows: list[dict[str, Any]] = []
    for label, r in records.items():
        if r is None:
            rows.append({"condition": label, "run_id": "not yet run"})
            continue
        episodes = pd.DataFrame(r["per_episode"])
        passed = {k: float(episodes[k].mean()) for k in FEATURE_COUNTS if k in episodes}
        rows.append(
            {
                "condition": label,
                "run_id": r["run_id"],
                "test": f"{r['episodes']} × {r['duration_s']:g} s"
                + (", pushes" if r["pushes"] else ""),
                "falls": r["falls"],
                "mean_speed_m_s": r["mean_speed_m_s"],
                "mean_power_w": r["mean_power_w"],
                "mean_wsm_m": r["mean_wsm_m"],
                **passed,
            }
        )
    columns = ["condition", "run_id", "test", "falls", "mean_speed_m_s", "mean_power_w"]
    columns += ["mean_wsm_m", *(k for k in FEATURE_COUNTS if any(k in row for row in rows))]
    return pd.DataFrame(rows, columns=columns).round(4).astype({"falls": "Int64"})


def walking_table(
    profile: str,
    seeds: Iterable[int],
    conditions: Mapping[str, Mapping[str, Any]],
    root=None,
    settings: WalkingTestSettings = STUDY_WALKING_TEST,
) -> pd.DataFrame:
    """``walking_summary`` of every condition for every seed, a ``seed`` column beside: a
    condition is the ``make_run_config`` choices besides seed and profile (``{"group": 2,
    "terrain": "flat"}``). A complete run's test is read from the store or run and recorded
    there (so the claims, which read records only, see every seed tested); a run not complete
    in the store is "not yet run"."""
    tables = []
    for seed in seeds:
        records = {}
        for label, choices in conditions.items():
            config = make_run_config(seed=seed, profile=profile, **choices)
            complete = RunFolder(root, config.run_id).complete
            records[label] = walking_record(config, root, settings) if complete else None
        tables.append(walking_summary(records).assign(seed=seed))
    return pd.concat(tables, ignore_index=True)
