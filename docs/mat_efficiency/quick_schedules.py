"""MAT's update schedule on ``quick`` (issue 39 item 1): frames and seconds to greedy score 0.5
and 1.0 per schedule and seed, and every run's greedy score against its env frames.

Reads run directories named ``<schedule>_s<seed>`` under ``ROOT`` (each a ``uav-marl-train
experiment=quick ... experiment.stop_at_score=1.0`` run; the commands are in
docs/results.md), prints a markdown table (one row per run, then the median per schedule)
and writes ``quick_schedules.png``:

    python docs/mat_efficiency/quick_schedules.py runs/q39 --out docs/mat_efficiency
"""

from __future__ import annotations

import argparse
import math
import re
from collections import defaultdict
from pathlib import Path

import numpy as np

from uav_marl.analysis.plotting import save_figure
from uav_marl.analysis.time_to_score import evaluations, time_to_score

RUN_NAME = re.compile(r"^(?P<schedule>.+)_s(?P<seed>\d+)$")


def runs(root: Path) -> dict[str, dict[int, Path]]:
    """``{schedule: {seed: run dir}}`` of the runs under ``root`` with an evaluation logged
    (a run stopped before a score counts as not reaching it within its frames)."""
    out: dict[str, dict[int, Path]] = defaultdict(dict)
    for run_dir in sorted(root.iterdir()):
        match = RUN_NAME.match(run_dir.name)
        if match and (run_dir / "logs").is_dir() and evaluations(run_dir):
            out[match["schedule"]][int(match["seed"])] = run_dir
    return dict(out)


def thousands(frames: float) -> str:
    return "not reached" if math.isnan(frames) else f"{frames / 1000:,.0f}k"


def seconds(value: float) -> str:
    return "-" if math.isnan(value) else f"{value:,.0f}"


def table(groups: dict[str, dict[int, Path]]) -> str:
    lines = [
        "| schedule | seed | frames to 0.5 | s to 0.5 | frames to 1.0 | s to 1.0 | frames run "
        "| best score |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    medians = []
    for schedule, seeds in groups.items():
        times = {seed: time_to_score(path) for seed, path in sorted(seeds.items())}
        for seed, t in times.items():
            lines.append(
                f"| {schedule} | {seed} | {thousands(t['frames_to_score_0.5'])} | "
                f"{seconds(t['seconds_to_score_0.5'])} | {thousands(t['frames_to_score_1.0'])} "
                f"| {seconds(t['seconds_to_score_1.0'])} | {thousands(t['total_frames'])} "
                f"| {max(score for _, _, score in evaluations(seeds[seed])):.2f} |"
            )
        # A run that never got there counts as its whole run (a lower bound on its time).
        f1 = [t["frames_to_score_1.0"] if not math.isnan(t["frames_to_score_1.0"])
              else math.inf for t in times.values()]  # fmt: skip
        s1 = [t["seconds_to_score_1.0"] if not math.isnan(t["seconds_to_score_1.0"])
              else math.inf for t in times.values()]  # fmt: skip
        medians.append(
            f"| **{schedule}, median of {len(times)}** | | | | "
            f"**{thousands(float(np.median(f1)))}** | **{seconds(float(np.median(s1)))}** | | |"
        )
    return "\n".join(lines + medians).replace("infk", "not reached").replace("inf", "-")


def plot(groups: dict[str, dict[int, Path]], out: Path) -> Path:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for colour, (schedule, seeds) in zip(colours, groups.items(), strict=False):
        for i, path in enumerate(p for _, p in sorted(seeds.items())):
            points = np.array([(f / 1e3, score) for f, _, score in evaluations(path)])
            if len(points):
                ax.plot(points[:, 0], points[:, 1], color=colour, lw=1.2, alpha=0.85,
                        label=schedule if i == 0 else None)  # fmt: skip
    for level in (0.0, 0.5, 1.0):
        ax.axhline(level, color="grey", lw=0.8, ls="--" if level == 0 else ":")
    ax.set_ylim(-2, 1.4)
    ax.set_xlabel("env frames (thousands)")
    ax.set_ylabel("greedy score, 32 held-out episodes")
    ax.set_title("quick: MAT's update schedules (one line per seed)", fontsize="medium")
    ax.legend(fontsize="small", loc="lower right")
    ax.grid(alpha=0.3)
    return save_figure(fig, out / "quick_schedules.png")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("root", type=Path)
    parser.add_argument("--out", type=Path, default=Path("docs/mat_efficiency"))
    args = parser.parse_args(argv)
    groups = runs(args.root)
    print(table(groups))
    print(f"wrote {plot(groups, args.out)}")


if __name__ == "__main__":
    main()
