"""Table 3's groups, the profiles (paper / quick / smoke) and the resolved run configuration.

A run is fully described by a ``RunConfig``: the group, the terrain, the seed, the profile and
every number the profile implies. Its id is readable and ends in a hash of the whole resolved
configuration, so two runs share an id exactly when they would compute the same thing. The
hash covers ``SETUP_VERSION`` too: a change of the code that alters what a run computes under the
same configuration raises it, so runs of two set-ups never share an id or a table.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from evogait.fields import check_fields
from evogait.gait.evolution import OPTIMIZERS, make_optimizer
from evogait.gait.reference import NUM_MARKER_PARAMETERS, ReferenceConfig
from evogait.gait.trajectory import initial_markers, max_foot_lift_m
from evogait.sim.env import EnvConfig
from evogait.sim.robot import get_robot
from evogait.sim.terrain import DEFAULT_H_READING, L1_M, get_terrain


@dataclass(frozen=True)
class Group:
    """One row of Table 3."""

    observation_dim: int
    """37 (partial) or 49 (full) observation."""
    reference_update: str | None
    """None for a fixed reference; else the optimizer: ``ga``, ``uniform`` or ``normal``."""
    description: str


GROUPS: dict[int, Group] = {
    0: Group(37, None, "37-D observation, fixed reference"),
    1: Group(49, None, "49-D observation, fixed reference"),
    2: Group(49, "ga", "49-D observation, reference optimized by the genetic algorithm"),
    3: Group(49, "uniform", "49-D observation, reference updated by uniform sampling"),
    4: Group(49, "normal", "49-D observation, reference updated by normal sampling"),
    5: Group(37, "ga", "37-D observation, reference optimized by the genetic algorithm"),
}
"""Table 3. All groups use SAC; Table 5 runs group 2 with DDPG and TD3 too."""

ALGORITHMS = ("sac", "td3", "ddpg")


@dataclass(frozen=True)
class Profile:
    """How long and how large a run is; ``paper`` is the paper's protocol exactly."""

    total_steps: int
    """RL training steps N_max (reference-update episodes are not counted)."""
    learning_starts: int
    """Random-action steps before the first gradient step (Table 4: 10,000)."""
    first_update_step: int
    """Training step of the first reference update (§4.3: 10,000)."""
    update_every_steps: int
    """N_updateRAG: after the first, an update at every multiple of this (§4.3: 50,000)."""
    ec_generations: int
    """N_EC_episode: optimizer generations per update (§4.3: 10)."""
    ec_candidates: int
    """N: candidates per generation (§4.3: 40)."""
    ec_steps_range: tuple[int, int]
    """Shortest and longest fitness episode N_EC_step (Algorithm 2), in control steps; within
    it the length follows the terrain and V_d (``fitness_episode_steps``)."""
    episode_steps: int
    """Truncation length of a training episode."""
    batch_size: int
    buffer_size: int
    hidden_units: int
    """Units in each of the two hidden layers (Table 4: 256)."""
    checkpoint_every_steps: int
    """Training steps between checkpoints (a killed run loses at most this much)."""

    def update_steps(self) -> list[int]:
        """§4.3: the first update at ``first_update_step``, "then updated again every 50,000
        steps": at every multiple of ``update_every_steps`` after it (10k, 50k, 100k, …)."""
        later = range(self.update_every_steps, self.total_steps, self.update_every_steps)
        return [self.first_update_step, *(s for s in later if s > self.first_update_step)]


PROFILES: dict[str, Profile] = {
    "paper": Profile(
        total_steps=1_000_000,
        learning_starts=10_000,
        first_update_step=10_000,
        update_every_steps=50_000,
        ec_generations=10,
        ec_candidates=40,
        ec_steps_range=(200, 500),
        episode_steps=500,
        batch_size=256,
        buffer_size=1_000_000,
        hidden_units=256,
        checkpoint_every_steps=25_000,
    ),
    # The paper's protocol scaled to 15 % of the steps, so that one run takes a few hours on one
    # core of a 2-core machine: the first update and the update interval scaled alike, a quarter
    # of the optimizer's evaluations, fitness episodes as long as the paper's.
    "quick": Profile(
        total_steps=150_000,
        learning_starts=5_000,
        first_update_step=5_000,
        update_every_steps=25_000,
        ec_generations=5,
        ec_candidates=20,
        ec_steps_range=(200, 500),
        episode_steps=500,
        batch_size=256,
        buffer_size=1_000_000,
        hidden_units=256,
        checkpoint_every_steps=5_000,
    ),
    # Seconds: exercises every code path (updates, checkpoints, resume). Never a result.
    "smoke": Profile(
        total_steps=300,
        learning_starts=50,
        first_update_step=100,
        update_every_steps=100,
        ec_generations=2,
        ec_candidates=5,
        ec_steps_range=(15, 15),
        episode_steps=60,
        batch_size=32,
        buffer_size=5_000,
        hidden_units=32,
        checkpoint_every_steps=100,
    ),
}


@dataclass(frozen=True)
class SacSettings:
    """Table 4 (the DDPG and TD3 of Table 5 share the networks and the shared settings)."""

    learning_rate: float = 3e-4
    ent_coef: float = 0.2
    """Temperature α, fixed."""
    gamma: float = 0.99
    tau: float = 0.005
    """Target-network averaging (not in Table 4; stable-baselines3's default)."""
    activation: str = "tanh"
    train_freq: int = 1
    gradient_steps: int = 1
    deterministic_exploration_std: float = 0.1
    """Gaussian action noise of DDPG and TD3 (Table 5), in units of the action range."""


SELECTION_RULES = ("paired", "paper")
"""How a reference update accepts a candidate (``UpdateSettings.selection``)."""


@dataclass(frozen=True)
class UpdateSettings:
    """How a reference update evaluates and accepts candidates (Algorithm 1 and Algorithm 2).

    ``paper``: the rule as printed. Each fitness is one episode with the frozen policy's
    exploration noise from the default start; the best candidate replaces the reference when it
    beats one baseline episode of the current reference.

    ``paired`` (default): fitness episodes use the frozen policy's deterministic action and
    common random numbers (every candidate of a generation, and the baseline, start from the
    same seeded start state). After the last generation the ``reevaluated_candidates`` best
    distinct candidates of it and the current reference are evaluated again from
    ``reevaluation_starts`` fresh shared start states; the candidate with the best mean is
    accepted only if it beats the current reference from every one of those starts (a paired
    sign test: with 4 starts one candidate no better than the reference passes with probability
    1/16; the best of 3 picked on the same starts, about 13 %, at most 3/16). Every transition
    goes into the replay buffer.
    """

    method: str
    """``ga``, ``uniform`` or ``normal`` (the group's optimizer)."""
    optimizer: dict[str, Any]
    """Settings of the method's optimizer (``evolution.GAConfig`` etc.) as a dict."""
    fitness_steps: int
    """N_EC_step: length of a fitness episode [control steps]."""
    bounds: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    """(lower, upper) of the search space over v_a (``marker_offset_bounds``)."""
    selection: str = "paired"
    fitness_start_noise_rad: float = 0.05
    """``paired``: uniform noise on each joint of the standing pose at a fitness episode's start,
    from one seed per update for the baseline and the search (the start state its candidates
    share) and fresh seeds for the re-evaluation (``ReferenceUpdater.start_seed``)."""
    reevaluated_candidates: int = 3
    reevaluation_starts: int = 4

    def make_optimizer(self, seed: int, initial: np.ndarray | None = None):
        """The optimizer these settings describe, seeded."""
        bounds = None
        if self.bounds is not None:
            bounds = (np.array(self.bounds[0]), np.array(self.bounds[1]))
        return make_optimizer(
            self.method, NUM_MARKER_PARAMETERS, seed, initial, bounds, **self.optimizer
        )

    def __post_init__(self):
        if self.selection not in SELECTION_RULES:
            raise ValueError(
                f"unknown selection {self.selection!r}; choose one of {SELECTION_RULES}"
            )
        self.make_optimizer(seed=0)  # validates the settings
        for name in ("fitness_steps", "reevaluated_candidates", "reevaluation_starts"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be at least 1, got {getattr(self, name)}")


MAX_SEED = 2**32 - 1
"""Largest seed numpy and stable-baselines3 accept."""
MAX_DESIRED_SPEED_M_S = 5.0
"""Largest V_d a run accepts (the paper's fastest is 2.5 m/s)."""
MAX_AGENTS = 64
"""§4.7 used 10 agents; more than a machine has cores only time-slices them."""


ASSESSMENT_MARGIN_M = 0.4
"""Distance beyond a terrain feature that the whole body needs to have crossed it (about the
body's length, 0.38 m)."""
FITNESS_SPEED_MARGIN = 1.25
"""Fitness episodes last this much longer than walking the distance at V_d would take (the
robot walks below V_d on slopes and stairs)."""


def fitness_episode_steps(
    terrain: str,
    desired_speed_m_s: float,
    schedule: Profile,
    control_period_s: float,
    startup_s: float,
) -> int:
    """N_EC_step for a terrain (Algorithm 2): long enough that a candidate walking at V_d meets
    the terrain's first ascent and first descent (or its first feature, for a terrain that has
    no descent) with the whole body after the reference's start-up, within the profile's
    ``ec_steps_range``."""
    features = get_terrain(terrain).features()
    descents = [f for f in features if f.kind in ("step_down", "slope_down")]
    if descents:
        distance = descents[0].x_end_m
        # a flight of stairs: all of its risers
        distance = max([f.x_end_m for f in descents if f.x_start_m - distance < L1_M] + [distance])
    elif features:
        distance = min(features[0].x_end_m, features[0].x_start_m + L1_M)
    else:
        distance = -ASSESSMENT_MARGIN_M
    seconds = FITNESS_SPEED_MARGIN * (distance + ASSESSMENT_MARGIN_M) / desired_speed_m_s
    steps = math.ceil((startup_s + seconds) / control_period_s)
    low, high = schedule.ec_steps_range
    return int(min(max(steps, low), high))


def marker_offset_bounds(
    reference: ReferenceConfig, robot: str
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The GA's search space: each marker may move ±``2·sl`` along x and, along z, from 5 cm
    below its φ0 height up to the highest point the leg reaches straight above its standing
    foot (knee at its limit), so a higher swing is reachable and no candidate wastes its
    evaluation on a target the inverse kinematics would clamp."""
    markers = initial_markers(reference.trajectory)
    reach = max_foot_lift_m(get_robot(robot))
    dx = 2 * reference.trajectory.step_length_m
    lower, upper = [], []
    for _, z in markers:
        lower += [-dx, -MARKER_DROP_M]
        upper += [dx, round(float(reach - z), 6)]
    return tuple(lower), tuple(upper)


MARKER_DROP_M = 0.05
"""How far below its φ0 height the GA may move a marker."""


SETUP_VERSION = 4
"""The study's set-up: what this code computes for a configuration. 3: a fall is judged above
the lowest terrain under the trunk, every fitness episode sums N_EC_step rewards, R_b reads the
tilt. 4: every terrain is 40 m wide and its height is the plane's beyond its side edges. Runs
of earlier set-ups are in ``results/archive/setup-<n>/``."""


@dataclass(frozen=True)
class RunConfig:
    """Everything one training run depends on; written as ``config.json`` into the run.

    The choices are the group, terrain, seed, profile, algorithm, V_d and pushes; ``schedule``,
    ``env`` and ``update`` are resolved from them when left out, and when given they must agree
    with them (a run id can never describe another experiment than the one it ran).
    """

    group: int
    terrain: str
    seed: int
    profile: str
    algorithm: str = "sac"
    desired_speed_m_s: float = 0.5
    """V_d of the reward."""
    pushes: bool = False
    """§4.6's external pushes during training."""
    schedule: Profile = None  # type: ignore[assignment]  # resolved in __post_init__
    sac: SacSettings = field(default_factory=SacSettings)
    env: EnvConfig = None  # type: ignore[assignment]  # resolved in __post_init__
    reference: ReferenceConfig = field(default_factory=ReferenceConfig)
    update: UpdateSettings | None = None
    """How the reference is updated; None for the groups with a fixed reference."""
    torch_threads: int = 1
    """CPU threads for torch; 1 lets two runs share a 2-core machine."""
    agents: int = 1
    """§4.7's synchronous parallel agents (``parallel``): each steps its own environment, and
    every gradient step averages their gradients. The schedule's steps count across agents."""
    setup: int = SETUP_VERSION
    """The set-up the run was made under; only this code's own can be trained or read."""
    h_reading: str = DEFAULT_H_READING
    """How Fig. 4's h is read for the stairs (``terrain.H_READINGS``): one riser, or a flight."""

    def __post_init__(self):
        if self.setup != SETUP_VERSION:
            raise ValueError(
                f"this run was made under set-up {self.setup!r}; this code computes set-up "
                f"{SETUP_VERSION} (runs of earlier set-ups are in results/archive/setup-<n>/; "
                "check out a commit of their set-up to work with them)"
            )
        if self.group not in GROUPS:
            raise ValueError(f"unknown group {self.group!r}; choose one of {sorted(GROUPS)}")
        if self.algorithm not in ALGORITHMS:
            raise ValueError(f"unknown algorithm {self.algorithm!r}; choose one of {ALGORITHMS}")
        if self.profile not in PROFILES:
            raise ValueError(f"unknown profile {self.profile!r}; choose one of {sorted(PROFILES)}")
        if (
            isinstance(self.seed, bool)
            or not isinstance(self.seed, int)
            or not 0 <= self.seed <= MAX_SEED
        ):
            raise ValueError(f"seed must be an integer in [0, {MAX_SEED}], got {self.seed!r}")
        speed = self.desired_speed_m_s
        if not (math.isfinite(speed) and 0 < speed <= MAX_DESIRED_SPEED_M_S):
            raise ValueError(
                f"desired_speed_m_s must be a number in (0, {MAX_DESIRED_SPEED_M_S}] m/s, "
                f"got {speed!r}"
            )
        self._check_agents()
        schedule = PROFILES[self.profile]
        if self.schedule is None:
            object.__setattr__(self, "schedule", schedule)
        elif self.schedule != schedule:
            raise ValueError(f"schedule does not match profile {self.profile!r}: {self.schedule}")
        if self.env is None:
            object.__setattr__(self, "env", self._resolved_env())
        else:
            self._check_env(self.env)
        update = self._resolved_update()
        if self.update is None:
            object.__setattr__(self, "update", update)
        elif update is None:
            raise ValueError(f"group {self.group} has a fixed reference: update must be None")
        elif self.update.method != update.method:
            raise ValueError(
                f"update method {self.update.method!r} is not group {self.group}'s "
                f"{update.method!r}"
            )

    def _check_agents(self) -> None:
        n = self.agents
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_AGENTS:
            raise ValueError(f"agents must be an integer in [1, {MAX_AGENTS}], got {n!r}")
        if n > 1 and self.algorithm != "sac":
            raise ValueError(f"parallel agents average SAC's gradients; {self.algorithm} has none")
        p = PROFILES[self.profile]
        steps = {
            "total_steps": p.total_steps,
            "learning_starts": p.learning_starts,
            "checkpoint_every_steps": p.checkpoint_every_steps,
            **{f"update step {s}": s for s in p.update_steps()},
        }
        uneven = [name for name, value in steps.items() if value % n]
        if uneven:
            valid = [k for k in range(1, MAX_AGENTS + 1) if all(v % k == 0 for v in steps.values())]
            raise ValueError(
                f"{n} agents cannot share profile {self.profile!r}'s steps evenly "
                f"({', '.join(uneven)} not a multiple of {n}); choose agents among {valid}"
            )

    def _resolved_env(self) -> EnvConfig:
        return EnvConfig(
            terrain=self.terrain,
            observation_dim=self.group_spec.observation_dim,
            episode_steps=PROFILES[self.profile].episode_steps,
            desired_speed_m_s=float(self.desired_speed_m_s),
            pushes=bool(self.pushes),
            h_reading=self.h_reading,
        )

    def _check_env(self, env: EnvConfig) -> None:
        expected = self._resolved_env()
        names = ("terrain", "observation_dim", "episode_steps", "desired_speed_m_s", "pushes")
        for name in (*names, "h_reading"):
            if getattr(env, name) != getattr(expected, name):
                raise ValueError(
                    f"env.{name} = {getattr(env, name)!r} contradicts the run's "
                    f"{getattr(expected, name)!r} (from its group, terrain, profile, V_d, pushes, "
                    "h reading)"
                )

    def _resolved_update(self) -> UpdateSettings | None:
        method = self.group_spec.reference_update
        if method is None:
            return None
        schedule = PROFILES[self.profile]
        return UpdateSettings(
            method=method,
            optimizer=asdict(OPTIMIZERS[method][1](population_size=schedule.ec_candidates)),
            fitness_steps=fitness_episode_steps(
                self.terrain,
                self.desired_speed_m_s,
                schedule,
                self.env.control_period_s,
                self.reference.startup_s,
            ),
            bounds=marker_offset_bounds(self.reference, self.env.robot),
        )

    @property
    def group_spec(self) -> Group:
        return GROUPS[self.group]

    def to_dict(self) -> dict[str, Any]:
        """The resolved configuration; ``agents`` only when there are several and ``h_reading``
        only when it is not the default, so that the runs made before either existed keep their
        ids."""
        data = asdict(self)
        data["env"] = self.env.to_dict()
        if self.agents == 1:
            del data["agents"]
        if self.h_reading == DEFAULT_H_READING:
            del data["h_reading"]
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RunConfig:
        """Inverse of ``to_dict``; unknown or missing keys are errors that name them."""
        if "setup" not in data:
            raise ValueError(
                "this run's configuration names no set-up: it was made under set-up 2 or "
                f"earlier, and this code computes set-up {SETUP_VERSION} (runs of earlier "
                "set-ups are in results/archive/setup-<n>/)"
            )
        check_fields(cls, data)
        check_fields(Profile, data["schedule"])
        check_fields(SacSettings, data["sac"])
        update = data.get("update")
        if update is not None:
            check_fields(UpdateSettings, update)
            if update.get("bounds") is not None:
                update = {**update, "bounds": tuple(tuple(b) for b in update["bounds"])}
        schedule = {**data["schedule"], "ec_steps_range": tuple(data["schedule"]["ec_steps_range"])}
        return cls(
            **{
                **data,
                "schedule": Profile(**schedule),
                "sac": SacSettings(**data["sac"]),
                "env": EnvConfig.from_dict(data["env"]),
                "reference": ReferenceConfig.from_dict(data["reference"]),
                "update": None if update is None else UpdateSettings(**update),
            }
        )

    @property
    def run_id(self) -> str:
        """``g<group>-<terrain>-<algorithm>[-v<V_d>][-push][-a<N>][-h<reading>]-s<seed>-<profile>-
        <hash>``: V_d, pushes, parallel agents and the h reading appear when they differ from
        0.5 m/s, off, 1 and ``riser``; the hash is of the whole resolved configuration."""
        blob = json.dumps(self.to_dict(), sort_keys=True).encode()
        digest = hashlib.sha256(blob).hexdigest()[:8]
        tags = [f"g{self.group}", self.terrain, self.algorithm]
        if self.desired_speed_m_s != EnvConfig().desired_speed_m_s:
            tags.append(f"v{self.desired_speed_m_s:g}")
        if self.pushes:
            tags.append("push")
        if self.agents > 1:
            tags.append(f"a{self.agents}")
        if self.h_reading != DEFAULT_H_READING:
            tags.append(f"h{self.h_reading}")
        return "-".join([*tags, f"s{self.seed}", self.profile, digest])


_RUN_ID = re.compile(
    r"^g(?P<group>\d+)-(?P<terrain>[a-z0-9_]+)-(?P<algorithm>[a-z0-9]+)"
    r"(?:-v(?P<speed>\d+(?:\.\d+)?))?(?P<push>-push)?(?:-a(?P<agents>\d+))?"
    r"(?:-h(?P<h_reading>[a-z]+))?-s(?P<seed>\d+)-(?P<profile>[a-z]+)-[0-9a-f]{8}$"
)


@dataclass(frozen=True)
class RunIdParts:
    """What a run id (``RunConfig.run_id``) says of its run."""

    group: int
    terrain: str
    algorithm: str
    desired_speed_m_s: float
    pushes: bool
    agents: int
    h_reading: str
    seed: int
    profile: str

    def variations(self) -> set[str]:
        """The choices in which the run departs from the Fig. 5 set-up (SAC at the default V_d,
        no pushes, one agent, h read as one riser): a subset of ``"algorithm"``, ``"speed"``,
        ``"pushes"``, ``"agents"`` and ``"h_reading"``."""
        departs = {
            "algorithm": self.algorithm != "sac",
            "speed": self.desired_speed_m_s != EnvConfig().desired_speed_m_s,
            "pushes": self.pushes,
            "agents": self.agents != 1,
            "h_reading": self.h_reading != DEFAULT_H_READING,
        }
        return {name for name, differs in departs.items() if differs}


def parse_run_id(run_id: str) -> RunIdParts | None:
    """The parts of a run id, or None when ``run_id`` is not one."""
    match = _RUN_ID.match(run_id)
    if match is None:
        return None
    speed = match["speed"]
    return RunIdParts(
        group=int(match["group"]),
        terrain=match["terrain"],
        algorithm=match["algorithm"],
        desired_speed_m_s=float(speed) if speed else EnvConfig().desired_speed_m_s,
        pushes=bool(match["push"]),
        agents=int(match["agents"] or 1),
        h_reading=match["h_reading"] or DEFAULT_H_READING,
        seed=int(match["seed"]),
        profile=match["profile"],
    )


def make_run_config(
    group: int,
    terrain: str,
    seed: int,
    profile: str,
    algorithm: str = "sac",
    desired_speed_m_s: float = 0.5,
    pushes: bool = False,
    selection: str = "paired",
    agents: int = 1,
    h_reading: str = DEFAULT_H_READING,
) -> RunConfig:
    """Resolve a run of the study from its choices (the paper-literal selection rule on
    request: ``selection="paper"``; §4.7's parallel agents with ``agents > 1``; Fig. 4's h read
    as a flight's rise with ``h_reading="flight"``)."""
    config = RunConfig(
        group,
        terrain,
        seed,
        profile,
        algorithm,
        desired_speed_m_s,
        pushes,
        agents=agents,
        h_reading=h_reading,
    )
    if selection != "paired" and config.update is not None:
        config = replace(config, update=replace(config.update, selection=selection))
    elif selection not in SELECTION_RULES:
        raise ValueError(f"unknown selection {selection!r}; choose one of {SELECTION_RULES}")
    return config
