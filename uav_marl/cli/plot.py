"""``uav-marl-plot <run_dir>``: redraw Fig. 4, Fig. 5 and the training metrics from the CSV logs."""

from __future__ import annotations

import argparse
from pathlib import Path

from uav_marl.analysis import plotting


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("run_dir", type=Path, help="a training run directory (with logs/)")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default: run_dir)")
    args = parser.parse_args(argv)
    if not (args.run_dir / plotting.SCALARS).is_dir():
        parser.error(f"{args.run_dir} has no {plotting.SCALARS} folder (CSV logger output)")
    for path in plotting.plot_run(args.run_dir, args.out):
        print(path)


if __name__ == "__main__":
    main()
