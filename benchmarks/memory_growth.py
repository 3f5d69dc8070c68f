"""Resident memory over a long smoke-sized run: does anything grow per iteration?

``python -m benchmarks.memory_growth [--iterations 1000] [--early 100] [--algo mat]``

Trains ``experiment=smoke`` (8 envs x 20 steps, 2 epochs of 2 minibatches) for
``--iterations`` iterations through ``uav_marl.training.train`` itself (loggers, checkpoints every
``--checkpoint-every``, progress bar off) and reads the ``time/rss_mb`` it logs every
iteration. Prints the resident memory at iteration ``--early`` and at the last one, their
ratio, and the growth per iteration from a least-squares line over the iterations after
``--early`` (the first ones allocate the pools and caches that then stay).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.common import compose_config, print_header, row
from uav_marl.analysis.plotting import read_scalar
from uav_marl.config import Config
from uav_marl.training.loop import train


def run(
    iterations: int, algo: str, checkpoint_every: int, out: Path
) -> tuple[np.ndarray, np.ndarray]:
    overrides = [
        "experiment=smoke",
        f"algo={algo}",
        f"experiment.iterations={iterations}",
        f"experiment.checkpoint_every={checkpoint_every}",
        "experiment.eval_episodes=0",
        "experiment.figures=false",
        "experiment.progress=false",
    ]
    cfg: Config = compose_config(overrides)
    train(cfg, out)
    return read_scalar(out, "time/rss_mb")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--iterations", type=int, default=1000)
    parser.add_argument("--early", type=int, default=100)
    parser.add_argument("--algo", default="mat")
    parser.add_argument("--checkpoint-every", type=int, default=25)
    args = parser.parse_args(argv)
    if not 1 <= args.early < args.iterations:
        parser.error(f"--early must be in [1, --iterations), got {args.early}")
    print_header()
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        steps, rss = run(args.iterations, args.algo, args.checkpoint_every, Path(tmp) / "run")
    late = steps >= args.early
    slope = np.polyfit(steps[late], rss[late], 1)[0]
    early_mb = float(rss[steps == args.early][0])
    last_mb = float(rss[-1])
    what = f"smoke, algo={args.algo}"
    print(row(f"resident memory at iteration {args.early}, {what}", early_mb, 0, "MB"))
    print(row(f"resident memory at iteration {int(steps[-1])}, {what}", last_mb, 0, "MB"))
    print(f"| ratio last / iteration {args.early} | {last_mb / early_mb:.4f} | | |")
    print(f"| growth per iteration after {args.early} | {slope * 1024:.2f} | | KB |")
    print(f"\n({args.iterations} iterations in {time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
