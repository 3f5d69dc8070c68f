"""MAT's recipe (``model=mat_swarm``) against MAPPO 2 x 128 on the paper's swarm at the
60-minute budget of issue 19, compared at equal frames (issue 28, item 3).

``python docs/mat_paper_mpe/hour.py [--out docs/mat_paper_mpe]`` reads

- MAT: ``docs/mat_paper_mpe/runs_60min/{pure,taught}_s{0,1,2}`` (full run directories: CSV
  logs, ``.hydra``; no checkpoint: issue 39 keeps only shipped or resumed ones);
- MAPPO: ``docs/paper_mpe_budget/runs/{pure_s0,pure_s1,pure_s2,taught_s1,taught_s2}`` (their
  periodic greedy scores, ``eval_score.csv``: iteration, score; 64 envs x 100 steps an
  iteration; the taught runs' 230,400 warm-start frames from ``warm_start.json``) and
  ``pretrained/paper_mpe_taught`` (taught seed 0, full logs),

and writes ``hour.md`` (the greedy score of every run at 3M, 6M and 9M frames, warm-start
frames included, and the mean over seeds) and ``hour.png`` (the periodic greedy score against
frames, and MAT's against training minutes beside MAPPO's 60-minute IQMs, each curve a running
mean of :data:`WINDOW` evaluations). A run's score at F frames is the mean of its
last five periodic evaluations (32 held-out episodes each, every 10 iterations = 64,000 PPO
frames) at or before F: one evaluation is too noisy to rank runs by. "-" where a run stopped
(its 60 minutes spent) before F.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from uav_marl.analysis.plotting import read_scalar

ROOT = Path(__file__).resolve().parents[2]
FRAMES_PER_ITERATION = 64 * 100
CHECKPOINTS = (3e6, 6e6, 9e6)
WINDOW = 5  # periodic evaluations averaged at each checkpoint
# MAPPO 2 x 128's 60-minute IQMs (docs/paper_mpe_budget/report.md, 64 held-out episodes)
MAPPO_60MIN = (
    (0.63, "tab:green", "MAPPO pure RL, IQM at 60 min"),
    (0.85, "tab:red", "MAPPO taught, IQM at 60 min"),
)


def mat_run(run_dir: Path) -> dict:
    """``{frames, score, minutes}`` arrays of one MAT run's periodic greedy evaluations."""
    steps, score = read_scalar(run_dir, "eval/score")
    frame_steps, total = read_scalar(run_dir, "time/total_frames")
    time_steps, elapsed = read_scalar(run_dir, "time/elapsed_s")
    by_step = dict(zip(frame_steps.tolist(), total.tolist(), strict=True))
    minutes = dict(zip(time_steps.tolist(), (elapsed / 60).tolist(), strict=True))
    keep = [i for i, s in enumerate(steps.tolist()) if s in by_step]
    return {
        "frames": np.array([by_step[steps[i]] for i in keep]),
        "score": score[keep],
        "minutes": np.array([minutes[steps[i]] for i in keep]),
    }


def mappo_run(run_dir: Path) -> dict:
    """The same from a MAPPO run directory of issue 19 (``eval_score.csv`` only)."""
    if (run_dir / "logs").is_dir():
        return mat_run(run_dir)
    data = np.loadtxt(run_dir / "eval_score.csv", delimiter=",", ndmin=2)
    warm = run_dir / "warm_start.json"
    offset = json.loads(warm.read_text())["frames"] if warm.is_file() else 0
    return {"frames": data[:, 0] * FRAMES_PER_ITERATION + offset, "score": data[:, 1]}


def score_at(run: dict, frames: float) -> float:
    """Mean of the last :data:`WINDOW` evaluations at or before ``frames``; NaN past the run."""
    if run["frames"][-1] < frames:
        return float("nan")
    seen = run["score"][run["frames"] <= frames]
    return float(seen[-WINDOW:].mean()) if len(seen) else float("nan")


def groups() -> dict[str, dict[str, dict]]:
    mat = ROOT / "docs/mat_paper_mpe/runs_60min"
    mappo = ROOT / "docs/paper_mpe_budget/runs"
    out = {
        "MAT `mat_swarm`, pure RL": {
            f"s{s}": mat_run(mat / f"pure_s{s}") for s in range(3) if (mat / f"pure_s{s}").is_dir()
        },
        "MAT `mat_swarm`, **taught** by the relay": {
            f"s{s}": mat_run(mat / f"taught_s{s}")
            for s in range(3)
            if (mat / f"taught_s{s}").is_dir()
        },
        "MAPPO 2 x 128, pure RL": {f"s{s}": mappo_run(mappo / f"pure_s{s}") for s in range(3)},
        "MAPPO 2 x 128, **taught** by the relay": {
            "s0": mappo_run(ROOT / "pretrained/paper_mpe_taught"),
            "s1": mappo_run(mappo / "taught_s1"),
            "s2": mappo_run(mappo / "taught_s2"),
        },
    }
    return {name: runs for name, runs in out.items() if runs}


def _fmt(value: float) -> str:
    return "-" if np.isnan(value) else f"{value:.2f}"


def table(all_runs: dict[str, dict[str, dict]]) -> str:
    head = " | ".join(f"{f / 1e6:.0f}M frames" for f in CHECKPOINTS)
    lines = [
        f"| runs | {head} | frames in 60 min |",
        "|---|" + "---:|" * (len(CHECKPOINTS) + 1),
    ]
    for name, runs in all_runs.items():
        cells = []
        for frames in CHECKPOINTS:
            per_seed = [score_at(run, frames) for run in runs.values()]
            done = [v for v in per_seed if not np.isnan(v)]
            mean = _fmt(float(np.mean(done))) if len(done) == len(per_seed) else "-"
            cells.append(f"{mean} ({' / '.join(_fmt(v) for v in per_seed)})")
        reached = " / ".join(f"{run['frames'][-1] / 1e6:.1f}M" for run in runs.values())
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {reached} |")
    return "\n".join(lines)


def figure(all_runs: dict[str, dict[str, dict]], out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = ["tab:blue", "tab:orange", "tab:green", "tab:red"]
    fig, (by_frames, by_minutes) = plt.subplots(1, 2, figsize=(13, 4.8))
    for colour, (name, runs) in zip(colours, all_runs.items(), strict=False):
        label = name.replace("`", "").replace("**", "")
        mat = label.startswith("MAT")
        for i, run in enumerate(runs.values()):
            smooth = np.convolve(run["score"], np.ones(WINDOW) / WINDOW, mode="valid")
            kwargs = {"color": colour, "lw": 1.3, "label": label if i == 0 else None}
            style = "-" if mat else "--"
            by_frames.plot(run["frames"][WINDOW - 1 :] / 1e6, smooth, style, **kwargs)
            if "minutes" in run and mat:
                by_minutes.plot(run["minutes"][WINDOW - 1 :], smooth, style, **kwargs)
    for level, colour, text in MAPPO_60MIN:
        by_minutes.axhline(level, color=colour, lw=1.0, ls="--")
        by_minutes.text(1, level + 0.03, f"{text}: {level}", color=colour, fontsize=8)
    for axis in (by_frames, by_minutes):
        axis.axhline(1.0, color="k", lw=0.8, ls=":")
        axis.axhline(0.0, color="grey", lw=0.8, ls=":")
        axis.set_ylim(-1.0, 1.2)
        axis.set_ylabel("greedy score (0 hover, 1 relay)")
        axis.grid(alpha=0.3)
    by_frames.set_xlabel("frames (millions, warm start included)")
    by_frames.set_title(f"every run, against frames (mean of {WINDOW} evaluations)")
    by_frames.legend(fontsize=8, loc="lower right")
    by_minutes.set_xlabel("training minutes (warm start included)")
    by_minutes.set_title("MAT's runs against their 60 minutes")
    fig.tight_layout()
    path = out / "hour.png"
    fig.savefig(path, dpi=110)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).parent)
    args = parser.parse_args()
    all_runs = groups()
    text = (
        "# MAT's recipe against MAPPO at equal frames (issue 28, item 3)\n\n"
        "Written by `python docs/mat_paper_mpe/hour.py`. Greedy score (0 hovering, 1 the "
        "scripted relay) at each frame count, warm-start frames included: the mean over seeds "
        f"of each run's last {WINDOW} periodic evaluations (32 held-out episodes each) at or "
        'before it, and per seed in brackets; "-" where a run\'s 60 minutes ended first. '
        "Taught rows learned from the scripted relay (warm start + teacher term): **taught, "
        "not pure RL**.\n\n" + table(all_runs) + "\n"
    )
    (args.out / "hour.md").write_text(text)
    print(text)
    print(figure(all_runs, args.out))


if __name__ == "__main__":
    main()
