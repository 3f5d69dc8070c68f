"""``uav-marl-report DIR... [--out OUT] [--reps N] [--pool KEY...] [--yardstick]``: the results
report over run directories (IQM with 95% stratified-bootstrap CIs, score, score_best,
coverage, connectivity, speed, time-to-score; :mod:`uav_marl.analysis.report`). Each DIR is a
run directory or a Hydra multirun directory (its jobs); writes ``report.md``, ``report.csv``
and ``report.png`` to ``OUT`` (default: the first DIR) and prints the Markdown table."""

from __future__ import annotations

import argparse
from pathlib import Path

from uav_marl.analysis.report import BOOTSTRAP_REPS, write_report
from uav_marl.planning import PlannerConfig


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("dirs", nargs="+", type=Path, help="run or multirun directories")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default: DIR 1)")
    parser.add_argument("--reps", type=int, default=BOOTSTRAP_REPS, help="bootstrap resamples")
    parser.add_argument(
        "--pool",
        nargs="+",
        default=[],
        metavar="KEY",
        help="override keys a row pools besides the seed, e.g. experiment.iterations for "
        "runs all stopped at one time budget",
    )
    parser.add_argument(
        "--yardstick",
        action="store_true",
        help="score every run against the best-known return of its evaluation episodes "
        "(score_best; plans them once per env setting, cached) and add the planner's row",
    )
    parser.add_argument(
        "--planner-iterations",
        type=int,
        default=PlannerConfig.iterations,
        help="the planner's iterations for --yardstick (its other keys: the defaults)",
    )
    args = parser.parse_args(argv)
    if args.reps < 100:
        parser.error(f"--reps must be >= 100 for a 95% interval, got {args.reps}")
    try:
        planner = PlannerConfig(iterations=args.planner_iterations)
        text, out_dir = write_report(
            args.dirs,
            args.out,
            reps=args.reps,
            pool=tuple(args.pool),
            yardstick=args.yardstick,
            planner=planner,
        )
    except ValueError as err:
        raise SystemExit(str(err)) from None
    print(text)
    print(f"wrote {out_dir / 'report.md'}, report.csv, report.png")


if __name__ == "__main__":
    main()
