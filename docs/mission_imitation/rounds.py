"""Per-round figure of the imitation levers (issue 42): for each warm start, the loss on the
aggregated data, the held-out agreement on the student's own new states and the coverage and
connectivity of the round's (sampled) student rollout, read from ``diagnosis_*.json`` (and a
partial run's ``*.log`` lines, for a lever stopped early). Taught by the relay: not pure RL.

    python docs/mission_imitation/rounds.py docs/mission_imitation
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

ROUND = re.compile(
    r"round (\d+): agreement ([\d.]+), coverage ([\d.]+), connected ([\d.]+), loss ([\d.]+)"
)
CLONED = re.compile(r"cloned \w+ on \d+ frames: loss ([\d.]+)")


def rounds_of(path: Path) -> list[dict]:
    """The rounds of a diagnosis JSON (``warm_start_rounds``) or of a warm start's log."""
    if path.suffix == ".json":
        return json.loads(path.read_text())["warm_start_rounds"]
    text = path.read_text()
    rows = [{"round": 0, "loss": float(m.group(1))} for m in CLONED.finditer(text)]
    for m in ROUND.finditer(text):
        keys = ("agreement", "coverage", "connected_rate", "loss")
        rows.append(
            {
                "round": int(m.group(1)),
                **dict(zip(keys, map(float, m.groups()[1:]), strict=True)),
            }
        )
    return rows


LEVERS = {  # file -> label: one lever changed against the baseline each
    "diagnosis_mappo.json": "baseline: the paper's observation, 300 steps a round",
    "steps1500_partial.log": "fit longer: 1,500 steps a round (stopped after round 3)",
    "diagnosis_mappo_slot.json": "observation + the relay's slot (env.relay_slot_feature)",
}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folder", type=Path)
    args = parser.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(17, 3.8))
    panels = (("loss", "loss on the aggregated data (nats)"),
              ("agreement", "held-out agreement, student's own states"),
              ("coverage", "coverage of the round's rollout"),
              ("connected_rate", "connected, the round's rollout"))  # fmt: skip
    for name, label in LEVERS.items():
        path = args.folder / name
        if not path.is_file():
            continue
        rows = rounds_of(path)
        for ax, (key, title) in zip(axes, panels, strict=True):
            pts = [(r["round"], r[key]) for r in rows if key in r]
            ax.plot(*zip(*pts, strict=True), marker="o", label=label)
            ax.set(title=title, xlabel="round (0: the relay's own rollouts)")
    for ax in axes[1:]:
        ax.set_ylim(0, 1.02)
    axes[0].legend(fontsize=7)
    fig.suptitle("MAPPO 2 x 64 taught by the relay on experiment=mission (not pure RL)")
    fig.tight_layout()
    fig.savefig(args.folder / "rounds.png", dpi=110)
    print(args.folder / "rounds.png")


if __name__ == "__main__":
    main()
