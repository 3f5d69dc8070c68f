"""The table of docs/radio.md from the evaluations ``compare.sh`` wrote:
``python docs/radio/table.py docs/radio/evals``."""

import json
import sys
from pathlib import Path

LINKS = ("unit_disc", "sinr_csma_0.1", "sinr_csma_0.5", "sinr_aloha_0.1")
ROWS = {"quick_relay": "relay", "quick_mat": "checkpoint", "paper_mpe_relay": "relay"}


def cell(metrics: dict) -> str:
    """connected rate / final coverage / landmark rate to the BS (Mbit/s), greedy."""
    get = lambda key: metrics.get(key, float("nan"))  # noqa: E731
    return (
        f"{get('connected_rate'):.2f} / {get('coverage_final'):.2f} / "
        f"{get('net/landmark_capacity_mbps'):.0f}"
    )


def main(root: str) -> None:
    print("| policy | " + " | ".join(LINKS) + " |")
    print("|---|" + "---|" * len(LINKS))
    for row, policy in ROWS.items():
        cells = []
        for link in LINKS:
            metrics = json.loads((Path(root) / row / link / "eval_metrics.json").read_text())
            text = cell(metrics)
            if policy == "checkpoint":
                text += f" (score {metrics['score']:.2f})"
            cells.append(text)
        print(f"| {row} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main(sys.argv[1])
