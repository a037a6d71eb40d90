"""The Gymnasium environment of §3 and §4.1: observation, residual action (Eq. (10)), PD (Eq. (11)).

One control step lasts 0.02 s (the paper's 2 s = 100 steps) and is simulated as ``substeps``
PyBullet steps, with the PD law applied at every substep in torque mode and clipped to the motor
limit. The policy's action a ∈ [−1, 1]¹² is scaled to joint increments Δq = a·action_scale_rad
and added to the reference q_ref (Eq. (10)); the reference is any object with the ``ReferenceGait``
interface (a fixed standing pose by default), so the reference generator plugs in from outside.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

from evogait.fields import check_fields, from_fields
from evogait.sim._pybullet import connect_direct, pybullet
from evogait.sim.rewards import RewardShape, RewardWeights, StepMeasurements, weighted_reward_terms
from evogait.sim.robot import LEG_NAMES, NUM_JOINTS, RobotSpec, get_robot
from evogait.sim.terrain import DEFAULT_H_READING, FRICTION, Terrain, get_terrain

GRAVITY_M_S2 = 9.81
OBSERVATION_DIMS = (37, 49)
"""Partial (37-D) and full (49-D) observation of §4.2."""


class ReferenceGait(Protocol):
    """What the environment asks of a reference: joint targets and stance feet over time."""

    def reset(self) -> None:
        """Return to the start of the gait (called at every episode reset)."""

    def advance(self, dt_s: float) -> None:
        """Move the gait forward by one control period."""

    def joint_targets(self) -> np.ndarray:
        """The 12 reference joint angles q_ref [rad] now, in joint order."""

    def stance(self) -> np.ndarray:
        """Which of the four feet the reference has on the ground now (C_d of R_c)."""


class StandingReference:
    """The default reference: the standing pose of Table 2, all four feet down."""

    def __init__(self, robot: RobotSpec):
        self._pose = robot.standing_pose_rad

    def reset(self) -> None:
        pass

    def advance(self, dt_s: float) -> None:
        pass

    def joint_targets(self) -> np.ndarray:
        return self._pose.copy()

    def stance(self) -> np.ndarray:
        return np.ones(len(LEG_NAMES), dtype=bool)


PUSH_DIRECTIONS = ("any", "lateral")
"""Where a push points: any horizontal direction (§4.6), or straight across the robot (±y)."""


@dataclass(frozen=True)
class Variation:
    """Conditions beyond those a policy trains under, for walking tests outside them (the
    robustness map); every field at its default is the training condition, and each has a
    validated range (``VARIATION_RANGES``)."""

    ground_friction: float = FRICTION
    """Lateral friction coefficient of every terrain surface (the feet keep theirs, 1.0)."""
    base_mass_scale: float = 1.0
    """The trunk's mass and inertia × this (the observation still divides contact forces by the
    nominal weight, as a robot that does not know its load would)."""
    torque_limit_scale: float = 1.0
    """The motors' torque limit (Table 2's 33.5 N·m) × this."""
    pd_gain_scale: float = 1.0
    """Both PD gains of Eq. (11), kp and kd, × this."""
    riser_m: float | None = None
    """Every riser (and a combined terrain's slope, two risers per l1) at this height instead of
    the h reading's (``terrain.RISER_RANGE_M``)."""
    push_direction: str = "any"
    """``PUSH_DIRECTIONS``: where §4.6's pushes point."""

    def __post_init__(self):
        for name, (low, high) in VARIATION_RANGES.items():
            value = getattr(self, name)
            if not (isinstance(value, int | float) and low <= value <= high):
                raise ValueError(f"{name} must be in [{low}, {high}], got {value!r}")
        if self.push_direction not in PUSH_DIRECTIONS:
            raise ValueError(
                f"unknown push_direction {self.push_direction!r}; choose one of {PUSH_DIRECTIONS}"
            )


VARIATION_RANGES = {
    "ground_friction": (0.1, 2.0),
    "base_mass_scale": (0.5, 1.5),
    "torque_limit_scale": (0.3, 1.5),
    "pd_gain_scale": (0.5, 1.5),
}
"""The validated range of each numeric ``Variation`` (``riser_m``'s: ``terrain.RISER_RANGE_M``)."""


@dataclass(frozen=True)
class EnvConfig:
    """Everything that defines the environment; written into every run."""

    robot: str = "go1"
    """Body from ``robot.ROBOTS``: the Table 2 GO1-like robot or the A1."""
    terrain: str = "flat"
    """Terrain from ``terrain.CATALOGUE`` (or ``slope_<degrees>``)."""
    h_reading: str = DEFAULT_H_READING
    """How Fig. 4's h is read for the stairs and combined slopes (``terrain.H_READINGS``)."""
    observation_dim: int = 49
    """49 (full) or 37 (partial: without foot positions), §4.2."""
    desired_speed_m_s: float = 0.5
    """V_d of the reward."""
    control_period_s: float = 0.02
    """One policy step (the paper: 2 s = 100 steps)."""
    substeps: int = 10
    """Simulator steps per control step (2 ms each: explicit PD with kd = 3 on a light shank
    needs a step below 2·I/kd ≈ 3.5 ms to stay stable)."""
    episode_steps: int = 500
    """Truncation length: 10 s."""
    action_scale_rad: float = 0.3
    """Joint increment for a policy action of 1 (the predecessor's 0.3 rad)."""
    spawn_clearance_m: float = 0.01
    """Extra height over Table 2's 0.26 m at spawn, so the feet start just above the ground."""
    initial_joint_noise_rad: float = 0.0
    """Uniform noise added to each joint of the standing pose at reset (evaluation episodes
    use it to differ from one another; training starts from the exact pose)."""
    max_tilt_rad: float = math.radians(60.0)
    """Roll or pitch beyond this ends the episode (a fall, reason ``tilt``)."""
    min_base_height_m: float = 0.12
    """Base closer than this to the lowest terrain under the trunk ends the episode (fall)."""
    pushes: bool = False
    """Apply §4.6's external pushes: on during [1, 2) s, [3, 4) s, …"""
    push_force_range_n: tuple[float, float] = (20.0, 50.0)
    """Push magnitude, uniform in this range, drawn anew for each push."""
    push_period_s: float = 2.0
    """A push starts every period and lasts half of it (1 s on, 1 s off)."""
    reward_weights: RewardWeights = field(default_factory=RewardWeights)
    reward_shape: RewardShape = field(default_factory=RewardShape)
    variation: Variation = field(default_factory=Variation)
    """Conditions outside training (walking tests only); the default is the training's."""

    def __post_init__(self):
        if self.observation_dim not in OBSERVATION_DIMS:
            raise ValueError(
                f"observation_dim must be one of {OBSERVATION_DIMS}, got {self.observation_dim}"
            )
        get_robot(self.robot)
        self.terrain_profile()
        for name in ("control_period_s", "substeps", "episode_steps", "action_scale_rad"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        low, high = self.push_force_range_n
        if not 0 <= low <= high:
            raise ValueError(f"push_force_range_n must satisfy 0 <= low <= high, got {low, high}")

    @property
    def substep_s(self) -> float:
        return self.control_period_s / self.substeps

    def to_dict(self) -> dict[str, Any]:
        """The fields; ``h_reading`` and ``variation`` only when they are not the default, so
        that the runs made before they existed keep their ids."""
        data = asdict(self)
        if self.h_reading == DEFAULT_H_READING:
            del data["h_reading"]
        if self.variation == Variation():
            del data["variation"]
        return data

    def terrain_profile(self) -> Terrain:
        """The terrain walked on: ``terrain`` built under ``h_reading``, with the variation's
        risers where it sets them."""
        return get_terrain(self.terrain, self.h_reading, self.variation.riser_m)

    def varied(self, **changes: Any) -> EnvConfig:
        """This configuration with ``changes`` applied, each a field of ``EnvConfig`` or of its
        ``Variation`` by name (validated as they are); an unknown name lists both kinds."""
        own = set(self.__dataclass_fields__) - {"variation"}
        varied = set(Variation.__dataclass_fields__)
        unknown = set(changes) - own - varied
        if unknown:
            raise ValueError(
                f"unknown conditions {sorted(unknown)}; EnvConfig fields: {sorted(own)}; "
                f"Variation fields: {sorted(varied)}"
            )
        variation = replace(self.variation, **{k: v for k, v in changes.items() if k in varied})
        return replace(self, variation=variation, **{k: v for k, v in changes.items() if k in own})

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> EnvConfig:
        """Inverse of ``to_dict``; unknown or missing keys are errors that name them."""
        check_fields(cls, data)
        data = dict(data)
        data["reward_weights"] = from_fields(RewardWeights, data.get("reward_weights", {}))
        data["reward_shape"] = from_fields(RewardShape, data.get("reward_shape", {}))
        data["variation"] = from_fields(Variation, data.get("variation", {}))
        if "push_force_range_n" in data:
            data["push_force_range_n"] = tuple(data["push_force_range_n"])
        return cls(**data)


OBSERVATION_LAYOUT: tuple[tuple[str, int, float], ...] = (
    ("base_linear_velocity", 3, 1.0),
    ("joint_velocities", 12, 0.05),
    ("roll_pitch_yaw", 3, 1.0),
    ("roll_pitch_yaw_rates", 3, 0.25),
    ("foot_contacts", 4, 1.0),
    ("foot_contact_forces", 12, 1.0),
    ("foot_positions", 12, 3.0),
)
"""(name, size, scale) of each block of §3's observation, in order. Units before scaling:
m/s in the base frame; rad/s; rad; rad/s (body-frame angular velocity); 0/1; N in the base frame
divided by the robot's weight m·g; m in the base frame. The 37-D observation drops the last
block."""
OBSERVATION_CLIP = 10.0


@dataclass
class _SimState:
    """Readings of one control step, shared by observation, reward and termination."""

    base_position: np.ndarray
    base_rotation: np.ndarray  # 3×3, base → world
    roll_pitch_yaw: np.ndarray
    linear_velocity_world: np.ndarray
    angular_velocity_world: np.ndarray
    joint_positions: np.ndarray
    joint_velocities: np.ndarray
    foot_positions_world: np.ndarray
    foot_velocities_world: np.ndarray
    contacts: np.ndarray
    contact_forces_world: np.ndarray
    unexpected_contacts: int


class QuadrupedEnv(gym.Env):
    """A quadruped on a terrain learning joint increments over a reference gait (§3)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        config: EnvConfig | None = None,
        reference: ReferenceGait | None = None,
        render_mode: str | None = None,
        **overrides: Any,
    ):
        """``overrides`` are ``EnvConfig`` fields applied over ``config`` (as
        ``gym.make("evogait/Quadruped-v0", terrain="up_downstairs")`` passes them); an unknown
        one is an error that names the fields."""
        config = config or EnvConfig()
        if overrides:
            config = EnvConfig.from_dict({**asdict(config), **overrides})
        self.config = config
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.robot: RobotSpec = get_robot(self.config.robot)
        variation = self.config.variation
        self.terrain: Terrain = self.config.terrain_profile()
        self.reference: ReferenceGait = reference or StandingReference(self.robot)
        self._urdf = str(self.robot.urdf_path())
        self._client = connect_direct()
        legs = range(len(LEG_NAMES))
        self._trunk_points = np.array(
            [np.zeros(3), *(self.robot.legs.hip_position_m(i) for i in legs)]
        )
        """The base centre and the four abduction axes in the base frame (the fall test's)."""
        self._kp = self.robot.kp_per_joint * variation.pd_gain_scale
        self._kd = self.robot.kd_per_joint * variation.pd_gain_scale
        self._torque_limit_nm = self.robot.torque_limit_nm * variation.torque_limit_scale
        self.action_space = gym.spaces.Box(-1.0, 1.0, (NUM_JOINTS,), dtype=np.float32)
        dim = self.config.observation_dim
        self.observation_space = gym.spaces.Box(
            -OBSERVATION_CLIP, OBSERVATION_CLIP, (dim,), dtype=np.float32
        )
        self._scale = np.concatenate([np.full(n, s) for _, n, s in OBSERVATION_LAYOUT])[:dim]
        self._step = 0
        self._push = np.zeros(3)

    # -- set-up -------------------------------------------------------------------------------
    def set_reference(self, reference: ReferenceGait) -> None:
        """Use another reference (the GA's candidates, an update) from the next step on; callers
        reset, or cut the episode, first."""
        self.reference = reference

    def _load_world(self) -> None:
        """Rebuild the world from nothing, so that every reset starts from identical state."""
        c = self._client
        c.resetSimulation()
        c.setGravity(0, 0, -GRAVITY_M_S2)
        c.setPhysicsEngineParameter(
            fixedTimeStep=self.config.substep_s, deterministicOverlappingPairs=1
        )
        ground = self.terrain.build(c)
        if self.config.variation.ground_friction != FRICTION:
            for body in ground:
                c.changeDynamics(body, -1, lateralFriction=self.config.variation.ground_friction)
        height = float(self.terrain.height_m(0.0, 0.0))
        spawn = [
            0.0,
            0.0,
            height + self.robot.initial_base_height_m + self.config.spawn_clearance_m,
        ]
        flags = c.URDF_USE_INERTIA_FROM_FILE | c.URDF_USE_SELF_COLLISION
        flags |= c.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT
        self._body = c.loadURDF(self._urdf, spawn, flags=flags)
        joints = {
            c.getJointInfo(self._body, i)[1].decode(): i for i in range(c.getNumJoints(self._body))
        }
        links = {
            c.getJointInfo(self._body, i)[12].decode(): i for i in range(c.getNumJoints(self._body))
        }
        self._joint_ids = [joints[n] for n in self.robot.joint_names]
        self._foot_ids = [links[n] for n in self.robot.foot_link_names]
        lower, upper = zip(
            *(c.getJointInfo(self._body, j)[8:10] for j in self._joint_ids), strict=True
        )
        self._joint_lower, self._joint_upper = np.array(lower), np.array(upper)
        self._exclude_built_in_overlaps()
        noise = self.config.initial_joint_noise_rad
        pose = self.robot.standing_pose_rad + self.np_random.uniform(-noise, noise, NUM_JOINTS)
        for j, q in zip(self._joint_ids, pose, strict=True):
            c.resetJointState(self._body, j, q)
        c.setJointMotorControlArray(
            self._body, self._joint_ids, c.VELOCITY_CONTROL, forces=[0.0] * NUM_JOINTS
        )
        for foot in self._foot_ids:
            c.changeDynamics(self._body, foot, lateralFriction=1.0)
        self._link_masses = np.array(
            [c.getDynamicsInfo(self._body, i)[0] for i in range(-1, c.getNumJoints(self._body))]
        )
        self._weight_n = self._link_masses.sum() * GRAVITY_M_S2
        """The nominal weight, which the observation divides contact forces by."""
        scale = self.config.variation.base_mass_scale
        if scale != 1.0:
            self._link_masses[0] *= scale
            inertia = np.array(c.getDynamicsInfo(self._body, -1)[2]) * scale
            c.changeDynamics(
                self._body, -1, mass=float(self._link_masses[0]), localInertiaDiagonal=list(inertia)
            )

    def _exclude_built_in_overlaps(self) -> None:
        """Self-collision is on, except between links that already touch in the standing pose:
        such overlaps belong to the model's construction (the A1's shoulder covers its thigh),
        not to the robot colliding with itself."""
        c, body = self._client, self._body
        for j, q in zip(self._joint_ids, self.robot.standing_pose_rad, strict=True):
            c.resetJointState(body, j, q)
        c.performCollisionDetection()
        for point in c.getContactPoints(bodyA=body, bodyB=body):
            c.setCollisionFilterPair(body, body, point[3], point[4], 0)

    # -- Gymnasium API ------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._load_world()
        self.reference.reset()
        self._step = 0
        self._push = np.zeros(3)
        self._state = self._read_state()
        return self._observation(self._state), self._info(self._state, {}, None)

    def step(self, action: np.ndarray):
        action = np.asarray(action, dtype=float)
        if action.shape != (NUM_JOINTS,):
            raise ValueError(f"action must have shape ({NUM_JOINTS},), got {action.shape}")
        action = np.clip(action, -1.0, 1.0)
        target = self.reference.joint_targets() + action * self.config.action_scale_rad
        target = np.clip(target, self._joint_lower, self._joint_upper)
        desired_stance = self.reference.stance()
        torques, velocities = self._simulate(target)
        self.reference.advance(self.config.control_period_s)
        self._step += 1
        s = self._read_state()
        self._state = s
        body_velocity = s.base_rotation.T @ s.angular_velocity_world
        terms = weighted_reward_terms(
            StepMeasurements(
                forward_velocity_m_s=float(s.linear_velocity_world[0]),
                torques_nm=torques,
                joint_velocities_rad_s=velocities,
                substep_s=self.config.substep_s,
                roll_pitch_rad=s.roll_pitch_yaw[:2],
                angular_velocity_xy_rad_s=body_velocity[:2],
                foot_velocities_m_s=s.foot_velocities_world,
                contacts=s.contacts,
                desired_stance=desired_stance,
                unexpected_contacts=s.unexpected_contacts,
            ),
            self.config.desired_speed_m_s,
            self.config.reward_weights,
            self.config.reward_shape,
        )
        reason = self._termination_reason(s)
        truncated = reason is None and self._step >= self.config.episode_steps
        if truncated:
            reason = "timeout"
        info = self._info(s, terms, reason)
        info["torques_nm"] = torques[-1]
        info["power_w"] = float(np.mean(np.sum(np.abs(torques * velocities), axis=1)))
        info["desired_stance"] = desired_stance
        info["joint_targets_rad"] = target
        return (
            self._observation(s),
            float(sum(terms.values())),
            reason not in (None, "timeout"),
            truncated,
            info,
        )

    @property
    def joint_limits_rad(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) of the 12 joints in joint order [rad], as loaded from the robot's
        URDF at the last reset: the range the PD targets are clipped to."""
        return self._joint_lower.copy(), self._joint_upper.copy()

    @property
    def base_position_m(self) -> np.ndarray:
        """The base's world position after the last reset or step [m]."""
        return self._state.base_position.copy()

    def centre_of_mass_m(self) -> np.ndarray:
        """The whole body's centre of mass in the world frame [m]: the mass-weighted mean of the
        base's and every link's centre of mass."""
        c, body = self._client, self._body
        links = c.getLinkStates(body, list(range(len(self._link_masses) - 1)))
        positions = np.array([c.getBasePositionAndOrientation(body)[0]] + [s[0] for s in links])
        return self._link_masses @ positions / self._link_masses.sum()

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        c = self._client
        base = self._state.base_position
        view = c.computeViewMatrixFromYawPitchRoll(list(base), 1.0, 50.0, -20.0, 0.0, 2)
        proj = c.computeProjectionMatrixFOV(60.0, 4 / 3, 0.05, 20.0)
        _, _, rgba, _, _ = c.getCameraImage(
            320, 240, view, proj, renderer=pybullet.ER_TINY_RENDERER
        )
        return np.asarray(rgba, dtype=np.uint8).reshape(240, 320, 4)[:, :, :3]

    def close(self):
        if self._client is not None:
            self._client.disconnect()
            self._client = None

    # -- simulation ---------------------------------------------------------------------------
    def _push_force(self, time_s: float) -> np.ndarray:
        """§4.6's disturbance: during the second half of every push period a horizontal force of
        random direction and magnitude (drawn at the start of each push) acts on the base."""
        if not self.config.pushes:
            return np.zeros(3)
        in_period = time_s % self.config.push_period_s
        if in_period < self.config.push_period_s / 2:
            self._push = np.zeros(3)
        elif not self._push.any():
            magnitude = self.np_random.uniform(*self.config.push_force_range_n)
            angle = self.np_random.uniform(0.0, 2 * math.pi)
            if self.config.variation.push_direction == "lateral":
                self._push = magnitude * np.array([0.0, math.copysign(1.0, math.sin(angle)), 0.0])
            else:
                self._push = magnitude * np.array([math.cos(angle), math.sin(angle), 0.0])
        return self._push

    def _simulate(self, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Run the PD law of Eq. (11) (desired velocity 0) at every substep; returns the torques
        and joint velocities of each substep."""
        c, body, ids = self._client, self._body, self._joint_ids
        n = self.config.substeps
        torques = np.empty((n, NUM_JOINTS))
        velocities = np.empty((n, NUM_JOINTS))
        limit = self._torque_limit_nm
        t0 = self._step * self.config.control_period_s
        for k in range(n):
            states = c.getJointStates(body, ids)
            q = np.fromiter((s[0] for s in states), float, NUM_JOINTS)
            dq = np.fromiter((s[1] for s in states), float, NUM_JOINTS)
            tau = np.clip(self._kp * (target - q) - self._kd * dq, -limit, limit)
            c.setJointMotorControlArray(body, ids, c.TORQUE_CONTROL, forces=tau)
            force = self._push_force(t0 + k * self.config.substep_s)
            if force.any():
                where = c.getBasePositionAndOrientation(body)[0]
                c.applyExternalForce(body, -1, force, where, c.WORLD_FRAME)
            c.stepSimulation()
            torques[k], velocities[k] = tau, dq
        return torques, velocities

    def _read_state(self) -> _SimState:
        c, body = self._client, self._body
        position, orientation = c.getBasePositionAndOrientation(body)
        linear, angular = c.getBaseVelocity(body)
        rotation = np.array(c.getMatrixFromQuaternion(orientation)).reshape(3, 3)
        states = c.getJointStates(body, self._joint_ids)
        feet = c.getLinkStates(body, self._foot_ids, computeLinkVelocity=1)
        contacts = np.zeros(len(LEG_NAMES))
        forces = np.zeros((len(LEG_NAMES), 3))
        foot_index = {link: i for i, link in enumerate(self._foot_ids)}
        unexpected: set[int] = set()
        for point in c.getContactPoints(bodyA=body):
            link = point[3]
            if point[2] == body:  # self-collision: both links touch where they should not
                unexpected.update((link, point[4]))
            elif link in foot_index:
                i = foot_index[link]
                contacts[i] = 1.0
                forces[i] += (
                    point[9] * np.asarray(point[7])
                    + point[10] * np.asarray(point[11])
                    + point[12] * np.asarray(point[13])
                )
            else:
                unexpected.add(link)
        return _SimState(
            base_position=np.asarray(position),
            base_rotation=rotation,
            roll_pitch_yaw=np.asarray(c.getEulerFromQuaternion(orientation)),
            linear_velocity_world=np.asarray(linear),
            angular_velocity_world=np.asarray(angular),
            joint_positions=np.array([s[0] for s in states]),
            joint_velocities=np.array([s[1] for s in states]),
            foot_positions_world=np.array([f[0] for f in feet]),
            foot_velocities_world=np.array([f[6] for f in feet]),
            contacts=contacts,
            contact_forces_world=forces,
            unexpected_contacts=len(unexpected),
        )

    def _observation(self, s: _SimState) -> np.ndarray:
        """§3's observation, blocks in ``OBSERVATION_LAYOUT`` order, scaled and clipped."""
        to_base = s.base_rotation.T
        feet_in_base = (s.foot_positions_world - s.base_position) @ s.base_rotation
        raw = np.concatenate(
            [
                to_base @ s.linear_velocity_world,
                s.joint_velocities,
                s.roll_pitch_yaw,
                to_base @ s.angular_velocity_world,
                s.contacts,
                (s.contact_forces_world @ s.base_rotation).ravel() / self._weight_n,
                feet_in_base.ravel(),
            ]
        )[: self.config.observation_dim]
        return np.clip(raw * self._scale, -OBSERVATION_CLIP, OBSERVATION_CLIP).astype(np.float32)

    # -- termination --------------------------------------------------------------------------
    def _termination_reason(self, s: _SimState) -> str | None:
        """Why the episode ends now, or None: ``tilt`` (roll or pitch beyond the limit) or
        ``fall`` (base too low above the lowest terrain under the trunk's footprint, so that a
        body carried over a riser or a crest at standing height is not judged fallen).
        Contacts never end an episode: a body part on the ground or touching another is
        penalised through C_u (§5: early in training the robot "is mainly in a fall or
        self-collision state", and R_u dominates). ``docs/interpretations.md``, row 15."""
        if max(abs(s.roll_pitch_yaw[0]), abs(s.roll_pitch_yaw[1])) > self.config.max_tilt_rad:
            return "tilt"
        if (
            s.base_position[2] - self._lowest_terrain_under_trunk_m(s)
            < self.config.min_base_height_m
        ):
            return "fall"
        return None

    def _lowest_terrain_under_trunk_m(self, s: _SimState) -> float:
        """The lowest terrain height under the base centre and the four abduction axes (the
        corners of the trunk, ``_trunk_points``), seen from above."""
        points = s.base_position + self._trunk_points @ s.base_rotation.T
        return float(np.min(self.terrain.height_m(points[:, 0], points[:, 1])))

    def _info(self, s: _SimState, terms: dict[str, float], reason: str | None) -> dict[str, Any]:
        return {
            "reward_terms": terms,
            "termination_reason": reason,
            "time_s": self._step * self.config.control_period_s,
            "base_position_m": s.base_position.copy(),
            "base_velocity_m_s": s.linear_velocity_world.copy(),
            "roll_pitch_yaw_rad": s.roll_pitch_yaw.copy(),
            "joint_positions_rad": s.joint_positions.copy(),
            "joint_velocities_rad_s": s.joint_velocities.copy(),
            "foot_positions_m": s.foot_positions_world.copy(),
            "contacts": s.contacts.copy(),
            "push_force_n": self._push.copy(),
        }


def make_env(reference: ReferenceGait | None = None, **config: Any) -> QuadrupedEnv:
    """An environment from keyword overrides of ``EnvConfig``."""
    return QuadrupedEnv(EnvConfig.from_dict(config), reference)
