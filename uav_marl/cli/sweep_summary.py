"""``uav-marl-sweep-summary <multirun dir>``: (re)write a multirun's ``sweep_summary.md``
(:mod:`uav_marl.analysis.sweep_summary`), e.g. while its jobs still run, and its
``sweep_heatmap.png`` when it sweeps two numeric keys (:mod:`uav_marl.analysis.sweep_heatmap`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from uav_marl.analysis.sweep_heatmap import write_heatmap
from uav_marl.analysis.sweep_jobs import job_dirs
from uav_marl.analysis.sweep_summary import write_summary


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("sweep_dir", type=Path, help="a Hydra multirun directory")
    args = parser.parse_args(argv)
    if not args.sweep_dir.is_dir() or not job_dirs(args.sweep_dir):
        raise SystemExit(f"{args.sweep_dir} is not a Hydra multirun directory (no */.hydra/)")
    path = write_summary(args.sweep_dir)
    print(path.read_text())
    print(f"wrote {path}")
    heatmap = write_heatmap(args.sweep_dir)
    if heatmap is not None:
        print(f"wrote {heatmap}")


if __name__ == "__main__":
    main()
