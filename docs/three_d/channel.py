"""The air-to-ground link model's figures per environment (docs/three_d.md): Al-Hourani's
optimal elevation, the budget, the altitude of the widest footprint for a visit radius, and
the relay's chain altitude and spacing for a swarm.

    python docs/three_d/channel.py --visit-radius 0.5 --n-uavs 6     # paper3d's
    python docs/three_d/channel.py --visit-radius 1.0 --n-uavs 3     # quick3d's
"""

from __future__ import annotations

import argparse
import math

from uav_marl.envs import RelayPolicy, UavSwarmEnv
from uav_marl.envs.air_to_ground import ENVIRONMENTS


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--visit-radius", type=float, default=0.5)
    parser.add_argument("--n-uavs", type=int, default=6)
    parser.add_argument("--l-wave", type=float, default=5.0)
    parser.add_argument("--z-max", type=float, default=3.0)
    args = parser.parse_args(argv)
    print(f"visit_radius {args.visit_radius}, {args.n_uavs} UAVs, l_wave {args.l_wave}, "
          f"z in [0, {args.z_max}] (env units; 100 m each)\n")  # fmt: skip
    print(
        "| environment | optimal elevation, deg | PL_max, dB | footprint altitude | BS link's "
        "slant range at 30 / 60 / 90 deg | relay chain altitude | relay spacing |"
    )
    print("|---|---:|---:|---:|---|---:|---:|")
    for name in ENVIRONMENTS:
        link = {"name": "a2g", "environment": name}
        env = UavSwarmEnv(n_uavs=args.n_uavs, l_wave=args.l_wave, visit_radius=args.visit_radius,
                          dims=3, z_max=args.z_max, link=link)  # fmt: skip
        link, relay = env.link, RelayPolicy(env)
        slants = []
        for theta in (30.0, 60.0, 90.0):
            # the slant distance d with d * 10^(excess / 20) = l_wave at this elevation
            unit = link.ground_distance(*_pair(1.0, theta))
            slants.append(args.l_wave / float(unit))
        print(f"| {name} | {link.optimal_elevation_deg:.2f} | {link.max_path_loss_db:.1f} | "
              f"{relay.altitudes.visit:.3f} | {' / '.join(f'{s:.2f}' for s in slants)} | "
              f"{relay.altitudes.chain:.2f} | {relay.link_length:.2f} |")  # fmt: skip


def _pair(distance: float, theta_deg: float):
    import torch

    d = torch.tensor(distance, dtype=torch.float64)
    return d, d * math.sin(math.radians(theta_deg))


if __name__ == "__main__":
    main()
