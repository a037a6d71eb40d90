"""The RBFN of Eq. (7), Eq. (8) and Eq. (9): its centres, its fit of the marker curve, its output
on the oscillator."""

import math

import numpy as np
import pytest

from evogait.gait.cpg import HopfOscillator, HopfParams, limit_cycle_point
from evogait.gait.rbfn import RBFNetwork, RBFNParams
from evogait.gait.trajectory import initial_markers, sample

FIT_TOLERANCE_M = 0.005
HOPF = HopfParams()


def dense_error(net: RBFNetwork, markers: np.ndarray) -> float:
    phases = np.linspace(0, 1, 1001)
    predicted = net(limit_cycle_point(2 * math.pi * phases, HOPF.radius))
    return float(np.max(np.linalg.norm(predicted - sample(markers, phases), axis=1)))


def test_centres_are_distinct_and_evenly_spaced():
    net = RBFNetwork.fit(initial_markers())
    assert net.centres.shape == (20, 2)
    assert net.weights.shape == (2, 20) and net.bias.shape == (2,)
    np.testing.assert_allclose(np.linalg.norm(net.centres, axis=1), HOPF.radius)
    gaps = np.linalg.norm(np.diff(net.centres, axis=0, append=net.centres[:1]), axis=1)
    np.testing.assert_allclose(gaps, gaps[0])


def test_activation_is_eq7():
    net = RBFNetwork.fit(initial_markers())
    rho = np.array([0.1, -0.05])
    expected = np.exp(-np.sum((rho - net.centres) ** 2, axis=1) / 0.04)
    np.testing.assert_allclose(net.activations(rho), expected)


def test_fit_reproduces_initial_curve():
    markers = initial_markers()
    net = RBFNetwork.fit(markers)
    assert net.max_fit_error_m < FIT_TOLERANCE_M
    assert dense_error(net, markers) < FIT_TOLERANCE_M


@pytest.mark.parametrize("seed", range(5))
def test_fit_reproduces_perturbed_curves(seed):
    markers = initial_markers() + np.random.default_rng(seed).normal(0.0, 0.02, (6, 2))
    net = RBFNetwork.fit(markers)
    assert dense_error(net, markers) < FIT_TOLERANCE_M


def test_output_driven_by_the_integrated_oscillator_returns_after_one_period():
    """The RBFN on the Hopf oscillator's integrated state (not on a point of the circle) repeats
    after T: this fails if the oscillator's frequency or the centres' phases were wrong."""
    net = RBFNetwork.fit(initial_markers())
    oscillator = HopfOscillator(HOPF)
    oscillator.reset()
    outputs = []
    for _ in range(2 * round(HOPF.period_s / 0.02) + 1):
        outputs.append(net(oscillator.state))
        oscillator.step(0.02)
    half = len(outputs) // 2
    np.testing.assert_allclose(outputs[half], outputs[0], atol=1e-4)
    np.testing.assert_allclose(outputs[-1], outputs[0], atol=1e-4)
    assert np.ptp(np.array(outputs)[:, 1]) > 0.1  # and it does move: the swing in between
    assert net(np.zeros((3, 7, 2))).shape == (3, 7, 2)


def test_ridge_trades_accuracy_for_weight_size():
    markers = initial_markers()
    light = RBFNetwork.fit(markers)
    heavy = RBFNetwork.fit(markers, params=RBFNParams(ridge=1e-4))
    assert np.abs(heavy.weights).max() < np.abs(light.weights).max()
    assert heavy.max_fit_error_m > light.max_fit_error_m
