"""The panels of §4.6's walking performance (Figs. 6 and 7) for one profile and seed, drawn from
the store: each reads a run's recorded trace or walking test (``evaluation.walking_trace``,
``walking_record``), draws it with ``plots`` and saves it; a run not yet in the store gets a panel
that names it, and is listed once in ``missing``. ``notebooks/06_walking_performance.ipynb``
only calls these."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
from matplotlib.figure import Figure

from evogait.learn.config import RunConfig
from evogait.learn.model import base_reference
from evogait.store import RunFolder, results_root
from evogait.study import evaluation, plots

Trace = Mapping[str, Any]


class WalkingFigures:
    """Fig. 6 and Fig. 7 of one profile and seed: the store's traces and walking tests, drawn."""

    def __init__(
        self,
        profile: str,
        seed: int,
        root: str | Path | None = None,
        duration_s: float = 6.0,
        save: bool = True,
    ):
        self.profile, self.seed, self.root = profile, seed, root
        self.duration_s, self.save = duration_s, save
        self.store = results_root(root)
        self.figure_folder = self.store / "figures"
        self.tag = f"{profile} profile, seed {seed}" + (
            " (smoke profile: not a result)" if profile == "smoke" else ""
        )
        self.missing: list[str] = []
        """Run ids asked for and not complete in the store, in the order first asked."""

    # -- the store --------------------------------------------------------------------------
    def complete(self, config: RunConfig) -> bool:
        """Whether the store holds the run complete; a missing run is named once."""
        if RunFolder(self.root, config.run_id).complete:
            return True
        if config.run_id not in self.missing:
            print(f"not yet run: {config.run_id}")
            self.missing.append(config.run_id)
        return False

    def trace_of(self, config: RunConfig, reference_only: bool = False) -> dict[str, Any] | None:
        """The run's §4.6 trace over ``duration_s`` (recorded in the store), None if not yet run;
        with ``reference_only``, that of its final reference alone (zero residual)."""
        if not self.complete(config):
            return None
        return evaluation.walking_trace(
            config, self.root, self.duration_s, reference_only=reference_only
        )

    # -- figures ----------------------------------------------------------------------------
    def finish(self, fig: Figure, name: str, title: str) -> None:
        """Title the figure with the profile and seed; save it as ``<name>_<profile>``."""
        fig.suptitle(f"{title}\n{self.tag}", fontsize="medium")
        fig.tight_layout()
        if self.save:
            plots.save_figure(fig, f"{name}_{self.profile}", self.figure_folder)

    def empty(self, name: str, title: str, configs: list[RunConfig]) -> None:
        """The panel of runs not yet in the store: it says which."""
        fig, ax = plt.subplots(figsize=(6, 2))
        plots.plot_not_yet_run(ax, [c.run_id for c in configs])
        self.finish(fig, name, title)

    def joint_panel(self, config: RunConfig, trace: Trace | None, name: str, title: str) -> None:
        """Fig. 6(a)/(i): the front legs' reference (light) and actual (dark) angles over 2 s."""
        if trace is None:
            return self.empty(name, title, [config])
        first = trace["time_s"] <= 2.0
        actual = {
            "time_s": trace["time_s"][first],
            "joint_positions_rad": trace["joint_positions_rad"][first],
        }
        fig, ax = plt.subplots(figsize=(8, 3.5))
        reference = evaluation.load_reference(config, self.root)
        plots.plot_front_leg_joint_references(reference, 2.0, ax=ax, actual=actual)
        self.finish(fig, name, title)

    def evolution_panel(self, config: RunConfig, name: str, title: str) -> None:
        """Fig. 6(d)/(k): the foot reference after each stored update, light to dark."""
        if not self.complete(config):
            return self.empty(name, title, [config])
        updates = RunFolder(self.root, config.run_id).references()
        labels = [
            f"step {u['step']}" + ("" if u.get("accepted", True) else " (kept)") for u in updates
        ]
        fig, ax = plt.subplots(figsize=(6, 3.5))
        plots.plot_reference_evolution(
            base_reference(config), [u["parameters"] for u in updates], labels, ax=ax
        )
        self.finish(fig, name, title)

    def foot_path_panel(
        self, config: RunConfig, trace: Trace | None, name: str, title: str
    ) -> None:
        """Fig. 6(e)/(l): the feet relative to their hips under the final policy, after the
        start-up (from 2 s, or half the episode if it is shorter), with the reference dashed."""
        if trace is None:
            return self.empty(name, title, [config])
        settled = min(2.0, float(trace["time_s"][-1]) / 2)
        fig, ax = plt.subplots(figsize=(6, 3.5))
        plots.plot_foot_paths(
            trace["foot_positions_hip_m"],
            trace["time_s"],
            start_s=settled,
            reference=evaluation.load_reference(config, self.root),
            ax=ax,
        )
        self.finish(fig, name, f"{title} (from {settled:g} s)")

    def series_panel(
        self,
        draw: Callable[..., Any],
        traces: Mapping[str, Trace | None],
        configs: list[RunConfig],
        name: str,
        title: str,
        figsize: tuple[float, float] = (8, 3.5),
    ) -> None:
        """A panel over several conditions, drawn with those that exist; empty if none does."""
        present = {label: t for label, t in traces.items() if t is not None}
        if not present:
            return self.empty(name, title, configs)
        fig, ax = plt.subplots(figsize=figsize)
        draw(present, ax=ax)
        self.finish(fig, name, title)
