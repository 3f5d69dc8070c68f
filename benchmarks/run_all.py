"""Every benchmark in one table: ``python -m benchmarks.run_all [--quick]``.

Rows: the whole training iteration at the paper's size (256 envs x 100 steps, 10 epochs) and
its peak memory, the same 25,600 frames from 1024 envs x 25 steps (of 100-step episodes), the
iteration for every n, env step (TorchRL API vs the raw-tensor loop of the same maths, with
their ratio; eager, and both compiled at n = 6), MAT sampling (KV cache vs rerunning the
decoder per agent, with the speed-up), collection with MAT in the loop and one PPO epoch on
25,600 frames. Scaling: n = 6, 12, 24, 48 UAVs (m = 2) and 256 / 1024 / 4096 envs. Medians
of repeated runs with half the min-max spread; ratios come from runs interleaved in the same
process. ``--quick`` trims the grid for a fast look.
"""

from __future__ import annotations

import argparse
import time

import torch

from benchmarks import env_throughput, policy_throughput, train_throughput
from benchmarks.common import peak_rss_mb, print_header
from uav_marl.algorithms import MATConfig


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="n = 6, 12 and 256 / 4096 envs only")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    uavs = [6, 12] if args.quick else [6, 12, 24, 48]
    envs = [256, 4096] if args.quick else [256, 1024, 4096]
    started = time.perf_counter()
    print_header(blank_line=True)

    cpu = torch.device("cpu")
    # The paper-size iteration first, so that the peak memory read right after it is its own.
    print("\n".join(train_throughput.report(256, 100, 6, 3, MATConfig(), cpu)))
    print(f"| peak memory (RSS) after the paper-size iteration | {peak_rss_mb():,.0f} | | MB |")

    def repeats(n: int) -> int:  # big swarms: fewer repeats, same table
        return args.repeats if n <= 12 else 3

    # The same 25,600 frames from 4x the envs (25-step rollouts), then the bigger swarms at
    # the paper's iteration size (an n = 48 iteration takes about 2 minutes: 2 timed).
    print("\n".join(train_throughput.report(1024, 25, 6, 3, MATConfig(), cpu)[:3]))
    for n in uavs[1:]:
        rows = train_throughput.report(256, 100, n, 3 if n <= 12 else 2, MATConfig(), cpu)
        print("\n".join(rows[:3]))

    for n in uavs:
        for b in envs:
            print("\n".join(env_throughput.report(b, n, repeats(n), steps=50 if n <= 12 else 10)))
    for b in [256, 4096]:  # torch.compile (config compile=true): env and raw loop both compiled
        print("\n".join(env_throughput.report(b, 6, args.repeats, compile=True)))
    for n in uavs:
        for b in envs:
            # The naive decoder rerun costs O(n^2) positions: too slow to time beyond n = 12.
            print("\n".join(policy_throughput.sampling_report(b, n, repeats(n), naive=n <= 12)))
    for n in uavs:
        print(policy_throughput.collection_report(n, 100 if n <= 12 else 20, 3))
    for n in uavs:
        print("\n".join(policy_throughput.epoch_report(n, 3 if n <= 12 else 2)))
    print(f"\n(benchmarks took {time.perf_counter() - started:.0f} s)")


if __name__ == "__main__":
    main()
