"""The slot head's levers, one at a time (issue 49): a table and the per-round curves of the
warm starts whose ``warm_start.json`` lie in the folders given (each folder's name is its row).

    python docs/mission_imitation/slot_head/levers.py docs/mission_imitation/slot_head/mappo_*

Writes ``levers.md`` and ``levers.png`` next to this script. Every run here is **taught by the
relay** (its warm start); the policy reads the paper's observation alone.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = Path(__file__).parent
CURVES = (
    ("held_out_slot_accuracy", "slot head right, own held-out states"),
    ("agreement", "greedy action = the relay's"),
    ("coverage", "coverage (sampled rollout)"),
    ("connected_rate", "connected (sampled rollout)"),
)


def load(folder: Path) -> dict:
    return json.loads((folder / "warm_start.json").read_text())


def row(name: str, s: dict) -> str:
    fresh = s.get("slot_fresh_layouts", {})
    return (
        f"| {name} | {fresh.get('accuracy', float('nan')):.3f} | "
        f"{s['held_out_slot_accuracy']:.3f} | {s['held_out_slot_beyond_0.1']:.3f} | "
        f"{s['held_out_slot_beyond_0.5']:.3f} | {s['agreement']:.3f} | {s['score']:.3f} | "
        f"{s['coverage_final']:.3f} | {s['connected_rate']:.3f} | {s['seconds']:.0f} |"
    )


def main(folders: list[Path]) -> None:
    runs = {f.name: load(f) for f in folders}
    lines = [
        "| warm start (taught by the relay; paper's observation) | head right, fresh held-out "
        "layouts (after the pre-fit) | head right, own held-out states (last round) | own "
        "UAV-steps > 0.1 units off | > 0.5 units off | greedy = relay | score | coverage | "
        "connected | seconds |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
        *(row(name, s) for name, s in runs.items()),
    ]
    (HERE / "levers.md").write_text("\n".join(lines) + "\n")
    fig, axes = plt.subplots(1, len(CURVES), figsize=(4 * len(CURVES), 3.4))
    for ax, (key, title) in zip(axes, CURVES, strict=True):
        for name, s in runs.items():
            rounds = [r for r in s["rounds"] if key in r]
            ax.plot([r["round"] for r in rounds], [r[key] for r in rounds], marker="o", label=name)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("DAgger round")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("Slot-head levers, warm starts on experiment=mission_taught "
                 "(taught by the relay, paper's observation)", fontsize=10)  # fmt: skip
    fig.tight_layout()
    fig.savefig(HERE / "levers.png", dpi=110)
    print("\n".join(lines))


if __name__ == "__main__":
    main([Path(p) for p in sys.argv[1:]])
