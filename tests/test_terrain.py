"""Fig. 4: terrain heights against their definitions, the bodies built, bad names."""

import math

import numpy as np
import pybullet
import pytest
from pybullet_utils.bullet_client import BulletClient

from evogait.terrain import CATALOGUE, L0_M, L1_M, L2_M, STEP_RISE_M, get_terrain


def test_flat_is_zero_everywhere():
    t = get_terrain("flat")
    np.testing.assert_array_equal(t.height_m(np.linspace(-5, 50, 100)), 0.0)


@pytest.mark.parametrize("angle", [15, 20, 12.5])
def test_slope_rises_at_its_angle(angle):
    t = get_terrain(f"slope_{angle:g}")
    assert t.height_m(0.0) == 0.0 and t.height_m(1.0) == 0.0
    assert t.height_m(3.0) == pytest.approx(2.0 * math.tan(math.radians(angle)))


def test_stairs_have_rise_h():
    up = get_terrain("stairs_up")
    heights = up.height_m(1.0 + 0.25 + 0.5 * np.arange(5))
    np.testing.assert_allclose(heights, STEP_RISE_M * np.arange(1, 6))
    down = get_terrain("stairs_down")
    assert down.height_m(0.0) == pytest.approx(10 * STEP_RISE_M)
    assert down.height_m(1.25) == pytest.approx(9 * STEP_RISE_M)


def test_combined_unit_follows_l0_l1_l2_h():
    t = get_terrain("upslope_downstairs")
    unit = L0_M + L1_M + L2_M + L1_M
    for n in (0, 9):
        x0 = n * unit
        assert t.height_m(x0 + 0.5 * L0_M) == 0.0
        assert t.height_m(x0 + L0_M + 0.5 * L1_M) == pytest.approx(STEP_RISE_M)  # mid-slope
        assert t.height_m(x0 + L0_M + L1_M + 0.5 * L2_M) == pytest.approx(2 * STEP_RISE_M)
        assert t.height_m(x0 + L0_M + L1_M + L2_M + 0.25) == pytest.approx(STEP_RISE_M)
    assert t.height_m(10 * unit + 0.5) == 0.0  # after N = 10 units, the plane


@pytest.mark.parametrize("name", CATALOGUE)
def test_built_surface_matches_height_function(name):
    """A ray cast down onto the built bodies lands on the analytic height."""
    t = get_terrain(name)
    c = BulletClient(connection_mode=pybullet.DIRECT)
    t.build(c)
    xs = np.linspace(-1.5, 12.0, 60) + 0.013  # off the step edges
    hits = c.rayTestBatch([[x, 0.3, 10.0] for x in xs], [[x, 0.3, -10.0] for x in xs])
    measured = np.array([h[3][2] for h in hits])
    np.testing.assert_allclose(measured, t.height_m(xs), atol=2e-3)
    c.disconnect()


def test_spawn_is_above_terrain(make_quadruped):
    env = make_quadruped(terrain="stairs_down")
    _, info = env.reset(seed=0)
    assert info["base_position_m"][2] == pytest.approx(10 * STEP_RISE_M + 0.27)


def test_unknown_terrain_lists_catalogue():
    with pytest.raises(ValueError, match=r"unknown terrain 'moon'.*flat.*up_downslope"):
        get_terrain("moon")
    with pytest.raises(ValueError, match="slope angle"):
        get_terrain("slope_60")
