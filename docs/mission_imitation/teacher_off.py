"""Item 2's lever, the teacher term ended after a point: the curves of two MAPPO runs on
``experiment=mission_slots`` from the same warm start (seed 0), one with the relay's term
decaying all run (0.3 x 0.995^k) and one with it ended after iteration 100
(``algo.teacher_iterations=100``): greedy score and coverage on the 64 held-out episodes, the
policy's agreement with the relay on its rollouts, its entropy and PPO's approximate KL.
Every run here is **taught by the relay and observes its slots**. Writes ``teacher_off.png``.

    python docs/mission_imitation/teacher_off.py
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = Path(__file__).parent
RUNS = {
    "teacher term all run (0.3 x 0.995^k)": HERE / "runs/mappo_taught_s0",
    "teacher term ended after iteration 100": HERE / "runs/mappo_taught_off100_s0",
}
PANELS = (
    ("eval/score", "greedy score, 64 held-out episodes (1: the relay)"),
    ("eval/coverage_final", "greedy coverage, held-out"),
    ("loss/teacher_agreement", "agreement with the relay on the rollout"),
    ("loss/entropy", "policy entropy (nats per UAV)"),
    ("loss/kl_approx", "approximate KL per update"),
)


def curve(run: Path, name: str) -> tuple[list[int], list[float]]:
    """The logged scalar ``name`` of ``run``: (iterations, values)."""
    with open(run / "logs" / "scalars" / f"{name}.csv") as f:
        rows = [(int(r[0]), float(r[1])) for r in csv.reader(f)]
    return [r[0] for r in rows], [r[1] for r in rows]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=HERE / "teacher_off.png")
    args = parser.parse_args(argv)
    fig, axes = plt.subplots(1, len(PANELS), figsize=(4 * len(PANELS), 3.4))
    for ax, (name, title) in zip(axes, PANELS, strict=True):
        for label, run in RUNS.items():
            x, y = curve(run, name)
            ax.plot(x, y, label=label, marker="o" if name.startswith("eval/") else None, ms=3)
        ax.axvline(100, color="grey", lw=0.8, ls=":")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("PPO iteration")
    axes[0].legend(fontsize=7)
    fig.suptitle(
        "MAPPO 2 x 64 on experiment=mission_slots (taught by the relay, observing its slots)"
    )
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
