"""The reward of Table 1: one pure function per term, summed with the weights ω.

r = ω1·R_v + ω2·R_e + ω3·R_b + ω4·R_f + ω5·R_c + ω6·R_u, ω = [1.5, 0.07, 0.6, 0.3, 0.1, 0.1].
Table 1 prints R_b and R_f in forms that contradict their own description (R_b as printed is
largest when the body rocks; R_f as printed repeats R_v); the readings used here are explained in
``docs/interpretations.md`` (rows R_b and R_f). What R_b's ‖·‖ reads, the body's tilt or its
rate of tilting, is ``RewardShape.base_motion_measure`` (row 10).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np


@dataclass(frozen=True)
class RewardWeights:
    """The weights ω of Table 1's six terms; field names match ``REWARD_TERMS``."""

    velocity: float = 1.5
    """ω1, linear velocity of the base R_v."""
    energy: float = 0.07
    """ω2, energy consumption R_e."""
    base_motion: float = 0.6
    """ω3, base motion R_b."""
    foot_slip: float = 0.3
    """ω4, foot velocity variation R_f."""
    foot_contact: float = 0.1
    """ω5, foot touchdown condition R_c."""
    unexpected_contact: float = 0.1
    """ω6, unexpected contact R_u."""

    def as_dict(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


BASE_MOTION_MEASURES = ("tilt", "rate")
"""What R_b penalises: the roll and pitch angles [rad] or their rates [rad/s]."""


@dataclass(frozen=True)
class RewardShape:
    """Coefficients inside the terms (§3: c_b = 4, c_f = 2.5; c_k's gain 4.5)."""

    c_b: float = 4.0
    """Sharpness of the base-motion term R_b [1/rad² for the tilt, s²/rad² for the rate]."""
    base_motion_measure: str = "tilt"
    """ω_xy of R_b: ``tilt``, the roll and pitch angles (ETG-RL's term of the same weight), or
    ``rate``, their rates (``docs/interpretations.md``, row 10)."""
    c_f: float = 2.5
    """Sharpness of the foot-slip term R_f [s²/m²]."""
    curriculum_gain: float = 4.5
    """The 4.5 inside c_k = 1 − tanh(4.5·min(V_x − V_d, 0)²)."""

    def __post_init__(self):
        if self.base_motion_measure not in BASE_MOTION_MEASURES:
            raise ValueError(
                f"unknown base_motion_measure {self.base_motion_measure!r}; "
                f"choose one of {BASE_MOTION_MEASURES}"
            )


def curriculum_factor(forward_velocity_m_s: float, desired_m_s: float, gain: float = 4.5) -> float:
    """c_k = 1 − tanh(gain·min(V_x − V_d, 0)²): 1 at or above the desired speed, less below."""
    shortfall = min(forward_velocity_m_s - desired_m_s, 0.0)
    return float(1.0 - np.tanh(gain * shortfall**2))


def reward_velocity(forward_velocity_m_s: float, desired_m_s: float) -> float:
    """R_v = min(V_d, V_c): forward speed, not rewarded beyond the desired speed."""
    return float(min(desired_m_s, forward_velocity_m_s))


def reward_energy(
    torques_nm: np.ndarray, joint_velocities_rad_s: np.ndarray, dt_s: float, c_k: float
) -> float:
    """R_e = −c_k·Σ|τ·q̇|·Δt: mechanical work of the motors [J] (arrays: substeps × joints)."""
    return float(-c_k * np.sum(np.abs(torques_nm * joint_velocities_rad_s)) * dt_s)


def reward_base_motion(base_motion_xy: np.ndarray, c_k: float, c_b: float) -> float:
    """R_b = c_k·(1 − tanh(c_b·‖ω_xy‖²)): 1 when the body is level (tilt) or still (rate);
    ``base_motion_xy`` is ω_xy, roll and pitch or their rates."""
    squared = float(np.sum(np.square(base_motion_xy)))
    return float(c_k * (1.0 - np.tanh(c_b * squared)))


def reward_foot_slip(foot_velocities_m_s: np.ndarray, contacts: np.ndarray, c_f: float) -> float:
    """R_f = −Σ_{feet in contact} tanh(c_f·‖v_f,xy‖²): 0 when no stance foot slides."""
    horizontal_sq = np.sum(np.square(foot_velocities_m_s[:, :2]), axis=1)
    return float(-np.sum(np.tanh(c_f * horizontal_sq) * contacts))


def reward_foot_contact(contacts: np.ndarray, desired_stance: np.ndarray) -> float:
    """R_c = −max(C_t − C_d, 0): feet on the ground beyond the reference's stance count."""
    return float(-max(int(np.sum(contacts)) - int(np.sum(desired_stance)), 0))


def reward_unexpected_contact(unexpected_contacts: int) -> float:
    """R_u = −C_u: the number of non-foot links touching the terrain or, in a self-collision,
    each other (``QuadrupedEnv``; interpretation 14)."""
    return float(-unexpected_contacts)


REWARD_TERMS = {
    "velocity": reward_velocity,
    "energy": reward_energy,
    "base_motion": reward_base_motion,
    "foot_slip": reward_foot_slip,
    "foot_contact": reward_foot_contact,
    "unexpected_contact": reward_unexpected_contact,
}
"""Term name → function; the names are the fields of ``RewardWeights``."""


@dataclass(frozen=True)
class StepMeasurements:
    """What the reward needs from one control step of the simulation."""

    forward_velocity_m_s: float
    torques_nm: np.ndarray
    """Applied torques at every substep, shape (substeps, 12)."""
    joint_velocities_rad_s: np.ndarray
    """Joint velocities at every substep, shape (substeps, 12)."""
    substep_s: float
    roll_pitch_rad: np.ndarray
    """Roll and pitch of the base."""
    angular_velocity_xy_rad_s: np.ndarray
    """Roll and pitch rates of the base."""
    foot_velocities_m_s: np.ndarray
    """World-frame foot velocities, shape (4, 3)."""
    contacts: np.ndarray
    """Which feet touch the terrain, shape (4,)."""
    desired_stance: np.ndarray
    """Which feet the reference has on the ground, shape (4,)."""
    unexpected_contacts: int


def weighted_reward_terms(
    m: StepMeasurements, desired_m_s: float, weights: RewardWeights, shape: RewardShape
) -> dict[str, float]:
    """Every weighted term ω_i·R_i of one step; the step reward is their sum."""
    c_k = curriculum_factor(m.forward_velocity_m_s, desired_m_s, shape.curriculum_gain)
    tilt = shape.base_motion_measure == "tilt"
    base_motion_xy = m.roll_pitch_rad if tilt else m.angular_velocity_xy_rad_s
    terms = {
        "velocity": reward_velocity(m.forward_velocity_m_s, desired_m_s),
        "energy": reward_energy(m.torques_nm, m.joint_velocities_rad_s, m.substep_s, c_k),
        "base_motion": reward_base_motion(base_motion_xy, c_k, shape.c_b),
        "foot_slip": reward_foot_slip(m.foot_velocities_m_s, m.contacts, shape.c_f),
        "foot_contact": reward_foot_contact(m.contacts, m.desired_stance),
        "unexpected_contact": reward_unexpected_contact(m.unexpected_contacts),
    }
    w = weights.as_dict()
    return {name: w[name] * value for name, value in terms.items()}
