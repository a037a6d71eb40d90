"""The Reference Action Generator of Fig. 2 / Algorithm 1: CPG → RBFN → foot position → joints.

The Hopf oscillator (``gait.cpg``) gives each leg its rhythm signal; the RBFN of Eq. (7), Eq. (8)
and Eq. (9) (``gait.rbfn``), fitted to the marker curve φ (Fig. 3) with the evolved offsets v_a
added to the markers, turns it into an (x, z) foot offset; the offset is added to the nominal foot
position and the analytic leg inverse kinematics gives the reference joint angles a_ref(t).

Start-up: the paper's robot "completes the transition from the standing state to the walking
state" (§4.6). Here the foot offsets are scaled from 0 (the standing pose) to 1 over the first
``startup_s`` seconds of an episode; without it, the step from the standing pose onto the cycle
at phase 0 pitches the body onto its rear knees within half a second.

Reading of Eq. (9): the paper says the RBFN output drives the joints directly; here, as in the
predecessor, it is a foot-position offset turned into joint angles by inverse kinematics. Both
give a 12-D joint reference; the foot-space output is what the markers of Fig. 3 live in.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from evogait.fields import from_fields
from evogait.gait.cpg import (
    GAIT_PERIOD_S,
    TROT_PHASE_OFFSETS_RAD,
    HopfOscillator,
    HopfParams,
    leg_phase_fractions,
    leg_rhythm_signals,
    limit_cycle_point,
)
from evogait.gait.rbfn import RBFNetwork, RBFNParams
from evogait.gait.trajectory import (
    TrajectoryParams,
    in_stance,
    initial_markers,
    leg_ik,
    nominal_foot_position,
)
from evogait.sim.robot import LEG_NAMES, LegGeometry, RobotSpec, side_sign

NUM_MARKER_PARAMETERS = 2 * len(initial_markers())
"""Length of v_a: an additive (Δx, Δz) [m] per marker (12 for the k = 6 markers)."""


@dataclass(frozen=True)
class ReferenceConfig:
    """Every setting of the Reference Action Generator (Fig. 2, Algorithm 1): φ0's shape, the
    gait period T, the start-up ramp, the Hopf oscillator's convergence gain α and the RBFN's
    H, σ² and fit. Part of every run's configuration (``RunConfig.reference``)."""

    trajectory: TrajectoryParams = field(default_factory=TrajectoryParams)
    period_s: float = GAIT_PERIOD_S
    """T of Eq. (8) [s]."""
    startup_s: float = GAIT_PERIOD_S
    """Length of the blend from the standing pose onto the cycle at the start of an episode."""
    hopf_alpha_per_s: float = HopfParams().alpha_per_s
    """Convergence gain α of the Hopf oscillator."""
    rbf: RBFNParams = field(default_factory=RBFNParams)
    """H, σ²_RBF and the fit of Eq. (7), Eq. (8) and Eq. (9)."""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ReferenceConfig:
        """Inverse of ``to_dict``; unknown or missing keys are errors that name them."""
        return from_fields(
            cls,
            {
                **data,
                "trajectory": from_fields(TrajectoryParams, data.get("trajectory", {})),
                "rbf": from_fields(RBFNParams, data.get("rbf", {})),
            },
        )


class ReferenceGenerator:
    """Joint reference a_ref(t) for a trot whose foot path is φ0 plus the marker offsets v_a.

    Satisfies the environment's ``ReferenceGait`` protocol: ``reset``, ``advance``,
    ``joint_targets`` and ``stance``.
    """

    def __init__(
        self,
        geometry: LegGeometry,
        standing_angles_rad: tuple[float, float, float] = (0.0, 0.9, -1.8),
        trajectory: TrajectoryParams | None = None,
        period_s: float = GAIT_PERIOD_S,
        marker_offsets_m: np.ndarray | None = None,
        startup_s: float = GAIT_PERIOD_S,
        hopf_alpha_per_s: float = HopfParams().alpha_per_s,
        rbf: RBFNParams | None = None,
    ) -> None:
        if startup_s < 0:
            raise ValueError(f"startup_s must be >= 0, got {startup_s}")
        self.geometry = geometry
        self.startup_s = float(startup_s)
        self._elapsed_s = 0.0
        abduction, hip, knee = (float(a) for a in standing_angles_rad)
        self.standing_angles_rad = (abduction, hip, knee)
        self.trajectory = trajectory if trajectory is not None else TrajectoryParams()
        self.period_s = float(period_s)
        if marker_offsets_m is None:
            offsets = np.zeros(NUM_MARKER_PARAMETERS)
        else:
            offsets = np.asarray(marker_offsets_m, dtype=float).reshape(-1)
        if offsets.shape != (NUM_MARKER_PARAMETERS,) or not np.all(np.isfinite(offsets)):
            raise ValueError(
                f"marker offsets must be {NUM_MARKER_PARAMETERS} finite numbers, "
                f"got shape {offsets.shape}"
            )
        self._offsets = offsets
        self._hopf = HopfParams(period_s=self.period_s, alpha_per_s=hopf_alpha_per_s)
        self._rbf = rbf if rbf is not None else RBFNParams()
        self._oscillator = HopfOscillator(self._hopf)
        self.network = RBFNetwork.fit(self.markers(), params=self._rbf, oscillator=self._hopf)
        """The RBFN fitted to the current markers (its ``max_fit_error_m`` reports the fit)."""
        self._sides = np.array([side_sign(leg) for leg in range(len(LEG_NAMES))])
        self._nominal_feet = np.stack(
            [nominal_foot_position(geometry, s, self.standing_angles_rad) for s in self._sides]
        )

    @classmethod
    def for_robot(
        cls,
        spec: RobotSpec,
        config: ReferenceConfig | None = None,
        marker_offsets_m: np.ndarray | None = None,
    ) -> ReferenceGenerator:
        """A generator with ``config``'s settings for ``spec``'s legs around its standing pose
        (Table 2)."""
        c = config if config is not None else ReferenceConfig()
        return cls(
            spec.legs,
            spec.initial_motor_angles_rad,
            c.trajectory,
            c.period_s,
            marker_offsets_m,
            c.startup_s,
            c.hopf_alpha_per_s,
            c.rbf,
        )

    # --- the ReferenceGait protocol -------------------------------------------------------------
    def reset(self) -> None:
        """Start of an episode: the oscillator onto its limit cycle at phase 0."""
        self._oscillator.reset()
        self._elapsed_s = 0.0

    def advance(self, dt_s: float) -> None:
        """Integrate the CPG by ``dt_s`` seconds (one control period)."""
        self._oscillator.step(dt_s)
        self._elapsed_s += dt_s

    def joint_targets(self) -> np.ndarray:
        """The 12 reference joint angles [rad] now, in the package's joint order (Eq. (9)),
        blended in from the standing pose during the start-up."""
        ramp = 1.0 if self._elapsed_s >= self.startup_s else self._elapsed_s / self.startup_s
        return self._joint_targets(self._oscillator.state, ramp)

    def stance(self) -> np.ndarray:
        """(4,) bool: which feet the reference has on the ground now (C_d of reward R_c)."""
        return in_stance(self.phase_fractions())

    # --- parameters (Algorithm 1's p_a) ---------------------------------------------------------
    @property
    def parameter_vector(self) -> np.ndarray:
        """v_a flattened: (Δx, Δz) [m] for markers p1..p6 (Algorithm 1's p_a), a copy."""
        return self._offsets.copy()

    def with_parameters(self, vector: np.ndarray) -> ReferenceGenerator:
        """A new generator (oscillator at phase 0) with the same settings and v_a = ``vector``."""
        return ReferenceGenerator(
            self.geometry,
            self.standing_angles_rad,
            self.trajectory,
            self.period_s,
            vector,
            self.startup_s,
            self._hopf.alpha_per_s,
            self._rbf,
        )

    def markers(self) -> np.ndarray:
        """The markers P_I + v_a (Fig. 3) as (x, z) offsets [m], shape (6, 2), order p1..p6."""
        return initial_markers(self.trajectory) + self._offsets.reshape(-1, 2)

    # --- inspection -----------------------------------------------------------------------------
    def swing_heights_m(self, samples: int = 200) -> tuple[float, float]:
        """How high the reference swings a foot over one cycle, as commanded (the RBFN's foot
        offsets, before the inverse kinematics, the joint limits and the PD loop's lag) [m]:
        the apex above the standing foot (φ0's clearance ψ as v_a has moved it; compare with
        ``trajectory.max_foot_lift_m``), and the apex above the lowest point of the cycle, the
        stance, which is the lift a riser must be cleared by."""
        times = np.linspace(0.0, self.period_s, samples, endpoint=False)
        z = self.foot_offsets_at(times)[..., 1]  # every leg follows one path, phase-shifted
        return float(z.max()), float(z.max() - z.min())

    def phase_fractions(self) -> np.ndarray:
        """(4,) each leg's phase as a fraction of the period in [0, 1)."""
        return leg_phase_fractions(self._oscillator.state, TROT_PHASE_OFFSETS_RAD)

    def foot_offsets_at(self, time_s: float | np.ndarray) -> np.ndarray:
        """RBFN foot offsets (..., 4, 2) [m] on the limit cycle at ``time_s`` (periodic in T)."""
        return self._foot_offsets(self._cycle_state(time_s))

    def joint_targets_at(self, time_s: float | np.ndarray) -> np.ndarray:
        """Reference joint angles (..., 12) [rad] on the limit cycle at ``time_s``."""
        return self._joint_targets(self._cycle_state(time_s))

    def _cycle_state(self, time_s: float | np.ndarray) -> np.ndarray:
        phase = 2 * math.pi * np.asarray(time_s, dtype=float) / self.period_s
        return limit_cycle_point(phase, self._hopf.radius)

    def _foot_offsets(self, state: np.ndarray) -> np.ndarray:
        return self.network(leg_rhythm_signals(state, TROT_PHASE_OFFSETS_RAD))

    def _joint_targets(self, state: np.ndarray, ramp: float = 1.0) -> np.ndarray:
        offsets = ramp * self._foot_offsets(state)
        feet = self._nominal_feet + np.stack(
            [offsets[..., 0], np.zeros_like(offsets[..., 0]), offsets[..., 1]], axis=-1
        )
        angles = leg_ik(feet, self.geometry, self._sides)
        return angles.reshape(*angles.shape[:-2], -1)
