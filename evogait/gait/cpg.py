"""The rhythm signal ρ of §3: a Hopf oscillator used as the Central Pattern Generator (Fig. 2).

    dx/dt = α(μ − r²)x − ωy,    dy/dt = α(μ − r²)y + ωx,    r² = x² + y²,  μ = R²,  ω = 2π/T.

Its limit cycle is the circle of radius R travelled counter-clockwise with period T, so phase φ
sits at R·(cos φ, sin φ). R = 0.2 equals σ_RBF = √0.04 of Eq. (7), as in the predecessor
(ETG-RL), whose rhythm signal is a point on a circle of that radius.

Period: the paper prints "T = 2" next to Eq. (8). A 2-second gait cycle cannot produce a
0.5 m/s trot with the Fig. 3 step lengths (and the paper's 2 s episodes would hold a single
step), so T is a gait period of a fraction of a second. The predecessor uses 0.5 s; here
T = 0.4 s (``GAIT_PERIOD_S``): with the chosen φ0 (``trajectory.TrajectoryParams``) the nominal
speed 2·sl / (0.6·T) is 0.625 m/s, and the PD lag and foot slip of the simulated body bring the
open-loop walk down to 0.39 m/s, the closest to V_d = 0.5 m/s among the periods tried
(0.4 / 0.45 / 0.5 s, see docs/interpretations.md).

Convergence: linearising the radius about R gives d(r − R)/dt = −2αμ·(r − R), a time constant
1/(2αR²). α = 200 s⁻¹ makes it 62.5 ms ≈ T/6, so an off-cycle start is within 1 % of the
radius after about one period (from r = R/2 or r = 2R).

The four legs share one oscillator and read it rotated by their trot offset (FR and RL in phase,
FL and RR half a period later), which is the "j = 1..4" of Eq. (7) and Eq. (8).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

GAIT_PERIOD_S = 0.4
"""The gait period T [s] used throughout (see the module docstring)."""

TROT_PHASE_OFFSETS_RAD: tuple[float, ...] = (0.0, math.pi, math.pi, 0.0)
"""Phase offset of each leg (FR, FL, RR, RL): diagonal pairs in phase, pairs half a period apart."""


@dataclass(frozen=True)
class HopfParams:
    """Parameters of the Hopf oscillator."""

    period_s: float = GAIT_PERIOD_S
    """Gait period T [s]; ω = 2π/T (see the module docstring for why not the printed T = 2)."""
    radius: float = 0.2
    """Limit-cycle radius R (rhythm units, μ = R²); equals σ_RBF of Eq. (7)."""
    alpha_per_s: float = 200.0
    """Convergence gain α [1/s per squared rhythm unit]; radial time constant 1/(2αR²)."""
    max_substep_s: float = 0.005
    """Longest single RK4 step [s]; ``step`` subdivides longer intervals."""

    def __post_init__(self) -> None:
        for name in ("period_s", "radius", "alpha_per_s", "max_substep_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"HopfParams.{name} must be positive, got {getattr(self, name)}")

    @property
    def omega_rad_s(self) -> float:
        """Angular frequency ω = 2π/T [rad/s]."""
        return 2.0 * math.pi / self.period_s


def limit_cycle_point(phase_rad: float | np.ndarray, radius: float = 0.2) -> np.ndarray:
    """Closed-form point R·(cos φ, sin φ) of the limit cycle at phase φ; shape (..., 2)."""
    phase = np.asarray(phase_rad, dtype=float)
    return radius * np.stack([np.cos(phase), np.sin(phase)], axis=-1)


def leg_rhythm_signals(
    state: np.ndarray, offsets_rad: tuple[float, ...] = TROT_PHASE_OFFSETS_RAD
) -> np.ndarray:
    """Each leg's 2-D rhythm signal ρ_j of Eq. (7): the state rotated by the leg's offset.

    ``state`` has shape (..., 2); the result has shape (..., len(offsets_rad), 2).
    """
    s = np.asarray(state, dtype=float)[..., None, :]
    off = np.asarray(offsets_rad, dtype=float)
    c, sn = np.cos(off), np.sin(off)
    x, y = s[..., 0], s[..., 1]
    return np.stack([c * x - sn * y, sn * x + c * y], axis=-1)


def leg_phase_fractions(
    state: np.ndarray, offsets_rad: tuple[float, ...] = TROT_PHASE_OFFSETS_RAD
) -> np.ndarray:
    """Each leg's phase as a fraction of the period in [0, 1); shape (..., len(offsets_rad))."""
    s = np.asarray(state, dtype=float)
    angle = np.arctan2(s[..., 1], s[..., 0])[..., None] + np.asarray(offsets_rad, dtype=float)
    fraction = np.mod(angle / (2.0 * math.pi), 1.0)
    return np.where(fraction >= 1.0, 0.0, fraction)  # mod can round a tiny negative up to 1.0


class HopfOscillator:
    """A Hopf oscillator integrated with fixed-step RK4 (the CPG of §3, Fig. 2)."""

    def __init__(self, params: HopfParams | None = None) -> None:
        self.params = params if params is not None else HopfParams()
        self._state = np.zeros(2)
        self.reset()

    @property
    def state(self) -> np.ndarray:
        """Current oscillator state (x, y), a copy."""
        return self._state.copy()

    @state.setter
    def state(self, value: np.ndarray) -> None:
        value = np.asarray(value, dtype=float)
        if value.shape != (2,) or not np.all(np.isfinite(value)):
            raise ValueError(f"oscillator state must be 2 finite numbers, got {value!r}")
        self._state = value.copy()

    @property
    def phase_rad(self) -> float:
        """Angle of the state in (−π, π]."""
        return float(np.arctan2(self._state[1], self._state[0]))

    def reset(self) -> None:
        """Put the state onto the limit cycle at phase 0."""
        self._state = limit_cycle_point(0.0, self.params.radius)

    def derivative(self, state: np.ndarray) -> np.ndarray:
        """Right-hand side of the Hopf equations at ``state``."""
        p = self.params
        x, y = state
        radial = p.alpha_per_s * (p.radius**2 - x * x - y * y)
        w = p.omega_rad_s
        return np.array([radial * x - w * y, radial * y + w * x])

    def step(self, dt_s: float) -> None:
        """Advance by ``dt_s`` seconds with RK4 steps of at most ``max_substep_s``."""
        if not dt_s >= 0:
            raise ValueError(f"dt_s must be non-negative, got {dt_s}")
        n = math.ceil(dt_s / self.params.max_substep_s)
        if n == 0:
            return
        h = dt_s / n
        s = self._state
        f = self.derivative
        for _ in range(n):
            k1 = f(s)
            k2 = f(s + 0.5 * h * k1)
            k3 = f(s + 0.5 * h * k2)
            k4 = f(s + h * k3)
            s = s + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        self._state = s
