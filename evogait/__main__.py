"""Command line: ``python -m evogait
train|runs|evaluate|export|claims|reproduce|collect|report`` (``--help``)."""

from __future__ import annotations

import argparse
import json
import sys

from evogait.learn.config import (
    ALGORITHMS,
    GROUPS,
    MAX_AGENTS,
    MAX_DESIRED_SPEED_M_S,
    MAX_SEED,
    PROFILES,
    SELECTION_RULES,
)
from evogait.sim.terrain import CATALOGUE, DEFAULT_H_READING, H_READINGS
from evogait.study.experiments import STUDY_SEEDS


def _bounded(kind, low, high, what):
    """An argparse type: ``kind`` within [low, high] (``low`` excluded for floats)."""

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {what}") from None
        inside = low <= value <= high if kind is int else low < value <= high
        if not inside:
            raise argparse.ArgumentTypeError(f"{text} is not {what}")
        return value

    return parse


SEED = _bounded(int, 0, MAX_SEED, f"an integer in [0, {MAX_SEED}]")
SPEED = _bounded(float, 0.0, MAX_DESIRED_SPEED_M_S, f"a speed in (0, {MAX_DESIRED_SPEED_M_S}] m/s")
EPISODES = _bounded(int, 1, 10_000, "an integer in [1, 10000]")
DURATION = _bounded(float, 0.0, 3600.0, "a duration in (0, 3600] s")
WORKERS = _bounded(int, 1, 256, "an integer in [1, 256]")
AGENTS = _bounded(int, 1, MAX_AGENTS, f"an integer in [1, {MAX_AGENTS}]")


def _add_run_arguments(p: argparse.ArgumentParser, pushes_help: str) -> None:
    p.add_argument("--group", type=int, required=True, choices=sorted(GROUPS), help="Table 3 group")
    p.add_argument(
        "--terrain",
        default="flat",
        help=f"one of {', '.join(CATALOGUE)}, or slope_<degrees> for any angle in (0, 45)",
    )
    p.add_argument("--seed", type=SEED, default=0, help="random seed of the run")
    p.add_argument(
        "--profile", default="smoke", choices=sorted(PROFILES), help="protocol size (README)"
    )
    p.add_argument("--algorithm", default="sac", choices=ALGORITHMS, help="RL algorithm")
    p.add_argument("--desired-speed", type=SPEED, default=0.5, help="V_d [m/s]")
    p.add_argument("--pushes", action="store_true", help=pushes_help)
    p.add_argument(
        "--selection",
        default="paired",
        choices=SELECTION_RULES,
        help="how a reference update accepts a candidate (paired: re-evaluation from shared "
        "starts; paper: the rule as printed)",
    )
    p.add_argument(
        "--agents",
        type=AGENTS,
        default=1,
        help="§4.7's synchronous parallel agents averaging gradients, on Ray (steps count "
        "across agents; RAY_ADDRESS for a cluster)",
    )
    p.add_argument(
        "--h-reading",
        default=DEFAULT_H_READING,
        choices=list(H_READINGS),
        help="Fig. 4's h: one riser of the stairs, or the rise of a flight of two",
    )
    p.add_argument("--results", default=None, help="results store root (default: results/)")


def _config(args: argparse.Namespace):
    from evogait.learn.config import make_run_config

    return make_run_config(
        args.group,
        args.terrain,
        args.seed,
        args.profile,
        args.algorithm,
        desired_speed_m_s=args.desired_speed,
        pushes=args.pushes,
        selection=args.selection,
        agents=args.agents,
        h_reading=args.h_reading,
    )


class _HelpWithDefaults(argparse.ArgumentDefaultsHelpFormatter):
    """Shows an argument's default unless it has none or its help already says it."""

    def _get_help_string(self, action):
        silent = action.default is None or action.default is False
        if silent or action.default == argparse.SUPPRESS or "default" in (action.help or ""):
            return action.help
        return super()._get_help_string(action)


def main(argv: list[str] | None = None) -> int:
    formatter = _HelpWithDefaults
    parser = argparse.ArgumentParser(
        prog="python -m evogait", description=__doc__, formatter_class=formatter
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p_train = sub.add_parser(
        "train",
        help="train one run into the store (resumes a partial one, skips a complete one)",
        formatter_class=formatter,
    )
    _add_run_arguments(p_train, "train with §4.6's external pushes")
    p_train.add_argument(
        "--fitness-workers",
        type=WORKERS,
        default=1,
        help="processes that evaluate the GA's candidates (same results as 1; paired rule)",
    )
    p_runs = sub.add_parser("runs", help="list the runs in the store", formatter_class=formatter)
    p_runs.add_argument(
        "--grid",
        default=None,
        choices=sorted(PROFILES),
        help="list this profile's study grid instead, in its order, with each run's status and "
        "an estimate of the training left",
    )
    p_runs.add_argument(
        "--seeds", type=SEED, nargs="+", default=list(STUDY_SEEDS), help="seeds of --grid"
    )
    p_runs.add_argument("--results", default=None, help="results store root (default: results/)")
    p_eval = sub.add_parser(
        "evaluate",
        help="deterministic walking test of a stored run (read-only unless --record)",
        formatter_class=formatter,
    )
    _add_run_arguments(p_eval, "the run trained with §4.6's pushes (it is tested under them)")
    p_eval.add_argument("--episodes", type=EPISODES, default=10, help="episodes of the test")
    p_eval.add_argument("--duration", type=DURATION, default=20.0, help="seconds per episode")
    p_eval.add_argument(
        "--record",
        action="store_true",
        help="keep the result in the store (walking/<run id>/test-*.json), or read it from there "
        "when the same test of the same policy is already recorded",
    )
    p_export = sub.add_parser(
        "export",
        help="write a stored run's controller (ONNX actor, reference, manifest) into a folder "
        "that runs without torch or PyBullet (learn.controller.Controller)",
        formatter_class=formatter,
    )
    p_export.add_argument("run_id", help="the run's id (python -m evogait runs lists them)")
    p_export.add_argument(
        "--out", default=None, help="the folder to write (default: <store>/controllers/<run id>)"
    )
    p_export.add_argument("--results", default=None, help="results store root (default: results/)")
    p_repro = sub.add_parser(
        "reproduce",
        help="train what the study's grid lacks, then render every notebook",
        formatter_class=formatter,
    )
    p_repro.add_argument(
        "--profile", default="smoke", choices=sorted(PROFILES), help="protocol size (README)"
    )
    p_repro.add_argument("--seeds", type=SEED, nargs="+", default=[0], help="seeds of the grid")
    p_repro.add_argument("--only", nargs="*", default=[], help="run-id substrings to select")
    p_repro.add_argument("--no-analysis", action="store_true", help="train only")
    p_repro.add_argument(
        "--workers",
        type=WORKERS,
        default=None,
        help="training runs at a time on this machine (default: one per core)",
    )
    p_repro.add_argument(
        "--address",
        default=None,
        help="train on this Ray cluster instead (default: $RAY_ADDRESS when set); every node "
        "must see the store at the same path",
    )
    p_repro.add_argument("--results", default=None, help="results store root (default: results/)")
    p_collect = sub.add_parser(
        "collect",
        help="carry the complete runs of a working store into this one, each with its rendered "
        "notebook and 10 x 20 s walking test (made where missing), without its checkpoint",
        formatter_class=formatter,
    )
    p_collect.add_argument("source", help="the working store (reproduce --results SOURCE)")
    p_collect.add_argument("--only", nargs="*", default=[], help="run-id substrings to select")
    p_collect.add_argument(
        "--results", default=None, help="the store to carry them into (default: results/)"
    )
    p_claims = sub.add_parser(
        "claims",
        help="judge the paper's claims on the store's runs now and print the table (writes "
        "nothing; notebook 99 writes tables/claims_<profile>.*)",
        formatter_class=formatter,
    )
    p_claims.add_argument(
        "--profile", default="quick", choices=sorted(PROFILES), help="protocol size (README)"
    )
    p_claims.add_argument(
        "--seeds", type=SEED, nargs="+", default=list(STUDY_SEEDS), help="seeds judged"
    )
    p_claims.add_argument("--results", default=None, help="results store root (default: results/)")
    p_report = sub.add_parser(
        "report",
        help="render the store into a static HTML site under <store>/report/",
        formatter_class=formatter,
    )
    p_report.add_argument(
        "--profile", default=None, choices=sorted(PROFILES), help="only this profile's results"
    )
    p_report.add_argument("--results", default=None, help="results store root (default: results/)")
    args = parser.parse_args(argv)

    try:
        if args.command == "train":
            from evogait.learn.training import train

            folder = train(_config(args), root=args.results, fitness_workers=args.fitness_workers)
            print(json.dumps(folder.summary(), indent=2))
        elif args.command == "reproduce":
            from evogait.study.pipeline import reproduce

            reproduce(
                args.profile,
                args.seeds,
                args.results,
                args.only,
                not args.no_analysis,
                args.workers,
                args.address,
            )
        elif args.command == "collect":
            from evogait.study.collect import collect

            collected = collect(args.source, args.results, args.only)
            for run_id, why in collected.left:
                print(f"left {run_id}: {why}")
            print(
                "\n".join(["written:", *map(str, collected.written)])
                if collected.written
                else "nothing to collect"
            )
        elif args.command == "claims":
            from evogait.study.claims import claims_table

            table = claims_table(args.profile, args.seeds, args.results)
            for row in table.itertuples():
                print(f"{row.verdict:<40} {row.claim} ({row.where})")
                if isinstance(row.ours, str):
                    print(f"{'':<40}   ours: {row.ours}")
                    if isinstance(second := row.second_reading, str):
                        print(f"{'':<40}   {second}")
                    if isinstance(rising := row.still_learning, str):
                        print(f"{'':<40}   still learning at the end: {rising}")
        elif args.command == "report":
            from evogait.study.report import build_report

            try:
                print(build_report(args.results, args.profile))
            except FileNotFoundError as e:
                print(f"error: {e}", file=sys.stderr)
                return 2
        elif args.command == "export":
            from evogait.store import results_root
            from evogait.study.evaluation import stored_config
            from evogait.study.export import export_controller

            config = stored_config(args.run_id, args.results)
            out = args.out or results_root(args.results) / "controllers" / args.run_id
            print(f"controller of {args.run_id} in {export_controller(config, out, args.results)}")
        elif args.command == "runs":
            if args.grid:
                from evogait.study.experiments import grid_progress

                grid = grid_progress(args.grid, tuple(args.seeds), args.results)
                print(grid.to_string(index=False))
                done = grid[grid["status"] == "complete"]
                print(f"{len(done)} of the {len(grid)} runs complete", end="")
                if len(done) and len(done) < len(grid):
                    mean_s = done["wall_time_s"].mean()
                    left_h = (len(grid) - len(done)) * mean_s / 3600
                    print(
                        f"; at their mean {mean_s / 60:.0f} min a run, about {left_h:.0f} "
                        "core-hours of training left (less what the runs in progress have done)"
                    )
                else:
                    print()
            else:
                from evogait.store import list_runs

                runs = list_runs(args.results)
                print(runs.to_string(index=False) if len(runs) else "no runs in the store")
        else:
            from evogait.study.evaluation import (
                WalkingTestSettings,
                walking_folder,
                walking_record,
                walking_test,
            )

            config = _config(args)
            if args.record:
                settings = WalkingTestSettings(args.episodes, args.duration)
                result = walking_record(config, args.results, settings)
                print(json.dumps(result, indent=2))
                print(f"recorded in {walking_folder(config, args.results)}")
            else:
                result = walking_test(config, args.results, args.episodes, args.duration)
                print(json.dumps(result, indent=2))
    except (ValueError, RuntimeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
