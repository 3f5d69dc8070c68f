"""Cost of the packet-level replay (``uav_marl.netsim``): episodes of the paper's swarm (BS,
6 UAVs, 2 landmarks, 100 steps) replayed in ns-3 under one protocol.

``python -m benchmarks.netsim_replay [--preset mission] [--episodes 64] [--routing aodv]
[--workers 2]``: flies the scripted relay on the evaluation seed's episodes, then replays
them, and prints the seconds of each part: the flight, the worker processes' start (each
imports ns-3 once), the replay, and the replay's seconds per episode in one worker against
the same episodes replayed in this process (the reference, measured in the same run). The
issue's bar: 64 episodes under one protocol in at most 5 minutes on the 2-core CPU.
"""

from __future__ import annotations

import argparse
import time

import torch

from benchmarks.common import compose_config, machine
from uav_marl.envs import RelayPolicy
from uav_marl.netsim.episodes import fly
from uav_marl.netsim.ns3_replay import import_ns
from uav_marl.netsim.options import NetsimOptions
from uav_marl.netsim.replay import replay_all
from uav_marl.netsim.scenario import scenario_of


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="mission")
    parser.add_argument("--episodes", type=int, default=64)
    parser.add_argument("--routing", default="aodv", choices=["aodv", "olsr", "dsdv"])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(machine())
    cfg = compose_config([f"experiment={args.preset}"])
    start = time.perf_counter()
    episodes = fly(
        RelayPolicy,
        cfg,
        episodes=args.episodes,
        seed=12345,
        device=torch.device("cpu"),
        label="scripted relay",
    )
    flown = time.perf_counter() - start
    options = NetsimOptions(routing=args.routing).check()
    link = episodes.link()
    scenarios = [
        scenario_of(episodes.uav_position[e], episodes.landmark_position[e], link, options)
        for e in range(episodes.count)
    ]
    start = time.perf_counter()
    results = replay_all(scenarios, options, workers=args.workers, progress=False)
    replayed = time.perf_counter() - start
    in_worker = sum(r["wall_s"] for r in results) / len(results)
    start = time.perf_counter()
    import_ns()
    imported = time.perf_counter() - start
    here = replay_all(scenarios[:8], options, workers=1, progress=False)
    in_process = sum(r["wall_s"] for r in here) / len(here)
    name = f"{args.preset}, {args.episodes} episodes, {args.routing}, {args.workers} workers"
    print("| part | seconds |\n|---|---:|")
    print(f"| fly the relay ({name}) | {flown:.1f} |")
    print(f"| replay in ns-3, worker start (ns-3's import) included ({name}) | {replayed:.1f} |")
    print(f"| import ns-3 in this process | {imported:.1f} |")
    print(f"| one episode in a worker (mean) | {in_worker:.2f} |")
    print(f"| one episode in this process (mean of 8, the reference) | {in_process:.2f} |")
    print(f"| ratio worker / this process | {in_worker / in_process:.2f} |")
    print(f"| whole command's replay within the 5-minute bar | {replayed + flown < 300} |")


if __name__ == "__main__":
    main()
