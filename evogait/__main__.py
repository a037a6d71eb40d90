"""Command line: ``python -m evogait train|runs|evaluate`` (see ``--help`` of each)."""

from __future__ import annotations

import argparse
import json
import sys

from .experiments import ALGORITHMS, GROUPS, PROFILES, SELECTION_RULES


def _add_run_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--group", type=int, required=True, help=f"Table 3 group, one of {sorted(GROUPS)}"
    )
    p.add_argument("--terrain", default="flat", help="terrain name (see evogait.terrain.CATALOGUE)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--profile", default="smoke", help=f"one of {sorted(PROFILES)}")
    p.add_argument("--algorithm", default="sac", help=f"one of {list(ALGORITHMS)}")
    p.add_argument("--desired-speed", type=float, default=0.5, help="V_d [m/s]")
    p.add_argument("--pushes", action="store_true", help="train with §4.6's external pushes")
    p.add_argument(
        "--selection",
        default="paired",
        choices=SELECTION_RULES,
        help="how a reference update accepts a candidate (default: paired re-evaluation; "
        "paper: the rule as printed)",
    )
    p.add_argument("--results", default=None, help="results store root (default: results/)")


def _config(args: argparse.Namespace):
    from .experiments import make_run_config

    return make_run_config(
        args.group,
        args.terrain,
        args.seed,
        args.profile,
        args.algorithm,
        desired_speed_m_s=args.desired_speed,
        pushes=args.pushes,
        selection=args.selection,
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m evogait", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p_train = sub.add_parser("train", help="train one run into the store (resumes, skips done)")
    _add_run_arguments(p_train)
    p_runs = sub.add_parser("runs", help="list the runs in the store")
    p_runs.add_argument("--results", default=None)
    p_eval = sub.add_parser(
        "evaluate", help="deterministic walking test of a stored run, recorded in tables/"
    )
    _add_run_arguments(p_eval)
    p_eval.add_argument("--episodes", type=int, default=10)
    p_eval.add_argument("--duration", type=float, default=20.0, help="seconds per episode")
    p_repro = sub.add_parser("reproduce", help="train the study's grid, render every notebook")
    p_repro.add_argument("--profile", default="smoke", help=f"one of {sorted(PROFILES)}")
    p_repro.add_argument("--seeds", type=int, nargs="+", default=[0])
    p_repro.add_argument("--only", nargs="*", default=[], help="run-id substrings to select")
    p_repro.add_argument("--no-analysis", action="store_true", help="train only")
    p_repro.add_argument("--results", default=None)
    args = parser.parse_args(argv)

    try:
        if args.command == "train":
            from .training import train

            folder = train(_config(args), root=args.results)
            print(json.dumps(folder.summary(), indent=2))
        elif args.command == "reproduce":
            from .pipeline import reproduce

            reproduce(args.profile, args.seeds, args.results, args.only, not args.no_analysis)
        elif args.command == "runs":
            from .store import list_runs

            runs = list_runs(args.results)
            print(runs.to_string(index=False) if len(runs) else "no runs in the store")
        else:
            from .evaluation import record_numbers, walking_test
            from .store import results_root

            result = walking_test(_config(args), args.results, args.episodes, args.duration)
            table = results_root(args.results) / "tables" / f"walking_test_{args.profile}.json"
            record_numbers(table, {result["run_id"]: result})
            print(json.dumps(result, indent=2))
            print(f"recorded in {table}")
    except (ValueError, RuntimeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
