"""Study-level analysis read only from the results store: training curves with bootstrap
intervals (Fig. 5, Fig. 11), Table 5, success on a terrain, and the table of the paper's claims.

Definitions used throughout (also in docs/interpretations.md):

- *final reward* of a run: the mean return of the training episodes that end in the last 20 %
  of its training steps (episodes cut at checkpoints excluded), the "average reward" of §4.2-4.5.
- a claimed gain is *reproduced* when ours is at least half the paper's, *partly* when it has
  the paper's sign but less than half its size.
- *success on a terrain*: in that same window, at least 80 % of the episodes reach the time
  limit and the mean forward speed is at least half the desired speed.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .evaluation import PAPER_AVERAGE_SPEEDS_M_S
from .experiments import FIG5_TERRAINS, RunConfig, make_run_config
from .store import RunFolder, results_root

FINAL_WINDOW = 0.2
"""Share of the training steps, at the end, over which the final reward is averaged."""
SUCCESS_SURVIVAL = 0.8
SUCCESS_SPEED_FRACTION = 0.5


def run_episodes(config: RunConfig, root=None) -> pd.DataFrame | None:
    """The episodes of a complete run, labelled with its group, terrain, seed; None if absent."""
    folder = RunFolder(root, config.run_id)
    if not folder.complete:
        return None
    episodes = folder.episodes()
    return episodes.assign(
        group=config.group, terrain=config.terrain, seed=config.seed, algorithm=config.algorithm
    )


def final_window(episodes: pd.DataFrame, total_steps: int) -> pd.DataFrame:
    """Episodes ending in the last ``FINAL_WINDOW`` of training, cut episodes excluded."""
    late = episodes["end_step"] > (1 - FINAL_WINDOW) * total_steps
    window = episodes[late & (episodes["termination_reason"] != "cut")]
    return window if len(window) else episodes[late]


def final_reward(config: RunConfig, root=None) -> float | None:
    """The run's final reward (module docstring), or None when the run is not complete."""
    episodes = run_episodes(config, root)
    if episodes is None:
        return None
    return float(final_window(episodes, config.schedule.total_steps)["return"].mean())


def succeeded(config: RunConfig, root=None) -> bool | None:
    """Success on the run's terrain (module docstring), or None when not complete."""
    episodes = run_episodes(config, root)
    if episodes is None:
        return None
    w = final_window(episodes, config.schedule.total_steps)
    survived = np.mean(w["termination_reason"] == "timeout")
    speed = w["mean_speed_m_s"].mean()
    return bool(
        survived >= SUCCESS_SURVIVAL
        and speed >= SUCCESS_SPEED_FRACTION * config.env.desired_speed_m_s
    )


def bootstrap_interval(
    values: np.ndarray, confidence: float = 0.95, resamples: int = 2000, seed: int = 0
) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean; (nan, nan) for fewer than two values."""
    values = np.asarray(values, dtype=float)
    if len(values) < 2:
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    means = rng.choice(values, size=(resamples, len(values))).mean(axis=1)
    tail = (1 - confidence) / 2
    return float(np.quantile(means, tail)), float(np.quantile(means, 1 - tail))


def training_curve(configs: Iterable[RunConfig], root=None, bins: int = 40) -> pd.DataFrame | None:
    """Episode return against training step for runs that differ only in seed: per step bin the
    mean over seeds (each seed's mean in the bin) and a 95 % bootstrap interval across seeds."""
    configs = list(configs)
    per_seed = []
    for c in configs:
        e = run_episodes(c, root)
        if e is None:
            continue
        edges = np.linspace(0, c.schedule.total_steps, bins + 1)
        e = e.assign(bin=np.clip(np.digitize(e["end_step"], edges) - 1, 0, bins - 1))
        per_seed.append(e.groupby("bin")["return"].mean().rename(c.seed))
    if not per_seed:
        return None
    table = pd.concat(per_seed, axis=1)
    step = (table.index + 0.5) * configs[0].schedule.total_steps / bins
    rows = [
        {
            "step": s,
            "mean": np.nanmean(v),
            **dict(zip(("low", "high"), bootstrap_interval(v[~np.isnan(v)]), strict=True)),
            "seeds": int(np.sum(~np.isnan(v))),
        }
        for s, v in zip(step, table.to_numpy(), strict=True)
    ]
    return pd.DataFrame(rows)


def reward_constituents(config: RunConfig, root=None, bins: int = 20) -> pd.DataFrame | None:
    """Fig. 11: each weighted reward term's share of the total absolute reward, per step bin."""
    e = run_episodes(config, root)
    if e is None:
        return None
    terms = [c for c in e.columns if c.startswith("reward_")]
    edges = np.linspace(0, config.schedule.total_steps, bins + 1)
    e = e.assign(bin=np.clip(np.digitize(e["end_step"], edges) - 1, 0, bins - 1))
    sums = e.groupby("bin")[terms].sum().abs()
    shares = sums.div(sums.sum(axis=1), axis=0)
    shares.index = (shares.index + 0.5) * config.schedule.total_steps / bins
    shares.index.name = "step"
    return shares.rename(columns=lambda c: c.removeprefix("reward_"))


PAPER_TABLE5 = {"ddpg": 291.6, "td3": 7.11, "sac": 559.15}


def table5(profile: str, seeds: Iterable[int], root=None) -> pd.DataFrame:
    """Table 5: final reward of DDPG, TD3 and SAC in group 2 on flat ground, ours beside the
    paper's, mean over the seeds that exist."""
    rows = []
    for algorithm, paper in PAPER_TABLE5.items():
        found = [
            final_reward(make_run_config(2, "flat", s, profile, algorithm), root) for s in seeds
        ]
        values = [v for v in found if v is not None]
        rows.append(
            {
                "algorithm": algorithm.upper(),
                "paper_reward": paper,
                "our_reward": float(np.mean(values)) if values else None,
                "seeds": len(values),
                "profile": profile,
            }
        )
    return pd.DataFrame(rows)


# -- the claims table --------------------------------------------------------------------------
def _mean_final(group: int, terrain: str, profile: str, seeds, root, **kw) -> float | None:
    found = [final_reward(make_run_config(group, terrain, s, profile, **kw), root) for s in seeds]
    values = [v for v in found if v is not None]
    return float(np.mean(values)) if values else None


def _gain(new: float | None, old: float | None) -> float | None:
    if new is None or old is None or old == 0:
        return None
    return (new - old) / abs(old)


def _claim(claim, where, paper, ours, verdict, profile, seeds) -> dict[str, Any]:
    if verdict == "not yet run" and ours is not None:
        verdict = "incomplete: some runs missing"
    return {
        "claim": claim,
        "where": where,
        "paper": paper,
        "ours": ours,
        "profile": profile,
        "seeds": ",".join(map(str, seeds)),
        "verdict": verdict,
    }


def _verdict(ok: bool | None, partly: bool = False) -> str:
    if ok is None:
        return "not yet run"
    if ok:
        return "reproduced"
    return "partly" if partly else "not reproduced"


def claims_table(profile: str, seeds: Iterable[int], root=None) -> pd.DataFrame:
    """One row per claim of the paper, ours computed from the store wherever the runs exist."""
    seeds = list(seeds)
    rows = []
    f = {
        (g, t): _mean_final(g, t, profile, seeds, root)
        for g in (0, 1, 2, 3, 4, 5)
        for t in FIG5_TERRAINS
    }

    def gain_row(claim, where, paper_gain, new, old):
        g = _gain(f[new], f[old])
        ours = None if g is None else f"{100 * g:+.0f}% ({f[new]:.1f} vs {f[old]:.1f})"
        ok = None if g is None else g >= 0.5 * paper_gain / 100  # at least half the paper's gain
        verdict = _verdict(ok, partly=g is not None and g > 0)
        return _claim(claim, where, f"{paper_gain:+.0f}%", ours, verdict, profile, seeds)

    rows.append(
        gain_row(
            "49-D observation beats 37-D on flat ground (group 1 vs 0)",
            "§4.2",
            67,
            (1, "flat"),
            (0, "flat"),
        )
    )
    rows.append(
        gain_row(
            "GA-optimized reference beats a fixed one on flat (group 2 vs 1)",
            "§4.3",
            147,
            (2, "flat"),
            (1, "flat"),
        )
    )
    complex_terrains = [t for t in FIG5_TERRAINS if t != "flat"]
    success = {
        t: succeeded(make_run_config(2, t, seeds[0], profile), root) for t in complex_terrains
    }
    known = {t: s for t, s in success.items() if s is not None}
    ours = ", ".join(f"{t}: {'yes' if s else 'no'}" for t, s in known.items()) or None
    ok = None if len(known) < len(complex_terrains) else all(known.values())
    rows.append(
        _claim(
            "Group 2 succeeds on every complex terrain",
            "§4.3",
            "all",
            ours,
            _verdict(ok, partly=any(known.values())),
            profile,
            seeds[:1],
        )
    )
    for rule, group in (("uniform", 3), ("normal", 4)):
        pairs = [(t, f[(2, t)], f[(group, t)]) for t in ("flat", "up_downslope")]
        have = [(t, a, b) for t, a, b in pairs if a is not None and b is not None]
        ours = "; ".join(f"{t}: {a:.1f} vs {b:.1f}" for t, a, b in have) or None
        ok = None if len(have) < 2 else all(a > b for _, a, b in have)
        rows.append(
            _claim(
                f"GA beats {rule} updates (group 2 vs {group})",
                "§4.4",
                "higher fitness and reward",
                ours,
                _verdict(ok, partly=any(a > b for _, a, b in have)),
                profile,
                seeds,
            )
        )
        fails = succeeded(make_run_config(group, "up_downslope", seeds[0], profile), root)
        rows.append(
            _claim(
                f"{rule.capitalize()} updates fail on up-downslope",
                "§4.4",
                "training fails",
                None if fails is None else ("succeeded" if fails else "failed"),
                _verdict(None if fails is None else not fails),
                profile,
                seeds[:1],
            )
        )
    wins: list[tuple[str, float, float]] = []
    for t in FIG5_TERRAINS:
        ga, fixed = f[(5, t)], f[(0, t)]
        if ga is not None and fixed is not None:
            wins.append((t, ga, fixed))
    ok = None if len(wins) < len(FIG5_TERRAINS) else all(a > b for _, a, b in wins)
    rows.append(
        _claim(
            "Group 5 beats group 0 (GA helps the 37-D observation too)",
            "§4.5",
            "higher success",
            "; ".join(f"{t}: {a:.1f} vs {b:.1f}" for t, a, b in wins) or None,
            _verdict(ok, partly=any(a > b for _, a, b in wins)),
            profile,
            seeds,
        )
    )
    rows += _walking_claims(profile, seeds, root)
    t5 = table5(profile, seeds, root)
    have = t5.dropna(subset=["our_reward"])
    ours = "; ".join(f"{r.algorithm} {r.our_reward:.1f}" for r in have.itertuples()) or None
    ok = None
    if len(have) == 3:
        r = dict(zip(have["algorithm"], have["our_reward"], strict=True))
        ok = r["SAC"] > r["DDPG"] > r["TD3"]
    rows.append(
        _claim(
            "SAC > DDPG > TD3 inside the framework",
            "Table 5",
            "559.15 > 291.6 > 7.11",
            ours,
            _verdict(ok),
            profile,
            seeds,
        )
    )
    rows.append(
        _claim(
            "10 parallel agents halve the wall time",
            "§4.7",
            "8h35m → 4h26m",
            None,
            "not yet run",
            profile,
            seeds,
        )
    )
    shares = reward_constituents(make_run_config(2, "flat", seeds[0], profile), root)
    if shares is None:
        ours, ok = None, None
    else:
        early, late = shares.iloc[0], shares.iloc[-1]
        ours = (
            f"early largest: {early.idxmax()}; late largest two: "
            f"{', '.join(late.nlargest(2).index)}"
        )
        ok = early.idxmax() == "unexpected_contact" and set(late.nlargest(2).index) == {
            "velocity",
            "base_motion",
        }
    rows.append(
        _claim(
            "Reward constituents: R_u dominates early, R_v and R_b after convergence",
            "§5, Fig. 11",
            "R_u early; R_v, R_b late",
            ours,
            _verdict(ok),
            profile,
            seeds[:1],
        )
    )
    table = pd.DataFrame(rows)
    if profile == "smoke":
        ran = ~table["verdict"].isin(["not yet run", "incomplete: some runs missing"])
        table["verdict"] = table["verdict"].where(~ran, "smoke profile: not a result")
    return table


SIMILAR_POWER_FRACTION = 0.2
"""§4.6's "insignificant changes in power consumption", read as within 20 %."""
UPSTAIRS_TERRAINS = ("up_downstairs", "upstairs_downslope")
"""The Fig. 5 terrains with an ascent of stairs (Figs. 8-9: "upstairs" costs most)."""


def _push_claim(push_test: dict, profile: str, seeds) -> dict[str, Any]:
    """§4.6: the policy trained with pushes is stabler (smaller mean WSM) than the one trained
    without, both meeting the same pushes, at a power within ``SIMILAR_POWER_FRACTION``."""
    plain, pushed = push_test.get("0.5"), push_test.get("pushes")
    ours, ok, stabler = None, None, False
    if plain is not None and pushed is not None:
        stabler = pushed["mean_wsm_m"] < plain["mean_wsm_m"]
        power_change = pushed["mean_power_w"] / plain["mean_power_w"] - 1
        ok = stabler and abs(power_change) <= SIMILAR_POWER_FRACTION
        ours = (
            f"same pushes, trained with vs without: WSM {pushed['mean_wsm_m']:.3f} vs "
            f"{plain['mean_wsm_m']:.3f} m, power {power_change:+.0%}, falls "
            f"{pushed['falls']} vs {plain['falls']} of {pushed['episodes']}"
        )
    return _claim(
        "Training with pushes gives a smaller WSM under pushes at similar power",
        "§4.6, Fig. 6f-g",
        "better stability, power nearly unchanged",
        ours,
        _verdict(ok, partly=stabler),
        profile,
        seeds[:1],
    )


def _terrain_claim(data: dict, profile: str, seeds) -> dict[str, Any]:
    """Figs. 8-9: power and WSM are largest going upstairs; judged once every Fig. 5 terrain's
    group-2 run has been tested."""
    power = data.get("terrain_mean_power_w", {})
    wsm = {t: w for t, w in data.get("terrain_mean_wsm_m", {}).items() if w is not None}
    ours, ok, one = None, None, False
    if power and wsm:
        top_power = max(power, key=lambda t: power[t])
        top_wsm = max(wsm, key=lambda t: wsm[t])
        ours = (
            f"largest power: {top_power} ({power[top_power]:.0f} W); largest WSM: {top_wsm} "
            f"({wsm[top_wsm]:.3f} m); {len(power)} of {len(FIG5_TERRAINS)} terrains"
        )
        fell = [t for t, m in data.get("terrain_measures", {}).items() if m.get("fell")]
        if fell:
            ours += f"; fell within the test: {', '.join(fell)}"
        if set(power) == set(FIG5_TERRAINS):
            hits = [top_power in UPSTAIRS_TERRAINS, top_wsm in UPSTAIRS_TERRAINS]
            ok, one = all(hits), any(hits)
    return _claim(
        "Upstairs is the costliest terrain (power and WSM)",
        "Figs. 8-9",
        "upstairs largest",
        ours,
        _verdict(ok, partly=one),
        profile,
        seeds[:1],
    )


def walking_table_path(profile: str, root=None) -> Path:
    """Where the walking-performance notebook records its numbers."""
    return results_root(root) / "tables" / f"walking_{profile}.json"


def _walking_claims(profile: str, seeds, root) -> list[dict[str, Any]]:
    path = walking_table_path(profile, root)
    data = json.loads(path.read_text()) if path.exists() else {}
    speeds = data.get("speed_tracking", {})
    have = {float(k): v for k, v in speeds.items() if v is not None}
    ours = "; ".join(f"{k:g} → {v:.2f}" for k, v in sorted(have.items())) or None
    ok = None
    if len(have) == len(PAPER_AVERAGE_SPEEDS_M_S):
        ok = all(abs(have[v] - v) <= 0.2 * v for v in PAPER_AVERAGE_SPEEDS_M_S)
    rows = [
        _claim(
            "Speed tracking within 20 % of 0.5 / 1.5 / 2.5 m/s",
            "§4.6, Fig. 6c",
            "0.59 / 1.64 / 2.49 m/s",
            ours,
            _verdict(ok),
            profile,
            seeds[:1],
        )
    ]
    for key, claim, where, unit in (
        ("mean_power_w", "Power rises with speed", "§4.6, Fig. 6f", "{:.0f} W"),
        ("mean_wsm_m", "Stability falls with speed (WSM rises)", "§4.6, Fig. 6g", "{:.3f} m"),
    ):
        trend = [data.get(key, {}).get(str(v)) for v in PAPER_AVERAGE_SPEEDS_M_S]
        ok = None if None in trend else bool(np.all(np.diff(trend) > 0))
        ours = None if ok is None else " / ".join(unit.format(x) for x in trend)
        rows.append(_claim(claim, where, "rises", ours, _verdict(ok), profile, seeds[:1]))
    rows.append(_push_claim(data.get("push_test", {}), profile, seeds))
    rows.append(_terrain_claim(data, profile, seeds))
    return rows
