"""The paper's figures, one function per panel.

Each panel function takes the data or objects it draws and an optional matplotlib Axes (a new
figure's when omitted) and returns the Axes. ``save_figure`` writes a finished figure as PNG and
SVG into ``results/figures/`` (or a given folder).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from evogait.reference import ReferenceGenerator
from evogait.robot import JOINTS_PER_LEG, LEG_NAMES, NUM_JOINTS
from evogait.store import results_root
from evogait.trajectory import MARKER_PHASES, sample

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
    ax.legend(ncol=2, fontsize="small")
    return ax


def save_figure(fig: Figure, name: str, folder: str | Path | None = None) -> list[Path]:
    """Write ``fig`` as ``<name>.png`` and ``<name>.svg`` into ``folder`` (when None or empty,
    ``figures/`` under the store's root), each atomically; returns the paths."""
    target = Path(folder) if folder else results_root() / "figures"
    target.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt in FIGURE_FORMATS:
        path = target / f"{name}.{fmt}"
        fd, tmp = tempfile.mkstemp(dir=target, prefix=f".{path.name}.", suffix=".tmp")
        os.close(fd)
        try:
            fig.savefig(tmp, format=fmt, bbox_inches="tight")
            os.replace(tmp, path)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
        paths.append(path)
    return paths


def _axes(ax: Axes | None) -> Axes:
    """``ax``, or the Axes of a new figure."""
    if ax is not None:
        return ax
    _, new = plt.subplots()
    return new
