"""Hopf oscillator (§3): limit-cycle convergence, period, trot offsets."""

import math

import numpy as np
import pytest

from evogait.gait.cpg import (
    TROT_PHASE_OFFSETS_RAD,
    HopfOscillator,
    HopfParams,
    leg_phase_fractions,
    leg_rhythm_signals,
    limit_cycle_point,
)

PARAMS = HopfParams()


def radius_after(start: np.ndarray, duration_s: float) -> float:
    osc = HopfOscillator(PARAMS)
    osc.state = start
    for _ in range(round(duration_s / 0.02)):
        osc.step(0.02)
    return float(np.hypot(*osc.state))


@pytest.mark.parametrize("factor", [0.05, 0.5, 2.0, 3.0])
def test_off_cycle_start_converges_to_radius(factor):
    start = factor * PARAMS.radius * np.array([np.cos(1.0), np.sin(1.0)])
    tolerance = 0.01 * PARAMS.radius
    periods = 2 if factor < 0.1 else 1  # a start near the unstable origin needs longer
    assert abs(radius_after(start, periods * PARAMS.period_s) - PARAMS.radius) < tolerance


def test_period_matches_closed_form_on_cycle():
    osc = HopfOscillator(PARAMS)
    dt = 0.02
    steps = round(PARAMS.period_s / dt)
    for i in range(1, steps + 1):
        osc.step(dt)
        expected = limit_cycle_point(2 * math.pi * i * dt / PARAMS.period_s, PARAMS.radius)
        np.testing.assert_allclose(osc.state, expected, atol=1e-6)
    np.testing.assert_allclose(osc.state, limit_cycle_point(0.0, PARAMS.radius), atol=1e-6)


def test_step_subdivision_is_consistent():
    a, b = HopfOscillator(PARAMS), HopfOscillator(PARAMS)
    a.step(0.02)
    for _ in range(4):
        b.step(0.005)
    np.testing.assert_allclose(a.state, b.state, atol=1e-14)
    with pytest.raises(ValueError):
        a.step(-0.01)


def test_reset_puts_state_at_phase_zero():
    osc = HopfOscillator(PARAMS)
    osc.step(0.123)
    osc.reset()
    np.testing.assert_allclose(osc.state, [PARAMS.radius, 0.0])
    assert osc.phase_rad == 0.0


def test_trot_offsets_and_leg_signals():
    assert TROT_PHASE_OFFSETS_RAD == (0.0, math.pi, math.pi, 0.0)
    state = limit_cycle_point(0.3, PARAMS.radius)
    rho = leg_rhythm_signals(state)
    assert rho.shape == (4, 2)
    np.testing.assert_allclose(rho[0], rho[3])  # FR, RL in phase
    np.testing.assert_allclose(rho[1], rho[2])  # FL, RR in phase
    np.testing.assert_allclose(rho[1], -rho[0])  # half a period apart
    frac = leg_phase_fractions(state)
    expected = np.mod(0.3 + np.array(TROT_PHASE_OFFSETS_RAD), 2 * math.pi) / (2 * math.pi)
    np.testing.assert_allclose(frac, expected)
    assert np.all((frac >= 0) & (frac < 1))


def test_vectorised_signals_and_fraction_range():
    phases = np.linspace(-7, 7, 101)
    states = limit_cycle_point(phases, PARAMS.radius)
    assert leg_rhythm_signals(states).shape == (101, 4, 2)
    frac = leg_phase_fractions(states)
    assert frac.shape == (101, 4)
    assert np.all((frac >= 0) & (frac < 1))
    np.testing.assert_allclose(frac[:, 0], np.mod(phases / (2 * math.pi), 1.0), atol=1e-12)
