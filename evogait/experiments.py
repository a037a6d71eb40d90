"""Table 3's groups, the profiles (paper / quick / smoke) and the resolved run configuration.

A run is fully described by a ``RunConfig``: the group, the terrain, the seed, the profile and
every number the profile implies. Its id is readable and ends in a hash of the whole resolved
configuration, so two runs share an id exactly when they would compute the same thing.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import MISSING, asdict, dataclass, field, fields
from typing import Any

from .env import EnvConfig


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
    """N_updateRAG: training steps between reference updates (§4.3: 50,000)."""
    ec_generations: int
    """N_EC_episode: optimizer generations per update (§4.3: 10)."""
    ec_candidates: int
    """N: candidates per generation (§4.3: 40)."""
    ec_steps: int
    """N_EC_step: length of one fitness episode (Algorithm 2), in control steps."""
    episode_steps: int
    """Truncation length of a training episode."""
    batch_size: int
    buffer_size: int
    hidden_units: int
    """Units in each of the two hidden layers (Table 4: 256)."""
    checkpoint_every_steps: int
    """Training steps between checkpoints (a killed run loses at most this much)."""


PROFILES: dict[str, Profile] = {
    "paper": Profile(
        total_steps=1_000_000,
        learning_starts=10_000,
        first_update_step=10_000,
        update_every_steps=50_000,
        ec_generations=10,
        ec_candidates=40,
        ec_steps=200,
        episode_steps=500,
        batch_size=256,
        buffer_size=1_000_000,
        hidden_units=256,
        checkpoint_every_steps=25_000,
    ),
    # The paper's protocol scaled so one run takes about 2 hours on one core of a 2-core machine
    # (SB3 SAC with Table 4's networks runs at ~30 updates/s there): 15% of the steps; the first
    # update and the update interval scaled alike; a quarter of the optimizer's evaluations.
    "quick": Profile(
        total_steps=150_000,
        learning_starts=5_000,
        first_update_step=5_000,
        update_every_steps=25_000,
        ec_generations=5,
        ec_candidates=20,
        ec_steps=200,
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
        ec_steps=15,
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


@dataclass(frozen=True)
class RunConfig:
    """Everything one training run depends on; written as ``config.json`` into the run."""

    group: int
    terrain: str
    seed: int
    profile: str
    algorithm: str = "sac"
    schedule: Profile = field(default_factory=lambda: PROFILES["smoke"])
    sac: SacSettings = field(default_factory=SacSettings)
    env: EnvConfig = field(default_factory=EnvConfig)
    torch_threads: int = 1
    """CPU threads for torch; 1 lets two runs share a 2-core machine."""

    def __post_init__(self):
        if self.group not in GROUPS:
            raise ValueError(f"unknown group {self.group!r}; choose one of {sorted(GROUPS)}")
        if self.algorithm not in ALGORITHMS:
            raise ValueError(f"unknown algorithm {self.algorithm!r}; choose one of {ALGORITHMS}")
        if self.profile not in PROFILES:
            raise ValueError(f"unknown profile {self.profile!r}; choose one of {sorted(PROFILES)}")

    @property
    def group_spec(self) -> Group:
        return GROUPS[self.group]

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RunConfig:
        """Inverse of ``to_dict``; unknown or missing keys are errors that name them."""
        _check_keys(cls, data)
        _check_keys(Profile, data["schedule"])
        _check_keys(SacSettings, data["sac"])
        return cls(
            **{
                **data,
                "schedule": Profile(**data["schedule"]),
                "sac": SacSettings(**data["sac"]),
                "env": EnvConfig.from_dict(data["env"]),
            }
        )

    @property
    def run_id(self) -> str:
        """``g<group>-<terrain>-<algorithm>-s<seed>-<profile>-<hash of the resolved config>``."""
        blob = json.dumps(self.to_dict(), sort_keys=True).encode()
        digest = hashlib.sha256(blob).hexdigest()[:8]
        return f"g{self.group}-{self.terrain}-{self.algorithm}-s{self.seed}-{self.profile}-{digest}"


def _check_keys(cls, data: dict[str, Any]) -> None:
    names = {f.name for f in fields(cls)}
    unknown = set(data) - names
    missing = {
        f.name
        for f in fields(cls)
        if f.name not in data and f.default is MISSING and f.default_factory is MISSING
    }
    if unknown or missing:
        raise ValueError(
            f"malformed {cls.__name__}: unknown keys {sorted(unknown)}, missing {sorted(missing)}"
        )


def make_run_config(
    group: int,
    terrain: str,
    seed: int,
    profile: str,
    algorithm: str = "sac",
    **env_overrides: Any,
) -> RunConfig:
    """Resolve a run: the group's observation, the profile's schedule, the terrain, any
    environment overrides (``desired_speed_m_s``, ``pushes``)."""
    if profile not in PROFILES:
        raise ValueError(f"unknown profile {profile!r}; choose one of {sorted(PROFILES)}")
    if group not in GROUPS:
        raise ValueError(f"unknown group {group!r}; choose one of {sorted(GROUPS)}")
    schedule = PROFILES[profile]
    env = EnvConfig.from_dict(
        {
            "terrain": terrain,
            "observation_dim": GROUPS[group].observation_dim,
            "episode_steps": schedule.episode_steps,
            **env_overrides,
        }
    )
    return RunConfig(
        group=group,
        terrain=terrain,
        seed=seed,
        profile=profile,
        algorithm=algorithm,
        schedule=schedule,
        env=env,
    )


FIG5_TERRAINS = (
    "flat",
    "slope_15",
    "slope_20",
    "up_downslope",
    "up_downstairs",
    "upslope_downstairs",
    "upstairs_downslope",
)
"""The terrains of Fig. 5(a): basic slopes and the combined terrains of Fig. 4(b)."""
UPDATE_RULE_TERRAINS = ("flat", "up_downslope")
"""§4.4 compares the update rules (groups 2, 3, 4) on these two terrains."""
SPEED_TRACKING_SPEEDS_M_S = (0.5, 1.5, 2.5)
"""§4.6's desired speeds."""
WALKING_TERRAINS = ("flat", "upslope_downstairs")
"""§4.6 evaluates walking (Fig. 6) on these terrains."""


def study_grid(profile: str, seeds: tuple[int, ...] = (0,)) -> list[RunConfig]:
    """Every run the study needs, per seed: groups 0, 1, 2, 5 on the Fig. 5 terrains (Fig. 5b-e,
    Fig. 8-9, Fig. 11), groups 3 and 4 on the update-rule terrains (Fig. 5f), DDPG and TD3 in
    group 2 on flat ground (Table 5), group 2 at 1.5 and 2.5 m/s and with pushes (Fig. 6b-g)."""
    runs: list[RunConfig] = []
    for seed in seeds:
        runs += [make_run_config(g, t, seed, profile) for g in (0, 1, 2, 5) for t in FIG5_TERRAINS]
        runs += [make_run_config(g, t, seed, profile) for g in (3, 4) for t in UPDATE_RULE_TERRAINS]
        runs += [make_run_config(2, "flat", seed, profile, a) for a in ("ddpg", "td3")]
        runs += [
            make_run_config(2, "flat", seed, profile, desired_speed_m_s=v)
            for v in SPEED_TRACKING_SPEEDS_M_S[1:]
        ]
        runs.append(make_run_config(2, "flat", seed, profile, pushes=True))
    return runs
