"""The resolved run configuration: §4.3's schedule, fitness episodes sized to the terrain, the GA's
search space, and a RunConfig that is complete and cannot contradict itself."""

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from evogait.gait.reference import ReferenceConfig, ReferenceGenerator
from evogait.gait.trajectory import TrajectoryParams, initial_markers, leg_ik, max_foot_lift_m
from evogait.learn.config import (
    PROFILES,
    SETUP_VERSION,
    RunConfig,
    fitness_episode_steps,
    make_run_config,
    marker_offset_bounds,
    parse_run_id,
)
from evogait.sim.env import EnvConfig
from evogait.sim.robot import GO1

REPO = Path(__file__).resolve().parents[1]


def test_paper_schedule_is_10k_then_every_multiple_of_50k():
    """§4.3: "updated for the first time when the total number of training steps reaches 10,000,
    and then updated again every 50,000 steps"; §5 names the update "at the 100,000th step"."""
    steps = PROFILES["paper"].update_steps()
    assert steps[:4] == [10_000, 50_000, 100_000, 150_000]
    assert steps[-1] == 950_000 and len(steps) == 20
    assert PROFILES["quick"].update_steps() == [5_000, 25_000, 50_000, 75_000, 100_000, 125_000]


def test_fitness_episodes_reach_the_first_ascent_and_descent():
    """A candidate walking at V_d meets the first flight down with its whole body."""
    quick = PROFILES["quick"]
    dt, startup = EnvConfig().control_period_s, ReferenceConfig().startup_s
    steps = fitness_episode_steps("up_downstairs", 0.5, quick, dt, startup)
    walked_m = 0.5 * (steps * dt - startup)
    assert walked_m >= 2.0 + 0.38  # the last riser of the first descent, plus the body
    assert fitness_episode_steps("flat", 0.5, quick, dt, startup) == quick.ec_steps_range[0]
    assert (
        fitness_episode_steps("up_downstairs", 0.1, quick, dt, startup) == quick.ec_steps_range[1]
    )
    assert make_run_config(2, "up_downstairs", 0, "quick").update.fitness_steps == steps


def test_the_ga_search_space_reaches_a_higher_swing_and_stays_within_the_leg():
    lower, upper = marker_offset_bounds(ReferenceConfig(), "go1")
    markers = initial_markers(TrajectoryParams())
    apex_z = markers[3, 1] + upper[7]  # p4, the swing apex, raised as far as allowed
    assert apex_z == pytest.approx(max_foot_lift_m(GO1), abs=1e-6)
    assert apex_z > 0.15 + GO1.legs.foot_radius_m  # over a riser of h = 0.15 m
    # the highest apex allowed is reachable by the IK within the knee's limit
    ref = ReferenceGenerator.for_robot(GO1)
    nominal = ref._nominal_feet[0]
    knee = leg_ik(nominal + np.array([0.0, 0.0, apex_z - 1e-4]), GO1.legs, -1)[2]
    assert knee >= GO1.legs.knee_min_rad
    optimizer = make_run_config(2, "flat", 0, "smoke").update.make_optimizer(seed=0)
    for _ in range(3):
        population = optimizer.ask()
        assert np.all(population >= np.array(lower)) and np.all(population <= np.array(upper))
        optimizer.tell(np.arange(len(population), dtype=float))


@pytest.mark.parametrize(
    "change",
    [
        lambda c: replace(c, reference=replace(c.reference, period_s=0.5)),
        lambda c: replace(
            c,
            reference=replace(
                c.reference, trajectory=replace(c.reference.trajectory, clearance_m=0.1)
            ),
        ),
        lambda c: replace(
            c, update=replace(c.update, optimizer={**c.update.optimizer, "initial_sigma": 0.03})
        ),
        lambda c: replace(c, update=replace(c.update, selection="paper")),
        lambda c: replace(c, update=replace(c.update, fitness_steps=40)),
        lambda c: replace(c, env=replace(c.env, max_tilt_rad=1.0)),
        lambda c: replace(c, env=replace(c.env, action_scale_rad=0.2)),
    ],
)
def test_a_changed_setting_changes_the_run_id(change):
    base = make_run_config(2, "flat", 0, "smoke")
    changed = change(base)
    assert changed.run_id != base.run_id
    assert RunConfig.from_dict(json.loads(json.dumps(changed.to_dict()))) == changed


def test_a_run_config_resolves_its_schedule_and_environment():
    config = RunConfig(group=2, terrain="slope_15", seed=0, profile="paper")
    assert config.schedule == PROFILES["paper"]
    assert config.env.terrain == "slope_15" and config.env.observation_dim == 49
    assert config.update.optimizer["population_size"] == 40
    assert RunConfig(group=1, terrain="flat", seed=0, profile="quick").update is None


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"schedule": PROFILES["smoke"]}, "schedule does not match profile 'paper'"),
        ({"env": EnvConfig(terrain="flat")}, r"env.terrain = 'flat' contradicts"),
        ({"env": EnvConfig(terrain="slope_15", observation_dim=37)}, "env.observation_dim"),
        ({"seed": -1}, r"seed must be an integer in \[0, 4294967295\]"),
        ({"desired_speed_m_s": float("nan")}, "desired_speed_m_s must be a number in"),
        ({"desired_speed_m_s": -3.0}, "desired_speed_m_s must be a number in"),
    ],
)
def test_a_contradictory_run_config_is_refused(kwargs, message):
    args = {"group": 2, "terrain": "slope_15", "seed": 0, "profile": "paper", **kwargs}
    with pytest.raises(ValueError, match=message):
        RunConfig(**args)


def test_a_fixed_reference_group_has_no_update_settings():
    update = make_run_config(2, "flat", 0, "smoke").update
    with pytest.raises(ValueError, match="group 1 has a fixed reference"):
        RunConfig(group=1, terrain="flat", seed=0, profile="smoke", update=update)
    with pytest.raises(ValueError, match="unknown selection 'vote'"):
        make_run_config(2, "flat", 0, "smoke", selection="vote")


def test_speed_and_pushes_show_in_the_run_id():
    assert "-v1.5-" in make_run_config(2, "flat", 0, "smoke", desired_speed_m_s=1.5).run_id
    assert "-push-" in make_run_config(2, "flat", 0, "smoke", pushes=True).run_id
    assert make_run_config(2, "flat", 0, "smoke").run_id.startswith("g2-flat-sac-s0-smoke-")


@pytest.mark.parametrize(
    "choices",
    [
        {},
        {"desired_speed_m_s": 1.5, "pushes": True},
        {"agents": 2, "h_reading": "flight"},
        {"algorithm": "td3"},
    ],
    ids=["default", "speed-pushes", "agents-flight", "td3"],
)
def test_a_run_id_reads_back_as_its_choices(choices):
    config = make_run_config(2, "upslope_downstairs", 7, "smoke", **choices)
    parts = parse_run_id(config.run_id)
    assert (parts.group, parts.terrain, parts.seed, parts.profile) == (
        2,
        "upslope_downstairs",
        7,
        "smoke",
    )
    assert parts.algorithm == config.algorithm and parts.agents == config.agents
    assert parts.desired_speed_m_s == config.desired_speed_m_s and parts.pushes == config.pushes
    assert parts.h_reading == config.h_reading
    named = {"desired_speed_m_s": "speed", "h_reading": "h_reading", "algorithm": "algorithm"}
    assert parts.variations() == {named.get(k, k) for k in choices}
    assert parse_run_id("fig5b_quick") is None and parse_run_id(config.run_id + "x") is None


ARCHIVED_SETUP_2 = sorted((REPO / "results" / "archive" / "setup-2" / "runs").glob("*/config.json"))


@pytest.mark.parametrize("path", ARCHIVED_SETUP_2, ids=lambda p: p.parent.name)
def test_the_set_up_change_changes_every_run_id(path):
    """A run of set-up 2 is refused with a reason, and the same choices under this set-up get
    another id: runs of two set-ups never share an id or a table."""
    data = json.loads(path.read_text())
    with pytest.raises(ValueError, match="set-up 2 or earlier.*results/archive"):
        RunConfig.from_dict(data)
    now = RunConfig.from_dict({**data, "setup": SETUP_VERSION})
    assert now.run_id != path.parent.name
    assert now.run_id.rsplit("-", 1)[0] == path.parent.name.rsplit("-", 1)[0]


def test_a_run_of_another_set_up_is_refused():
    with pytest.raises(ValueError, match=f"computes set-up {SETUP_VERSION}"):
        RunConfig(2, "flat", 0, "quick", setup=SETUP_VERSION - 1)


def test_set_up_4_ids_are_pinned():
    """A run's id is its configuration's: a change that moves it strands the runs in the store."""
    assert make_run_config(2, "flat", 0, "quick").run_id == "g2-flat-sac-s0-quick-09d8ea8e"


def test_h_read_as_a_flight_is_a_named_setting_of_the_run():
    """Fig. 4's h as the rise of a flight of two risers (0.075 m each) instead of one riser."""
    riser = make_run_config(2, "up_downstairs", 0, "quick")
    flight = make_run_config(2, "up_downstairs", 0, "quick", h_reading="flight")
    assert "h_reading" not in riser.to_dict() and "h_reading" not in riser.to_dict()["env"]
    assert flight.to_dict()["h_reading"] == flight.env.h_reading == "flight"
    assert "-hflight-s0-quick-" in flight.run_id and flight.run_id != riser.run_id
    assert RunConfig.from_dict(flight.to_dict()) == flight
    from evogait.sim.terrain import get_terrain

    up = get_terrain("up_downstairs", "flight")
    first = up.features()[0].x_start_m
    assert up.height_m(first + 0.25) == pytest.approx(0.075)
    assert up.height_m(first + 0.75) == pytest.approx(0.15)
    slope = get_terrain("upstairs_downslope", "flight")
    assert max(slope.height_m(np.linspace(0, 5, 501))) == pytest.approx(0.15)
    with pytest.raises(
        ValueError, match=r"unknown h_reading 'step'; choose one of \['riser', 'flight'\]"
    ):
        make_run_config(2, "up_downstairs", 0, "quick", h_reading="step")
