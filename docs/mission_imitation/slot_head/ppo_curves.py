"""PPO from the slot-head student (issue 49 item 3): greedy held-out evaluations and the PPO
diagnostics of the runs given (``name=run dir``), every one **taught by the relay** on the
paper's observation.

    python docs/mission_imitation/slot_head/ppo_curves.py \
        "MAT=docs/mission_imitation/slot_head/ppo_mat_taught_s0" \
        "MAPPO=docs/mission_imitation/slot_head/ppo_mappo_taught_s0" \
        "MAT, no fresh layouts in PPO=docs/mission_imitation/slot_head/ppo_mat_no_fresh_25it"

Writes ``ppo_curves.png`` next to this script.
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from uav_marl.analysis.plotting import read_scalar  # noqa: E402

PANELS = (
    ("eval/score", "greedy score (64 held-out episodes)"),
    ("eval/coverage_final", "greedy coverage"),
    ("eval/connected_rate", "greedy connected"),
    ("loss/teacher_agreement", "sampled action = relay's"),
    ("loss/slot_accuracy", "slot head right (rollout states)"),
    ("loss/teacher_coeff", "relay term's weight"),
    ("loss/entropy", "policy entropy"),
    ("loss/kl_approx", "approx. KL"),
)


def main(runs: dict[str, Path]) -> None:
    fig, axes = plt.subplots(2, 4, figsize=(16, 6.5))
    for ax, (key, title) in zip(axes.flat, PANELS, strict=True):
        for name, folder in runs.items():
            try:
                steps, values = read_scalar(folder, key)
            except (FileNotFoundError, KeyError, ValueError):
                continue
            ax.plot(steps, values, marker="o" if key.startswith("eval") else None, ms=3,
                    lw=1, label=name)  # fmt: skip
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("iteration")
        ax.grid(alpha=0.3)
    axes.flat[0].legend(fontsize=7)
    fig.suptitle("PPO from the slot-head student on experiment=mission_taught (taught by the "
                 "relay, the paper's observation), seed 0, 45 min each", fontsize=10)  # fmt: skip
    fig.tight_layout()
    fig.savefig(Path(__file__).parent / "ppo_curves.png", dpi=100)


if __name__ == "__main__":
    main({name: Path(folder) for name, folder in (a.split("=", 1) for a in sys.argv[1:])})
