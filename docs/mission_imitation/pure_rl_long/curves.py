"""Pure RL on the paper's observation, given the field's budget (issue 49, item 4): greedy
held-out evaluations (64 episodes, full landmark range) of the long runs given (``name=run
dir``) against env frames, with the curriculum's landmark range and the PPO diagnostics beside
them; prints, for each run, the frames and training time at which its greedy coverage first
reached the relay's (0.906), or how far it got. Every run here is **pure RL** (no teacher, no
scripted input).

    python docs/mission_imitation/pure_rl_long/curves.py \\
        "MAT=docs/mission_imitation/pure_rl_long/mat_none" \\
        "MAT, curriculum=coverage=docs/mission_imitation/pure_rl_long/mat_coverage"

Writes ``curves.png`` and ``reach.json`` next to this script.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from uav_marl.analysis.plotting import read_scalar  # noqa: E402

RELAY_COVERAGE = 0.906  # the scripted relay on the same 64 held-out episodes
PANELS = (
    ("eval/coverage_final", "greedy coverage (64 held-out episodes)"),
    ("eval/connected_rate", "greedy connected"),
    ("eval/score", "greedy score (1: the relay)"),
    ("curriculum/landmark_range", "landmark range (curriculum)"),
    ("train/coverage_final", "training episodes' coverage"),
    ("loss/entropy", "policy entropy"),
    ("loss/kl_approx", "approx. KL"),
    ("loss/explained_variance", "explained variance"),
)


def frames_at(folder: Path) -> dict[int, float]:
    """Env frames at each iteration (time/total_frames)."""
    steps, values = read_scalar(folder, "time/total_frames")
    return dict(zip(steps, values, strict=True))


def reach(folder: Path) -> dict:
    """When greedy coverage first reached the relay's, or the best it got."""
    steps, coverage = read_scalar(folder, "eval/coverage_final")
    frames = frames_at(folder)
    elapsed = dict(zip(*read_scalar(folder, "time/elapsed_s"), strict=True))
    best = max(range(len(coverage)), key=coverage.__getitem__)
    row = {
        "iterations": steps[-1],
        "frames": frames.get(steps[-1]),
        "elapsed_s": elapsed.get(steps[-1]),
        "best_coverage": coverage[best],
        "best_at_iteration": steps[best],
        "last_coverage": coverage[-1],
    }
    hit = next((i for i, c in enumerate(coverage) if c >= RELAY_COVERAGE), None)
    if hit is not None:
        row.update(reached_at_iteration=steps[hit], reached_at_frames=frames.get(steps[hit]),
                   reached_at_s=elapsed.get(steps[hit]))  # fmt: skip
    return row


def main(runs: dict[str, Path]) -> None:
    fig, axes = plt.subplots(2, 4, figsize=(17, 6.5))
    for ax, (key, title) in zip(axes.flat, PANELS, strict=True):
        for name, folder in runs.items():
            try:
                steps, values = read_scalar(folder, key)
            except (FileNotFoundError, KeyError, ValueError):
                continue
            frames = frames_at(folder)
            x = [frames.get(s, float("nan")) / 1e6 for s in steps]
            ax.plot(x, values, marker="o" if key.startswith("eval") else None, ms=3, lw=1,
                    label=name)  # fmt: skip
        if key == "eval/coverage_final":
            ax.axhline(RELAY_COVERAGE, color="k", ls="--", lw=1, label="scripted relay")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("env frames (M)")
        ax.grid(alpha=0.3)
    axes.flat[0].legend(fontsize=7)
    fig.suptitle("Pure RL (no teacher, no scripted input) on experiment=mission, the paper's "
                 "observation: MAT model=mat_swarm, seed 0", fontsize=10)  # fmt: skip
    fig.tight_layout()
    here = Path(__file__).parent
    fig.savefig(here / "curves.png", dpi=100)
    table = {name: reach(folder) for name, folder in runs.items()}
    (here / "reach.json").write_text(json.dumps(table, indent=2, default=float))
    print(json.dumps(table, indent=2, default=float))


if __name__ == "__main__":
    main({name: Path(folder) for name, folder in (a.rsplit("=", 1) for a in sys.argv[1:])})
