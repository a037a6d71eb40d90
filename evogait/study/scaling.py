"""§4.7 measured on this machine (Fig. 10's parallel training): one run trained by 1, 2 and 4
agents, its wall times and speed-ups, and Amdahl's law from the measured serial fraction."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pandas as pd

from evogait import paper
from evogait.learn.config import make_run_config
from evogait.learn.training import train
from evogait.store import machine_label, read_json, results_root, write_json
from evogait.study.data import final_reward, parallel_table_path
from evogait.study.stats import amdahl_speed_up, measured_serial_fraction


def measured_agent_counts(cores: int | None = None) -> tuple[int, ...]:
    """§4.7's agent counts on a machine of ``cores`` (default: this one's): one process, then
    2, 4, 8 … agents up to one per core. More agents than cores would be time-sliced, which
    measures the sharing of a core rather than the scaling §4.7 is about."""
    cores = cores or os.cpu_count() or 1
    return (1, *(2**k for k in range(1, cores.bit_length())))


def one_boot(sessions: list[dict[str, Any]]) -> bool | None:
    """Whether the training sessions of a measurement's runs all ran within one boot of one
    machine, the only condition under which their wall times compare (``store.machine``): None
    where a session recorded no boot (runs trained before boots were recorded)."""
    boots = [s.get("machine", {}).get("boot_id") for s in sessions]
    if not boots or None in boots:
        return None
    return len(set(boots)) == 1


def agents_repeat_agent_0(episodes: pd.DataFrame) -> bool:
    """Whether another agent's training episodes repeat agent 0's, return and length alike, as
    far as both go: the mark of a team whose agents explored with one random stream (runs
    trained before each agent's learner took the agent's own seed)."""
    if "agent" not in episodes:
        return False
    by_agent = {a: e[["return", "length"]].to_numpy() for a, e in episodes.groupby("agent")}
    lead = by_agent.pop(0)
    for other in by_agent.values():
        n = min(len(lead), len(other))
        if n and (lead[:n] == other[:n]).all():
            return True
    return False


def parallel_store(profile: str, root=None) -> Path:
    """The store of §4.7's measurement: its own, so that its single-process run is trained beside
    the parallel ones (the grid's run of the same id was timed beside other runs)."""
    return results_root(root) / "parallel" / profile


def measure_parallel(
    profile: str,
    terrain: str = "flat",
    seed: int = 0,
    agents: tuple[int, ...] | None = None,
    root=None,
    progress: bool = True,
) -> pd.DataFrame:
    """§4.7 on this machine: group 2 on ``terrain`` trained to the profile's steps by one process
    and by each count of ``agents`` (default ``measured_agent_counts()``), one after another, into
    ``parallel_store`` (a run already complete there is read, not retrained). Per count: wall time,
    steps/s, speed-up, final reward, the time in reference updates and its speed-up (the agents
    share their fitness episodes), the efficiency of the training outside them (its single-process
    time over N times its time with N agents) and the CPU. The serial fraction is the one that the
    speed-up of the most agents run side by side implies (``measured_serial_fraction``); Amdahl's
    law from it gives each count's speed-up and the paper's 10 agents' (a projection).

    Records the claims' input, ``tables/parallel_<profile>.json``: the seed, the most agents that
    this machine's cores run side by side against one process, and whether all the runs trained on
    one CPU model (``same_cpu``) and within one boot (``one_boot``): a run resumed in a later
    session, or the terrain's runs trained in two, are timed on machines whose speeds need not
    agree; and whether every team's agents collected experience of their own
    (``independent_agents``, ``agents_repeat_agent_0``)."""
    store = parallel_store(profile, root)
    rows = []
    agents = agents or measured_agent_counts()
    cpus: set[str] = set()
    sessions: list[dict[str, Any]] = []
    for n in agents:
        try:
            config = make_run_config(2, terrain, seed, profile, agents=n)
        except ValueError as e:  # the profile's steps cannot be shared by n agents
            print(f"{n} agents left out: {e}")
            continue
        folder = train(config, store, progress)
        summary = folder.summary()
        run_sessions = folder.provenance()["sessions"]
        run_cpus = {str(machine_label(s["machine"])) for s in run_sessions}
        cpus |= run_cpus
        sessions += run_sessions
        rows.append(
            {
                "agents": n,
                "wall_time_s": summary["wall_time_s"],
                "steps_per_s": summary["training_steps"] / summary["wall_time_s"],
                "final_reward": final_reward(config, store),
                "reference_update_s": summary.get("reference_update_s"),
                "cpu": ", ".join(sorted(run_cpus)),
                "agents_repeat_agent_0": agents_repeat_agent_0(folder.episodes()),
                "run_id": config.run_id,
            }
        )
    table = pd.DataFrame(rows).set_index("agents")
    single = table.loc[1]
    table["speed_up"] = single["wall_time_s"] / table["wall_time_s"]
    table["reference_update_speed_up"] = single["reference_update_s"] / table["reference_update_s"]
    rest = table["wall_time_s"] - table["reference_update_s"]
    table["rest_efficiency"] = rest.loc[1] / (table.index * rest)
    measured: dict[str, Any] = {
        "single_s": float(single["wall_time_s"]),
        "seed": seed,
        "seeds": 1,
        "same_cpu": len(cpus) == 1,
        "one_boot": one_boot(sessions),
        "independent_agents": not table["agents_repeat_agent_0"].any(),
        "cores": os.cpu_count(),
    }
    side_by_side = [n for n in table.index if 1 < n <= (os.cpu_count() or 1)]
    if side_by_side:
        n = max(side_by_side)
        serial = measured_serial_fraction(float(table.loc[n, "speed_up"]), n)
        table["amdahl_speed_up"] = amdahl_speed_up(serial, table.index)
        measured |= {
            "agents": n,
            "parallel_s": float(table.loc[n, "wall_time_s"]),
            "serial_fraction": serial,
            "projected_speed_up": {
                str(paper.PARALLEL_AGENTS): amdahl_speed_up(serial, paper.PARALLEL_AGENTS)
            },
        }
    path = parallel_table_path(profile, root)
    recorded = read_json(path) if path.exists() else {}
    write_json(path, {**recorded, terrain: measured})
    return table
