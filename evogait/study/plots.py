"""The paper's figures, one function per panel.

Each panel function takes the data or objects it draws and an optional matplotlib Axes (a new
figure's when omitted) and returns the Axes. ``save_figure`` writes a finished figure as PNG and
SVG into ``results/figures/`` (or a given folder).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from evogait import paper
from evogait.gait.reference import ReferenceGenerator
from evogait.gait.trajectory import MARKER_PHASES, nominal_foot_position, sample
from evogait.sim.measures import first_riser_x_m
from evogait.sim.robot import JOINTS_PER_LEG, LEG_NAMES, NUM_JOINTS, get_robot, side_sign
from evogait.sim.terrain import Terrain
from evogait.store import atomic_write, results_root
from evogait.study.stats import amdahl_speed_up, performance_profile

FIGURE_FORMATS: tuple[str, ...] = ("png", "svg")
"""The files ``save_figure`` writes for every figure."""

FRONT_LEG_JOINTS: tuple[tuple[str, str, int], ...] = tuple(
    (leg, joint, LEG_NAMES.index(leg) * JOINTS_PER_LEG + offset)
    for leg in ("FR", "FL")
    for joint, offset in (("hip", 1), ("knee", 2))
)
"""(leg, joint, index into the 12 joint angles) of the four joints of Fig. 6(a)."""

_SAMPLES_PER_PERIOD = 200


def plot_foot_trajectory(
    reference: ReferenceGenerator,
    ax: Axes | None = None,
    label: str = "RBFN output",
    show_markers: bool = True,
    leg: int = 0,
    color: str | None = None,
) -> Axes:
    """Fig. 3: one leg's foot offset, x against z, over one period of ``reference``.

    Draws the RBFN output as a solid line and, with ``show_markers``, the markers P_I + v_a as
    circles and the dense marker curve φ through them (what the RBFN is fitted to) dashed, all in
    one colour. Returns the Axes.
    """
    ax = _axes(ax)
    times = np.linspace(0.0, reference.period_s, _SAMPLES_PER_PERIOD + 1)
    feet = reference.foot_offsets_at(times)[:, leg, :]
    (line,) = ax.plot(feet[:, 0], feet[:, 1], color=color, label=label)
    if show_markers:
        colour = line.get_color()
        markers = reference.markers()
        curve = sample(markers, np.linspace(0.0, 1.0, _SAMPLES_PER_PERIOD + 1), MARKER_PHASES)
        ax.plot(curve[:, 0], curve[:, 1], linestyle="--", color=colour, linewidth=1.0)
        ax.plot(
            markers[:, 0],
            markers[:, 1],
            linestyle="none",
            marker="o",
            markerfacecolor="none",
            color=colour,
        )
    ax.set_xlabel(f"{LEG_NAMES[leg]} foot x offset [m]")
    ax.set_ylabel(f"{LEG_NAMES[leg]} foot z offset [m]")
    ax.set_aspect("equal", adjustable="datalim")
    return ax


def plot_front_leg_joint_references(
    reference: ReferenceGenerator,
    duration_s: float = 2.0,
    ax: Axes | None = None,
    actual: Mapping[str, np.ndarray] | None = None,
) -> Axes:
    """Fig. 6(a): hip and knee angles of the two front legs over ``duration_s`` seconds.

    The reference a_ref(t) on the CPG's limit cycle is drawn in light lines; ``actual``, a
    mapping with ``"time_s"`` (n,) and ``"joint_positions_rad"`` (n, 12), in dark lines of the
    same colours. Returns the Axes.
    """
    if duration_s <= 0:
        raise ValueError(f"duration_s must be positive, got {duration_s}")
    ax = _axes(ax)
    steps = max(2, round(_SAMPLES_PER_PERIOD * duration_s / reference.period_s))
    times = np.linspace(0.0, duration_s, steps + 1)
    targets = reference.joint_targets_at(times)
    if actual is not None:
        actual_time = np.asarray(actual["time_s"], dtype=float)
        actual_angles = np.asarray(actual["joint_positions_rad"], dtype=float)
        if actual_time.ndim != 1 or actual_angles.shape != (len(actual_time), NUM_JOINTS):
            raise ValueError(
                f"actual needs time_s (n,) and joint_positions_rad (n, {NUM_JOINTS}), got "
                f"{actual_time.shape} and {actual_angles.shape}"
            )
    for i, (leg, joint, index) in enumerate(FRONT_LEG_JOINTS):
        colour = f"C{i}"
        ax.plot(times, targets[:, index], color=colour, alpha=0.35, label=f"{leg} {joint} ref")
        if actual is not None:
            ax.plot(actual_time, actual_angles[:, index], color=colour, label=f"{leg} {joint}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("joint angle [rad]")
    legend_outside(ax, ncol=2)
    return ax


def plot_training_curve(
    curve: pd.DataFrame, ax: Axes | None = None, label: str = "", color: str | None = None
) -> Axes:
    """Fig. 5(b)-(d), (f): episode return over training steps, mean across seeds with its 95 %
    bootstrap interval shaded where more than one seed exists (``data.training_curve``)."""
    ax = _axes(ax)
    (line,) = ax.plot(curve["step"], curve["mean"], label=label, color=color)
    if curve["seeds"].max() > 1:
        ax.fill_between(
            curve["step"],
            curve["low"],
            curve["high"],
            color=line.get_color(),
            alpha=0.2,
            linewidth=0,
        )
    ax.set_xlabel("training step")
    ax.set_ylabel("episode reward")
    return ax


def plot_group_comparison(
    curves: Mapping[str, Mapping[int, pd.DataFrame]], groups: Sequence[int], title: str = ""
) -> Figure:
    """One panel of Fig. 5(b)-(d), (f): a column per terrain (the keys of ``curves``), in it a
    curve per group with its band over seeds (``data.group_curves``); a terrain that waits for
    some groups' runs names them, one that has none of them says so instead of a plot."""
    terrains = list(curves)
    fig, axes = plt.subplots(1, len(terrains), figsize=(3.2 * len(terrains), 3), squeeze=False)
    for ax, terrain in zip(axes[0], terrains, strict=True):
        found = curves[terrain]
        for g, curve in found.items():
            plot_training_curve(curve, ax, label=f"group {g}", color=f"C{g}")
        waiting = [f"group {g}" for g in groups if g not in found]
        if not found:
            plot_not_yet_run(ax, waiting)
        elif waiting:
            ax.text(
                0.02,
                0.02,
                f"not yet run: {', '.join(waiting)}",
                transform=ax.transAxes,
                fontsize="x-small",
                color="0.3",
            )
        ax.set_title(terrain, fontsize="small")
    drawn = [ax for ax in axes[0] if ax.get_legend_handles_labels()[0]]
    if drawn:
        legend_outside(axes[0][-1], handles=drawn[0].get_legend_handles_labels()[0])
    fig.suptitle(title, fontsize="small")
    fig.tight_layout()
    return fig


def plot_training_returns(episodes: pd.DataFrame, axes=None, window: int = 10) -> np.ndarray:
    """One run's training episodes (``RunFolder.episodes``): on the left each episode's return
    and its trailing mean over ``window`` episodes, on the right the trailing mean of each
    weighted reward term's per-episode sum (Table 1's terms, as Fig. 11 reads them)."""
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(11, 3.5))
    left, right = np.asarray(axes, dtype=object).ravel()
    steps = episodes["end_step"]
    left.plot(steps, episodes["return"], ".", alpha=0.4)
    left.plot(steps, episodes["return"].rolling(window, min_periods=1).mean())
    left.set(xlabel="training step", ylabel="episode reward")
    for column in [c for c in episodes.columns if c.startswith("reward_")]:
        right.plot(
            steps,
            episodes[column].rolling(window, min_periods=1).mean(),
            label=column.removeprefix("reward_"),
        )
    right.set(xlabel="training step", ylabel="per-episode sum")
    right.legend(fontsize="small")
    return np.array([left, right], dtype=object)


CANDIDATE_STYLES = (("search", "."), ("baseline", "k_"), ("reevaluation", "rx"))
"""How each phase of a reference update's fitness episodes (``candidates.csv``) is drawn."""


def plot_update_fitness(candidates: pd.DataFrame, ax: Axes | None = None) -> Axes:
    """Every fitness episode of a run's reference updates (Algorithm 1 and Algorithm 2) at the
    training step of its update: the optimizer's candidates, the current reference's baseline and
    the paired re-evaluations."""
    ax = _axes(ax)
    for phase, style in CANDIDATE_STYLES:
        rows = candidates[candidates["phase"] == phase]
        ax.plot(rows["step"], rows["fitness"], style, alpha=0.5, label=phase)
    ax.set(xlabel="training step of the update", ylabel="fitness (episode reward)")
    ax.legend()
    return ax


def plot_group_averages(table: pd.DataFrame, ax: Axes | None = None) -> Axes:
    """Fig. 5(e): final reward per terrain (rows) and group (columns) as grouped bars."""
    ax = _axes(ax)
    table.plot.bar(ax=ax, rot=30)
    ax.set_xlabel("")
    ax.set_ylabel("final reward")
    legend_outside(ax, title="group")
    return ax


def plot_reward_constituents(shares: pd.DataFrame, ax: Axes | None = None) -> Axes:
    """Fig. 11: each reward term's share of the total absolute reward over training, stacked."""
    ax = _axes(ax)
    ax.stackplot(shares.index, shares.to_numpy().T, labels=list(shares.columns), alpha=0.85)
    ax.set_xlabel("training step")
    ax.set_ylabel("share of |reward|")
    ax.set_ylim(0, 1)
    legend_outside(ax)
    return ax


def plot_aggregates(table: pd.DataFrame, scores: Mapping[int, np.ndarray], axes=None) -> np.ndarray:
    """Aggregates across terrains (``claims.aggregates``): left, each group's IQM of the
    normalised final reward with its 95 % interval and each comparison's probability of
    improvement; right, the performance profiles (share of runs above τ). Returns the axes."""
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(10, 3.5))
    left, right = axes
    labels, values, errors = [], [], []
    for _, row in table.iterrows():
        labels.append(f"{row['metric']} {row['groups']}")
        values.append(row["value"])
        errors.append([row["value"] - row["low"], row["high"] - row["value"]])
    y = np.arange(len(labels))
    err = np.nan_to_num(np.array(errors, dtype=float).T) if errors else None
    left.errorbar(values, y, xerr=err, fmt="o", capsize=3)
    left.set_yticks(y, labels)
    left.axvline(0.5, color="0.7", lw=0.8, ls=":")
    left.set(xlabel="IQM (share of the reward ceiling) / probability of improvement")
    taus = np.linspace(0.0, 1.0, 101)
    for group, group_scores in scores.items():
        if len(group_scores):
            right.plot(taus, performance_profile(group_scores, taus), label=f"group {group}")
    right.set(xlabel="τ (share of the reward ceiling)", ylabel="share of runs above τ")
    if right.lines:
        right.legend(fontsize="small")
    return np.asarray(axes)


def plot_episode_ends(
    episodes: pd.DataFrame, terrain: Terrain, ax: Axes | None = None, bin_m: float = 0.05
) -> Axes:
    """Where training episodes end along x (``distance_m`` from the start at x = 0), stacked
    by termination reason (episodes cut at checkpoints left out), with the terrain's risers
    and slopes marked: a fall test that fires at a feature shows as a peak on its line."""
    ax = _axes(ax)
    ended = episodes[episodes["termination_reason"] != "cut"]
    x = ended["distance_m"].to_numpy(dtype=float)
    low = min(0.0, float(np.floor(x.min() / bin_m) * bin_m)) if len(x) else 0.0
    high = max(bin_m, float(np.ceil(x.max() / bin_m) * bin_m)) if len(x) else bin_m
    edges = np.arange(low, high + bin_m / 2, bin_m)
    reasons = sorted(ended["termination_reason"].unique())
    groups = [x[ended["termination_reason"].to_numpy() == r] for r in reasons]
    if groups:
        ax.hist(groups, bins=list(edges), stacked=True, label=reasons)
    for f in terrain.features():
        if f.x_start_m <= high:
            ax.axvline(f.x_start_m, color="0.5", lw=0.8, ls="--")
    ax.set(xlabel="x where the episode ended [m]", ylabel="episodes", title=terrain.name)
    if groups:
        ax.legend(fontsize="small")
    return ax


def plot_swing_lifts(
    updates: Mapping[str, pd.DataFrame],
    levels_m: Mapping[str, float],
    end_step: int,
    ax: Axes | None = None,
) -> Axes:
    """How the reference updates reshaped the swing: per run (``updates``: label →
    ``evaluation.reference_updates``), the commanded swing lift above the stance of the
    reference in force against the training step up to ``end_step``, kept references (no
    candidate accepted) marked x; ``levels_m`` (label → height) drawn as dotted lines, such as
    the risers. Returns the Axes."""
    ax = _axes(ax)
    for i, (label, table) in enumerate(updates.items()):
        steps = [*table["step"], end_step]
        lifts = [*table["swing_lift_m"], table["swing_lift_m"].iloc[-1]]
        ax.step(steps, lifts, where="post", color=f"C{i}", label=label)
        kept = table[table["kept"]]
        ax.plot(kept["step"], kept["swing_lift_m"], "x", color=f"C{i}")
    for label, height in levels_m.items():
        ax.axhline(height, color="0.4", lw=0.8, ls=":")
        ax.annotate(
            label,
            (0, height),
            xycoords=("axes fraction", "data"),
            fontsize="small",
            va="bottom",
            color="0.3",
        )
    ax.set(xlabel="training step", ylabel="commanded swing lift above the stance [m]")
    legend_outside(ax)
    return ax


def save_figure(fig: Figure, name: str, folder: str | Path | None = None) -> list[Path]:
    """Write ``fig`` as ``<name>.png`` and ``<name>.svg`` into ``folder`` (when None or empty,
    ``figures/`` under the store's root), each atomically; returns the paths. The SVG carries
    no date and fixed element ids, so an unchanged figure rewrites the same bytes."""
    target = Path(folder) if folder else results_root() / "figures"
    target.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt in FIGURE_FORMATS:
        path = target / f"{name}.{fmt}"
        metadata = {"Date": None} if fmt == "svg" else None

        def write(tmp, fmt=fmt, metadata=metadata):
            with plt.rc_context({"svg.hashsalt": name}):
                fig.savefig(tmp, format=fmt, bbox_inches="tight", metadata=metadata)

        atomic_write(path, write)
        paths.append(path)
    return paths


def _axes(ax: Axes | None) -> Axes:
    """``ax``, or the Axes of a new figure."""
    if ax is not None:
        return ax
    _, new = plt.subplots()
    return new


def legend_outside(ax: Axes, **kwargs: Any) -> None:
    """The Axes' legend to the right of it, where it cannot cover data (``save_figure`` crops
    to the drawn extent, legend included)."""
    ax.legend(
        fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0, **kwargs
    )


def plot_not_yet_run(ax: Axes, missing: list[str], what: str = "") -> Axes:
    """An empty panel that says which runs it waits for, instead of a panel left out."""
    ax.set_axis_off()
    lines = "\n".join(missing[:8]) + (
        f"\n… and {len(missing) - 8} more" if len(missing) > 8 else ""
    )
    ax.text(
        0.5,
        0.5,
        f"not yet run{f': {what}' if what else ''}\n{lines}",
        ha="center",
        va="center",
        fontsize="small",
        color="0.3",
        transform=ax.transAxes,
    )
    return ax


# -- §4.6 walking performance (Fig. 6, Fig. 7, Fig. 8, Fig. 9) -----------------------------------
# The panels take traces: mappings of per-step arrays as ``evaluation.evaluate_run`` returns
# them (``time_s``, ``roll_pitch_yaw_rad``, ``power_w``, ``wsm_m``, ...), one per condition.

Trace = Mapping[str, np.ndarray]

POWER_WINDOW_S = 0.4
"""Fig. 6(f)/(m), 8: power is shown as a trailing mean over one gait period (T = 0.4 s); Fig. 7
shows the per-step ("instantaneous") value."""


def trailing_mean(values: np.ndarray, window: int) -> np.ndarray:
    """The mean of each value and the ``window`` − 1 before it (fewer at the start)."""
    values = np.asarray(values, dtype=float)
    if window <= 1 or len(values) == 0:
        return values.copy()
    sums = np.cumsum(np.concatenate([[0.0], values]))
    ends = np.arange(1, len(values) + 1)
    starts = np.maximum(0, ends - window)
    return (sums[ends] - sums[starts]) / (ends - starts)


def _com_height_m(trace: Trace) -> np.ndarray:
    com = trace.get("com_position_m", trace["base_position_m"])
    return np.asarray(com, dtype=float)[:, 2]


def _axes_column(axes, rows: int, width: float = 8.0, height: float = 2.0) -> np.ndarray:
    """``axes`` as an array, or a new figure's column of ``rows`` Axes sharing x."""
    if axes is not None:
        axes = np.asarray(axes, dtype=object).ravel()
        if len(axes) != rows:
            raise ValueError(f"need {rows} Axes, got {len(axes)}")
        return axes
    _, new = plt.subplots(rows, 1, sharex=True, figsize=(width, height * rows))
    return np.asarray(new, dtype=object).ravel()


LINE_STYLES = ("-", "--", "-.", ":")
"""Conditions cycle through these as well as through colours, so identical curves stay visible."""


def _line_style(i: int) -> dict[str, Any]:
    """The colour and dash of the ``i``-th condition's line."""
    return {"color": f"C{i}", "linestyle": LINE_STYLES[i % len(LINE_STYLES)]}


def fell(trace: Trace) -> bool:
    """Whether the trace's episode ended before its time limit (a fall)."""
    return str(trace.get("termination_reason", "")) not in ("", "timeout")


def _mark_fall(ax: Axes, trace: Trace, t: np.ndarray, y: np.ndarray, color: str) -> None:
    """A cross and the word "fall" at the last finite point of a curve whose episode fell."""
    finite = np.flatnonzero(np.isfinite(np.asarray(y, dtype=float)))
    if fell(trace) and len(finite):
        i = finite[-1]
        ax.plot(t[i], y[i], marker="x", markersize=9, markeredgewidth=2, color=color)
        ax.annotate("fall", (t[i], y[i]), xytext=(4, 4), textcoords="offset points", color=color)


def plot_body_state(traces: Mapping[str, Trace], axes=None) -> np.ndarray:
    """Fig. 6(b)/(j): roll, pitch [deg] and CoM height [m] over time, one line per condition
    (``traces`` maps a label to a trace). Returns the three Axes."""
    axes = _axes_column(axes, 3)
    for i, (label, trace) in enumerate(traces.items()):
        t = np.asarray(trace["time_s"], dtype=float)
        rpy = np.degrees(np.asarray(trace["roll_pitch_yaw_rad"], dtype=float))
        style = _line_style(i)
        for ax, y in zip(axes, (rpy[:, 0], rpy[:, 1], _com_height_m(trace)), strict=True):
            ax.plot(t, y, label=label, **style)
            _mark_fall(ax, trace, t, y, style["color"])
    for ax, name in zip(axes, ("roll [deg]", "pitch [deg]", "CoM height [m]"), strict=True):
        ax.set_ylabel(name)
    axes[-1].set_xlabel("time [s]")
    if traces:
        legend_outside(axes[0])
    return axes


def plot_speed_tracking(
    desired_m_s: np.ndarray,
    measured_m_s: np.ndarray,
    paper_m_s: np.ndarray | None = None,
    ax: Axes | None = None,
) -> Axes:
    """Fig. 6(c): average speed at each desired speed, the paper's bars beside ours, the desired
    speed as a black tick. A NaN in ``measured_m_s`` (a run not yet made) leaves its bar out
    with a note. Returns the Axes."""
    ax = _axes(ax)
    desired = np.asarray(desired_m_s, dtype=float)
    measured = np.asarray(measured_m_s, dtype=float)
    if measured.shape != desired.shape:
        raise ValueError(f"desired {desired.shape} and measured {measured.shape} differ")
    x = np.arange(len(desired), dtype=float)
    width = 0.38 if paper_m_s is not None else 0.6
    if paper_m_s is not None:
        paper = np.asarray(paper_m_s, dtype=float)
        ax.bar(x - width / 2, paper, width, color="0.7", label="paper")
        ours_x = x + width / 2
    else:
        ours_x = x
    shown = np.isfinite(measured)
    ax.bar(ours_x[shown], measured[shown], width, color="C0", label="this reproduction")
    for xi in ours_x[~shown]:
        ax.text(xi, 0.02, "not run", rotation=90, ha="center", va="bottom", fontsize="small")
    ax.hlines(desired, x - 0.45, x + 0.45, colors="k", linestyles="--", label="desired")
    ax.set_xticks(x, [f"{v:g} m/s" for v in desired])
    ax.set_xlabel("desired speed")
    ax.set_ylabel("average speed [m/s]")
    legend_outside(ax)
    return ax


def plot_reference_evolution(
    initial: ReferenceGenerator,
    parameters: list[np.ndarray],
    labels: list[str] | None = None,
    ax: Axes | None = None,
    leg: int = 0,
) -> Axes:
    """Fig. 6(d)/(k): the foot reference after each update (``parameters``: the v_a of each
    stored reference in order), from ``initial`` (φ0, lightest) to the last (darkest).
    Returns the Axes."""
    ax = _axes(ax)
    if labels is not None and len(labels) != len(parameters):
        raise ValueError(f"{len(labels)} labels for {len(parameters)} references")
    shades = plt.get_cmap("Blues")(np.linspace(0.3, 1.0, len(parameters) + 1))
    plot_foot_trajectory(initial, ax, label="φ0", show_markers=False, leg=leg, color=shades[0])
    for i, vector in enumerate(parameters):
        label = labels[i] if labels is not None else f"update {i + 1}"
        reference = initial.with_parameters(np.asarray(vector, dtype=float))
        plot_foot_trajectory(
            reference, ax, label=label, show_markers=False, leg=leg, color=shades[i + 1]
        )
    legend_outside(ax)
    return ax


def plot_foot_paths(
    feet_m: np.ndarray,
    time_s: np.ndarray | None = None,
    start_s: float = 0.0,
    reference: ReferenceGenerator | None = None,
    legs: tuple[int, ...] = (0, 1, 2, 3),
    ax: Axes | None = None,
) -> Axes:
    """Fig. 6(e)/(l): foot x against z relative to each leg's hip (abduction axis) in the base
    frame (``feet_m`` (n, 4, 3), ``measures.foot_positions_in_hip_frames``) from ``start_s``
    on; with ``reference``, its foot path in the same frame, dashed. Returns the Axes."""
    ax = _axes(ax)
    feet = np.asarray(feet_m, dtype=float)
    if feet.ndim != 3 or feet.shape[1:] != (len(LEG_NAMES), 3):
        raise ValueError(f"feet_m must have shape (n, {len(LEG_NAMES)}, 3), got {feet.shape}")
    if time_s is not None:
        feet = feet[np.asarray(time_s, dtype=float) >= start_s]
    for leg in legs:
        ax.plot(feet[:, leg, 0], feet[:, leg, 2], color=f"C{leg}", label=LEG_NAMES[leg])
    if reference is not None:
        times = np.linspace(0.0, reference.period_s, _SAMPLES_PER_PERIOD + 1)
        offsets = reference.foot_offsets_at(times)[:, 0, :]
        nominal = nominal_foot_position(
            reference.geometry, side_sign(0), reference.standing_angles_rad
        )
        ax.plot(
            nominal[0] + offsets[:, 0],
            nominal[2] + offsets[:, 1],
            "k--",
            linewidth=1.0,
            label="reference",
        )
    ax.set_xlabel("foot x from the hip [m]")
    ax.set_ylabel("foot z from the hip [m]")
    ax.set_aspect("equal", adjustable="datalim")
    legend_outside(ax)
    return ax


def plot_power(
    traces: Mapping[str, Trace], ax: Axes | None = None, window_s: float = POWER_WINDOW_S
) -> Axes:
    """Fig. 6(f)/(m), Fig. 8: power of Eq. (12) over time, one line per condition, as a
    trailing mean over ``window_s`` (0: the per-step values). Returns the Axes."""
    ax = _axes(ax)
    for i, (label, trace) in enumerate(traces.items()):
        t = np.asarray(trace["time_s"], dtype=float)
        dt = float(t[1] - t[0]) if len(t) > 1 else 1.0
        window = max(1, round(window_s / dt)) if window_s > 0 else 1
        power = trailing_mean(trace["power_w"], window)
        ax.plot(t, power, label=label, **_line_style(i))
        _mark_fall(ax, trace, t, power, _line_style(i)["color"])
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"power [W]{f' (mean over {window_s:g} s)' if window_s > 0 else ''}")
    if traces:
        legend_outside(ax)
    return ax


def plot_wsm(traces: Mapping[str, Trace], ax: Axes | None = None) -> Axes:
    """Fig. 6(g)/(n), Fig. 9: the wide stability margin per step, one line per condition (gaps
    where fewer than two feet are down). Returns the Axes."""
    ax = _axes(ax)
    for i, (label, trace) in enumerate(traces.items()):
        t = np.asarray(trace["time_s"], dtype=float)
        ax.plot(t, trace["wsm_m"], label=label, **_line_style(i))
        _mark_fall(ax, trace, t, trace["wsm_m"], _line_style(i)["color"])
    ax.set_xlabel("time [s]")
    ax.set_ylabel("WSM [m]")
    if traces:
        legend_outside(ax)
    return ax


def plot_push_force(trace: Trace, ax: Axes | None = None) -> Axes:
    """Fig. 6(h): the external push on the base over time: its magnitude and x, y components.
    Returns the Axes."""
    ax = _axes(ax)
    t = np.asarray(trace["time_s"], dtype=float)
    force = np.asarray(trace["push_force_n"], dtype=float)
    ax.plot(t, np.linalg.norm(force, axis=1), color="k", label="|F|")
    ax.plot(t, force[:, 0], color="C0", linewidth=1.0, label="F_x")
    ax.plot(t, force[:, 1], color="C1", linewidth=1.0, label="F_y")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("push force [N]")
    legend_outside(ax)
    return ax


def plot_walk_detail(trace: Trace, axes=None) -> np.ndarray:
    """Fig. 7: one walk (the upslope-downstairs terrain) in detail: pitch and roll [deg], CoM
    height with the terrain height under the base, and the per-step power of Eq. (12).
    Returns the four Axes."""
    axes = _axes_column(axes, 4)
    t = np.asarray(trace["time_s"], dtype=float)
    rpy = np.degrees(np.asarray(trace["roll_pitch_yaw_rad"], dtype=float))
    curves = (rpy[:, 1], rpy[:, 0], _com_height_m(trace), np.asarray(trace["power_w"]))
    for i, (ax, y) in enumerate(zip(axes, curves, strict=True)):
        ax.plot(t, y, color=f"C{i}", label="CoM" if i == 2 else None)
        _mark_fall(ax, trace, t, y, f"C{i}")
    if "terrain_height_m" in trace:
        axes[2].plot(t, trace["terrain_height_m"], color="0.4", linestyle="--", label="terrain")
        legend_outside(axes[2])
    for ax, name in zip(
        axes, ("pitch [deg]", "roll [deg]", "height [m]", "power [W]"), strict=True
    ):
        ax.set_ylabel(name)
    axes[3].set_xlabel("time [s]")
    return axes


def plot_feet_at_riser(
    trace: Trace,
    terrain: Terrain,
    span_m: float = 0.6,
    robot: str = "go1",
    ax: Axes | None = None,
) -> Axes:
    """How the feet met the terrain's first riser up, as ``measures.first_riser_reach`` counts
    it: each foot's sole (its centre less the radius) in world x and z, and the base's centre,
    over the terrain's profile, within ``span_m`` of the riser. Returns the Axes."""
    riser = first_riser_x_m(terrain)
    if riser is None:
        raise ValueError(f"terrain {terrain.name!r} has no riser up")
    ax = _axes(ax)
    x = np.linspace(riser - span_m, riser + span_m, 400)
    ax.fill_between(x, terrain.height_m(x), -0.05, color="0.85", label="terrain")
    feet = np.asarray(trace["foot_positions_m"], dtype=float)
    radius = get_robot(robot).legs.foot_radius_m
    for leg, name in enumerate(LEG_NAMES):
        ax.plot(feet[:, leg, 0], feet[:, leg, 2] - radius, color=f"C{leg}", lw=0.9, label=name)
    base = np.asarray(trace["base_position_m"], dtype=float)
    ax.plot(base[:, 0], base[:, 2], "k--", lw=0.9, label="base")
    top = max(float(np.max(base[:, 2])), float(np.max(terrain.height_m(x)))) + 0.05
    ax.set(xlim=(riser - span_m, riser + span_m), ylim=(-0.05, top), xlabel="x [m]", ylabel="z [m]")
    ax.set_aspect("equal", adjustable="box")
    legend_outside(ax)
    return ax


def plot_terrain_power(traces_by_terrain: Mapping[str, Trace], ax: Axes | None = None) -> Axes:
    """Fig. 8: power over time on each terrain, one line per terrain. Returns the Axes."""
    return plot_power(traces_by_terrain, ax)


def plot_terrain_wsm(traces_by_terrain: Mapping[str, Trace], ax: Axes | None = None) -> Axes:
    """Fig. 9: the WSM over time on each terrain, one line per terrain. Returns the Axes."""
    return plot_wsm(traces_by_terrain, ax)


def plot_parallel_speed_up(
    table: pd.DataFrame, serial_fraction: float, paper_speed_ups: dict[str, float], ax=None
) -> Axes:
    """§4.7: the measured speed-up over one process at each agent count (``table`` indexed by
    agents, column ``speed_up``), Amdahl's law from the measured serial fraction out to the
    paper's 10 agents (dashed: a projection), and the paper's speed-ups at 10 agents."""
    ax = _axes(ax)
    agents = np.arange(1, paper.PARALLEL_AGENTS + 1)
    amdahl = amdahl_speed_up(serial_fraction, agents)
    ax.plot(agents, amdahl, "--", color="0.5", label=f"Amdahl, serial {serial_fraction:.2f}")
    ax.plot(table.index, table["speed_up"], "o-", label="measured here")
    for (terrain, value), marker in zip(paper_speed_ups.items(), "s^", strict=False):
        ax.plot([paper.PARALLEL_AGENTS], [value], marker, label=f"paper, {terrain}")
    ax.set_xlabel("agents")
    ax.set_ylabel("speed-up over one process")
    ax.set_xticks(agents)
    legend_outside(ax)
    return ax


# -- the robustness map ------------------------------------------------------------------------
def plot_robustness_map(cells: pd.DataFrame, axes=None) -> np.ndarray:
    """One policy's robustness map (``robustness.robustness_map`` rows of one run): a row per
    factor, a column per level from mild to severe; left the share of episodes without a fall,
    right the mean distance walked [m]; each cell names its level."""
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(12, 0.45 * cells["factor"].nunique() + 1.5))
    axes = np.asarray(axes, dtype=object).ravel()
    factors = list(dict.fromkeys(cells["factor"]))
    width = int(cells.groupby("factor").size().max())
    for ax, column, title, cmap, vmax in (
        (axes[0], "survival", "share of episodes without a fall", "RdYlGn", 1.0),
        (axes[1], "mean_distance_m", "mean distance [m]", "viridis", None),
    ):
        grid = np.full((len(factors), width), np.nan)
        for i, name in enumerate(factors):
            rows = cells[cells["factor"] == name]
            grid[i, : len(rows)] = rows[column].to_numpy(dtype=float)
            for j, (level, value) in enumerate(zip(rows["level"], rows[column], strict=True)):
                ax.text(j, i, f"{level:g}\n{value:.2g}", ha="center", va="center", fontsize=7)
        image = ax.imshow(grid, cmap=cmap, vmin=0.0, vmax=vmax, aspect="auto")
        ax.figure.colorbar(image, ax=ax, shrink=0.8)
        labels = [cells.loc[cells["factor"] == name, "label"].iloc[0] for name in factors]
        ax.set_yticks(
            range(len(factors)), [f"{n}: {lab}" for n, lab in zip(factors, labels, strict=True)]
        )
        ax.set_xticks(range(width), [f"level {j + 1}" for j in range(width)])
        ax.set_title(title, fontsize="small")
    return axes
