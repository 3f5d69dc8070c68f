"""``uav-marl-plot <run_dir>``: redraw Fig. 4, Fig. 5 and the training metrics from the CSV logs."""

from __future__ import annotations

import argparse
from pathlib import Path

from uav_marl import plotting


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("run_dir", type=Path, help="a training run directory (with logs/)")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default: run_dir)")
    args = parser.parse_args(argv)
    if not (args.run_dir / plotting.SCALARS).is_dir():
        parser.error(f"{args.run_dir} has no {plotting.SCALARS} folder (CSV logger output)")
    out = args.out or args.run_dir
    n_uavs = len(list((args.run_dir / plotting.SCALARS / "train").glob("uav_*")))
    written = [
        plotting.plot_episode_reward(args.run_dir, out / "fig4_episode_reward.png"),
        plotting.plot_training_metrics(args.run_dir, out / "training_metrics.png"),
    ]
    if n_uavs:
        written.append(
            plotting.plot_individual_rewards(
                args.run_dir, n_uavs, out / "fig5_individual_rewards.png"
            )
        )
    for path in written:
        print(path)


if __name__ == "__main__":
    main()
