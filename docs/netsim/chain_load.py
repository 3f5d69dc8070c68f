"""Collisions along a chain: one static 3-UAV chain (4 units apart, l_wave 5) carrying two
landmarks' UDP to the BS, at rising rates per landmark, 40 s of traffic, under each protocol.
``python docs/netsim/chain_load.py``; its output: chain_load.log."""

import torch

from uav_marl.envs.links import make_link
from uav_marl.netsim.ns3_replay import simulate
from uav_marl.netsim.options import NetsimOptions
from uav_marl.netsim.scenario import scenario_of

uav = torch.tensor([[4.0, 0.0], [8.0, 0.0], [12.0, 0.0]]).expand(41, 3, 2).clone()
landmarks = torch.tensor([[14.0, 1.0], [14.0, -1.0]])
print("| kbit/s per landmark | AODV PDR | OLSR PDR | DSDV PDR |\n|---:|---:|---:|---:|")
for rate in (64_000, 200_000, 400_000, 800_000):
    row = []
    for routing in ("aodv", "olsr", "dsdv"):
        options = NetsimOptions(routing=routing, rate_bps=rate)
        out = simulate(scenario_of(uav, landmarks, make_link(5.0), options), options)
        row.append(sum(out["rx"]) / sum(out["tx"]))
    print(f"| {rate / 1e3:.0f} | " + " | ".join(f"{p:.3f}" for p in row) + " |")
