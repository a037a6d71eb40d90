"""Fig. 4: terrain heights against their definitions, the bodies built, bad names."""

import math

import numpy as np
import pytest

from evogait.paper import FIG5_TERRAINS
from evogait.sim.env import connect_direct
from evogait.sim.terrain import (
    CATALOGUE,
    L0_M,
    L1_M,
    L2_M,
    LANDING_M,
    STAIRS_COUNT,
    STEP_RISE_M,
    WIDTH_M,
    get_terrain,
    shaped_by_h,
)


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
    """The start in the middle of l0, then N units of ascent (l1), descent (l1) and flat l2."""
    t = get_terrain("upslope_downstairs")
    unit = 2 * L1_M + L2_M
    assert t.height_m(0.49 * L0_M) == 0.0
    for n in (0, 9):
        x0 = 0.5 * L0_M + n * unit
        assert t.height_m(x0 - 0.01) == 0.0
        assert t.height_m(x0 + 0.5 * L1_M) == pytest.approx(STEP_RISE_M)  # mid-slope
        assert t.height_m(x0 + L1_M - 1e-6) == pytest.approx(2 * STEP_RISE_M, abs=1e-5)  # crest
        assert t.height_m(x0 + L1_M + 0.25 * L1_M) == pytest.approx(STEP_RISE_M)  # first tread
        assert t.height_m(x0 + 2 * L1_M + 0.5 * L2_M) == 0.0
    assert t.height_m(0.5 * L0_M + 10 * unit + 0.5) == 0.0  # after N = 10 units, the plane


def test_the_first_descent_starts_where_fig7_puts_it():
    """§4.6: the descent of stairs begins 2.4 s into the walk, about 1.2-1.6 m at 0.5-0.65 m/s."""
    t = get_terrain("upslope_downstairs")
    first_descent = next(f for f in t.features() if f.kind == "step_down")
    assert 1.2 <= first_descent.x_start_m <= 1.6


def test_features_list_every_riser_and_slope_in_order():
    stairs = get_terrain("up_downstairs").features()
    assert [f.kind for f in stairs[:5]] == ["step_up"] * 2 + ["step_down"] * 2 + ["step_up"]
    assert [f.x_start_m for f in stairs[:4]] == pytest.approx([0.5, 1.0, 1.5, 2.0])
    slopes = get_terrain("up_downslope").features()
    assert [(f.kind, f.x_start_m, f.x_end_m) for f in slopes[:2]] == [
        ("slope_up", 0.5, 1.5),
        ("slope_down", 1.5, 2.5),
    ]
    assert len(slopes) == 2 * 10
    assert get_terrain("flat").features() == ()
    assert [f.kind for f in get_terrain("stairs_down").features()] == ["step_down"] * 10


@pytest.mark.parametrize("name", CATALOGUE)
def test_built_surface_matches_height_function(name):
    """A ray cast down onto the built bodies lands on the analytic height."""
    t = get_terrain(name)
    c = connect_direct()
    t.build(c)
    xs = np.linspace(-1.5, 12.0, 60) + 0.013  # off the step edges
    hits = c.rayTestBatch([[x, 0.3, 10.0] for x in xs], [[x, 0.3, -10.0] for x in xs])
    measured = np.array([h[3][2] for h in hits])
    np.testing.assert_allclose(measured, t.height_m(xs), atol=2e-3)
    c.disconnect()


def test_the_rising_stairs_end_on_a_landing_not_a_drop():
    """Beyond the last of the ``STAIRS_COUNT`` risers the top tread runs on for ``LANDING_M``:
    a policy that climbs them all walks on (the robustness map's stairs)."""
    for riser in (0.05, 0.15):
        t = get_terrain("stairs_up", riser_m=riser)
        steps = t.features()
        assert [f.kind for f in steps] == ["step_up"] * STAIRS_COUNT
        top = STAIRS_COUNT * riser
        beyond = np.linspace(steps[-1].x_start_m + 0.01, steps[-1].x_start_m + LANDING_M, 50)
        np.testing.assert_allclose(t.height_m(beyond), top)
    assert get_terrain("stairs_up").digest() != get_terrain("stairs_up", riser_m=0.05).digest()


def test_beyond_the_side_edges_the_height_is_the_planes():
    """Interpretation 63: the pieces span ``WIDTH_M`` across y; beyond an edge a ray cast down
    lands on the plane, and ``height_m`` says so."""
    t = get_terrain("up_downstairs")
    c = connect_direct()
    t.build(c)
    xs = np.linspace(0.6, 8.0, 20) + 0.013
    for y in (WIDTH_M / 2 - 0.3, WIDTH_M / 2 + 0.3, -WIDTH_M / 2 - 0.3):
        hits = c.rayTestBatch([[x, y, 10.0] for x in xs], [[x, y, -10.0] for x in xs])
        measured = np.array([h[3][2] for h in hits])
        np.testing.assert_allclose(measured, t.height_m(xs, y), atol=2e-3)
    c.disconnect()
    assert np.all(t.height_m(xs, WIDTH_M / 2 + 0.3) == 0.0)
    assert np.any(t.height_m(xs, WIDTH_M / 2 - 0.3) > 0.1)


def test_spawn_is_above_terrain(make_quadruped):
    env = make_quadruped(terrain="stairs_down")
    _, info = env.reset(seed=0)
    assert info["base_position_m"][2] == pytest.approx(10 * STEP_RISE_M + 0.27)


def test_unknown_terrain_lists_catalogue():
    with pytest.raises(ValueError, match=r"unknown terrain 'moon'.*flat.*up_downslope"):
        get_terrain("moon")
    with pytest.raises(ValueError, match="slope angle"):
        get_terrain("slope_60")


def test_h_shapes_the_stairs_and_the_combined_terrains_only():
    shaped = {t for t in FIG5_TERRAINS if shaped_by_h(t)}
    assert shaped == {"up_downslope", "up_downstairs", "upslope_downstairs", "upstairs_downslope"}
