"""The Radial Basis Function Network of Eq. (7), Eq. (8) and Eq. (9): rhythm signal → foot offset.

Hidden unit i responds to a leg's 2-D rhythm signal ρ as R_i = exp(−‖ρ − μ_i‖² / σ²) (Eq. (7)) with
σ² = 0.04; the output is W·R + b (Eq. (9)), here the foot's (x, z) offset from its nominal position,
one W (2 × H) and b (2) shared by the four legs, each leg evaluating it at its own phase.

Centres (Eq. (8)): μ_i is the limit-cycle point at phase fraction i/H, i = 0..H−1. Eq. (8) as
printed samples the rhythm at times (i − 1)·T/(H − 1), i = 1..H, whose first and last samples
(t = 0 and t = T) are the same point of the cycle: one centre would be duplicated and the gap
between centres would be uneven. Spacing by T/H gives H distinct, evenly spaced centres.

Fitting (Algorithm 1, lines 9-12, "update W, b" until the trajectory is reproduced): W and b by a
lightly ridge-regularised linear least-squares fit to a dense sampling of the marker curve of
``evogait.gait.trajectory.sample``, instead of the predecessor's gradient descent on the six markers
alone (which leaves most of the 20 weights unconstrained).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from evogait.gait.cpg import HopfParams, limit_cycle_point
from evogait.gait.trajectory import MARKER_PHASES, sample


@dataclass(frozen=True)
class RBFNParams:
    """Size and fitting settings of the network."""

    num_units: int = 20
    """H, the number of hidden units (Eq. (8))."""
    variance: float = 0.04
    """σ²_RBF of Eq. (7) [squared rhythm units]; σ equals the limit-cycle radius."""
    num_fit_samples: int = 200
    """Evenly spaced phases at which the marker curve is sampled for the fit."""
    ridge: float = 1e-9
    """Weight (dimensionless) of ‖W‖² against the mean squared fit error; b is not penalised."""


@dataclass(frozen=True, eq=False)
class RBFNetwork:
    """A fitted network: ``net(rhythm)`` gives the foot offsets (Eq. (9))."""

    centres: np.ndarray
    """μ_i, shape (H, 2): limit-cycle points at phase fractions i/H (Eq. (8))."""
    variance: float
    """σ²_RBF of Eq. (7)."""
    weights: np.ndarray
    """W, shape (2, H) [m]: rows for the x and z offsets."""
    bias: np.ndarray
    """b, shape (2,) [m]."""
    max_fit_error_m: float
    """Largest Euclidean distance between the network and the curve over the fitting samples."""

    @classmethod
    def fit(
        cls,
        markers: np.ndarray,
        marker_phases: tuple[float, ...] | np.ndarray = MARKER_PHASES,
        params: RBFNParams | None = None,
        oscillator: HopfParams | None = None,
    ) -> RBFNetwork:
        """Fit W, b to the periodic curve through ``markers`` (k, 2) (Algorithm 1, lines 9-12)."""
        p = params if params is not None else RBFNParams()
        osc = oscillator if oscillator is not None else HopfParams()
        h, n = p.num_units, p.num_fit_samples
        centres = limit_cycle_point(2 * math.pi * np.arange(h) / h, osc.radius)
        phases = np.arange(n) / n
        target = sample(markers, phases, marker_phases)
        design = np.hstack(
            [
                _activations(
                    limit_cycle_point(2 * math.pi * phases, osc.radius), centres, p.variance
                ),
                np.ones((n, 1)),
            ]
        )
        # Ridge as extra rows: minimises mean ‖error‖² + ridge · ‖W‖² (the bias column is free).
        penalty = np.sqrt(n * p.ridge) * np.eye(h, h + 1)
        lhs = np.vstack([design, penalty])
        rhs = np.vstack([target, np.zeros((h, 2))])
        theta = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
        error = float(np.max(np.linalg.norm(design @ theta - target, axis=1)))
        return cls(centres, p.variance, theta[:h].T.copy(), theta[h].copy(), error)

    def activations(self, rhythm: np.ndarray) -> np.ndarray:
        """Hidden-layer states R_i of Eq. (7) for rhythm signals (..., 2); shape (..., H)."""
        return _activations(np.asarray(rhythm, dtype=float), self.centres, self.variance)

    def __call__(self, rhythm: np.ndarray) -> np.ndarray:
        """Foot offsets (x, z) [m] for rhythm signals (..., 2) (Eq. (9)); shape (..., 2)."""
        return self.activations(rhythm) @ self.weights.T + self.bias


def _activations(rhythm: np.ndarray, centres: np.ndarray, variance: float) -> np.ndarray:
    d2 = np.sum((rhythm[..., None, :] - centres) ** 2, axis=-1)
    return np.exp(-d2 / variance)
