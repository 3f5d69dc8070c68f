"""MAT's update schedule on ``quick`` (issue 39 item 1): frames and seconds to greedy score 0.5
and 1.0 per schedule and seed, and every run's greedy score against its env frames.

Reads run directories named ``<schedule>_s<seed>`` under ``ROOT`` (each a ``uav-marl-train
experiment=quick ... experiment.stop_at_score=1.0`` run; the commands are in
docs/results.md), prints a markdown table (one row per run, then the median per schedule of
2+ seeds)
and writes ``quick_schedules.png`` (the greedy score and the PPO diagnostics against frames
of the schedules run on 3 seeds or more); ``--keep DIR`` copies what it reads of each run
(logs, config, evaluation; no checkpoint) to ``DIR/<run name>``:

    python docs/mat_efficiency/quick_schedules.py runs/q39 --out docs/mat_efficiency \
        --keep docs/mat_efficiency/runs
    python docs/mat_efficiency/quick_schedules.py docs/mat_efficiency/runs   # from the kept
"""

from __future__ import annotations

import argparse
import math
import re
import shutil
from collections import defaultdict
from pathlib import Path

import numpy as np

from uav_marl.analysis.plotting import read_scalar, save_figure, trailing_mean
from uav_marl.analysis.time_to_score import cost_curves, evaluations, time_to_score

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
        if len(times) < 2:  # a median of one run is that run's row
            continue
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


# The PPO diagnostics drawn beside the score (loss/* of every iteration).
DIAGNOSTICS = (
    ("loss/kl_approx", "approximate KL per update"),
    ("loss/clip_fraction", "clipped ratio fraction"),
    ("loss/entropy", "policy entropy (nats per UAV)"),
)
# The files of a run that the table, the figure and time_to_score read (copied by --keep).
KEPT = (
    ".hydra/overrides.yaml",
    ".hydra/config.yaml",
    "train.log",
    "eval_metrics.json",
    "logs/scalars/eval/score.csv",
    "logs/scalars/time/total_frames.csv",
    "logs/scalars/time/elapsed_s.csv",
    *(f"logs/scalars/{name}.csv" for name, _ in DIAGNOSTICS),
)


def frames_of(run_dir: Path, name: str) -> tuple[np.ndarray, np.ndarray]:
    """``(env frames, values)`` of a scalar logged per iteration."""
    steps, values = read_scalar(run_dir, name)
    by_step = cost_curves(run_dir)[0]
    keep = [i for i, step in enumerate(steps.tolist()) if step in by_step]
    return np.array([by_step[steps[i]] for i in keep]), values[keep]


def smooth(
    frames: np.ndarray, values: np.ndarray, window: int = 9
) -> tuple[np.ndarray, np.ndarray]:
    """A running mean of ``window`` iterations, at the frames of each window's middle."""
    if len(values) < window:
        return frames, values
    half = window // 2
    mean = trailing_mean(values, window)[window - 1 :]
    return frames[half : half + len(mean)], mean


def plot(groups: dict[str, dict[int, Path]], out: Path, min_seeds: int = 3) -> Path:
    """The greedy score and the PPO diagnostics against frames, one line per run, for the
    schedules with at least ``min_seeds`` seeds (the others are in the table only)."""
    import matplotlib.pyplot as plt

    shown = {k: v for k, v in groups.items() if len(v) >= min_seeds}
    fig, axes = plt.subplots(2, 2, figsize=(12, 7.5), sharex=True)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    panels = (("eval/score", "greedy score, 32 held-out episodes"), *DIAGNOSTICS)
    for ax, (name, title) in zip(axes.flat, panels, strict=True):
        for colour, (schedule, seeds) in zip(colours, shown.items(), strict=False):
            for i, path in enumerate(p for _, p in sorted(seeds.items())):
                label = f"{schedule} ({len(seeds)} seeds)" if i == 0 else None
                if name == "eval/score":
                    points = np.array([(f / 1e3, score) for f, _, score in evaluations(path)])
                    ax.plot(points[:, 0], points[:, 1], color=colour, lw=1.1, alpha=0.85,
                            label=label)  # fmt: skip
                else:
                    frames, values = smooth(*frames_of(path, name))
                    ax.plot(frames / 1e3, values, color=colour, lw=1, alpha=0.8)
        ax.set_title(title, fontsize="medium")
        ax.grid(alpha=0.3)
    score_ax = axes.flat[0]
    for level in (0.0, 0.5, 1.0):
        score_ax.axhline(level, color="grey", lw=0.8, ls="--" if level == 0 else ":")
    score_ax.set_ylim(-2, 1.4)
    score_ax.legend(fontsize="small", loc="lower right")
    for ax in axes[-1]:
        ax.set_xlabel("env frames (thousands)")
    fig.suptitle("quick: MAT's update schedules, pure RL (one line per seed; diagnostics: "
                 "running means of 9 iterations)", fontsize="medium")  # fmt: skip
    fig.tight_layout()
    return save_figure(fig, out / "quick_schedules.png")


def keep(groups: dict[str, dict[int, Path]], dest: Path) -> None:
    """Copy the :data:`KEPT` files of every run to ``dest/<run name>`` (no checkpoint)."""
    for seeds in groups.values():
        for path in seeds.values():
            for name in KEPT:
                if (path / name).is_file():
                    target = dest / path.name / name
                    target.parent.mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(path / name, target)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("root", type=Path)
    parser.add_argument("--out", type=Path, default=Path("docs/mat_efficiency"))
    parser.add_argument(
        "--keep", type=Path, default=None, help="copy what the table reads of each run here"
    )
    args = parser.parse_args(argv)
    groups = runs(args.root)
    if args.keep is not None:
        keep(groups, args.keep)
    print(table(groups))
    print(f"wrote {plot(groups, args.out)}")


if __name__ == "__main__":
    main()
