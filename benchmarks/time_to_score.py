"""Time-to-score of finished runs: the env frames and training seconds (warm start included)
until the greedy score first reached 0.5 and 1.0 (``uav_marl.analysis.time_to_score``).

``python -m benchmarks.time_to_score RUN_DIR [RUN_DIR ...] [--plot OUT.png]``: one table row per
run and level,
read from the run's logs (it needs ``experiment.eval_every`` > 0 for a curve finer than the
final evaluation). A run that did not reach a level prints ``n/a`` and its whole budget.
Reference to compare against, measured on the same machine in the same session: run the
scripted references with ``uav-marl-eval policy=relay`` (score 1 by definition) and the
pure-RL run of the same task beside the taught one.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from uav_marl.analysis.time_to_score import LEVELS, plot_score_against_time, time_to_score


def report(run_dirs: list[Path], levels=LEVELS) -> list[str]:
    """Markdown rows ``| run | level | frames | seconds |`` (``n/a`` where not reached)."""
    rows = []
    for run_dir in run_dirs:
        times = time_to_score(run_dir, levels)
        for level in levels:
            frames, seconds = times[f"frames_to_score_{level}"], times[f"seconds_to_score_{level}"]
            reached = frames == frames  # not NaN
            rows.append(
                f"| {run_dir} | {level} | {f'{frames:,.0f}' if reached else 'n/a'} "
                f"| {f'{seconds:,.0f}' if reached else 'n/a'} "
                f"| {times['total_frames']:,.0f} | {times['total_seconds']:,.0f} |"
            )
    return rows


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dirs", nargs="+", type=Path, help="run directories")
    parser.add_argument("--plot", type=Path, help="also draw the score against minutes here")
    args = parser.parse_args(argv)
    print("| run | score level | frames to it | seconds to it | run's frames | run's seconds |")
    print("|---|---:|---:|---:|---:|---:|")
    for line in report(args.run_dirs):
        print(line)
    if args.plot:
        print(f"wrote {plot_score_against_time({str(d): d for d in args.run_dirs}, args.plot)}")


if __name__ == "__main__":
    main()
