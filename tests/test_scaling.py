"""§4.7's measurement plan and its law (``study.scaling``, ``study.stats``), without training."""

import pandas as pd
import pytest

from evogait.study.scaling import agents_repeat_agent_0, measured_agent_counts, one_boot
from evogait.study.stats import amdahl_speed_up, measured_serial_fraction


@pytest.mark.parametrize(
    ("cores", "counts"),
    [
        (1, (1,)),
        (2, (1, 2)),
        (3, (1, 2)),
        (4, (1, 2, 4)),
        (10, (1, 2, 4, 8)),
        (16, (1, 2, 4, 8, 16)),
    ],
)
def test_agent_counts_stop_at_one_agent_per_core(cores, counts):
    assert measured_agent_counts(cores) == counts


def test_the_serial_fraction_of_a_measured_speed_up_gives_it_back_by_amdahls_law():
    serial = measured_serial_fraction(1.59, 2)
    assert 0 < serial < 1
    assert amdahl_speed_up(serial, 2) == pytest.approx(1.59)
    assert amdahl_speed_up(serial, 10) < 1 / serial


def session(boot):
    return {"machine": {"processor": "AMD EPYC", "boot_id": boot}}


@pytest.mark.parametrize(
    ("sessions", "verdict"),
    [
        ([session("a"), session("a"), session("a")], True),  # one boot, a run resumed in it
        ([session("a"), session("b")], False),  # a run resumed, or its partner trained, later
        ([session("a"), {"machine": {"processor": "AMD EPYC"}}], None),  # recorded before boots
        ([], None),
    ],
)
def test_a_measurement_is_one_boots_only_when_every_session_recorded_the_same_boot(
    sessions, verdict
):
    assert one_boot(sessions) is verdict


def episodes(agent_returns):
    rows = [
        {"agent": agent, "return": r, "length": 500}
        for agent, returns in agent_returns.items()
        for r in returns
    ]
    return pd.DataFrame(rows)


@pytest.mark.parametrize(
    ("table", "verdict"),
    [
        (episodes({0: [1.0, 2.0, 3.0], 1: [1.0, 2.0]}), True),  # one stream, agent 1 behind
        (episodes({0: [1.0, 2.0], 1: [1.0, 2.5]}), False),
        (episodes({0: [1.0, 2.0], 1: [1.0, 2.0], 2: [4.0]}), True),  # one of three repeats
        (pd.DataFrame({"return": [1.0], "length": [500]}), False),  # a single-process run
    ],
)
def test_a_team_whose_agent_repeats_agent_0s_episodes_is_marked(table, verdict):
    assert agents_repeat_agent_0(table) is verdict
