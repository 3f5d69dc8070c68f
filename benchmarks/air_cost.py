"""What flying in the air costs the env step: ``UavSwarmEnv`` steps/s of the paper's swarm in
the plane (the paper's unit disc), in the air under the unit disc (``dims=3``: one more
coordinate everywhere, the altitude band) and in the air under Al-Hourani's channel
(``env/link=a2g``: the elevation and excess loss of every ground pair per step).

``python -m benchmarks.air_cost [--envs 256 4096] [--uavs 6] [--repeats 7]``. The three run
interleaved (:func:`~benchmarks.common.measure_interleaved`) on the same pre-drawn actions of
the plane's five (so the air's UAVs stay on the ground band's floor or fly flat: the step's
cost, not the trajectory, is measured); each row prints its ratio to the plane's.
"""

from __future__ import annotations

import statistics

import torch

from benchmarks.common import grid_arguments, measure_interleaved, print_header, rate, row
from benchmarks.env_throughput import torchrl_loop
from uav_marl.envs import UavSwarmEnv

STEPS = 50
SETTINGS = {
    "plane, unit disc": dict(dims=2),
    "air, unit disc": dict(dims=3),
    "air, a2g urban": dict(dims=3, link={"name": "a2g"}),
}


def report(b: int, n: int, repeats: int, steps: int = STEPS) -> list[str]:
    """The three settings' rows for ``b`` envs of ``n`` UAVs, each with its ratio to the
    plane's (measured interleaved)."""
    gen = torch.Generator().manual_seed(0)
    actions = torch.randint(5, (steps, b, n), generator=gen)
    envs = {
        name: UavSwarmEnv(num_envs=b, n_uavs=n, accel=5.0, seed=0, **kw)
        for name, kw in SETTINGS.items()
    }
    times = measure_interleaved(
        {name: torchrl_loop(env, actions) for name, env in envs.items()}, repeats=repeats
    )
    plane = statistics.median(times["plane, unit disc"])
    rows = []
    for name, t in times.items():
        median, spread = rate(b * steps, t)
        label = f"{name}, {b} envs x {n} UAVs (x{plane / statistics.median(t):.2f} the plane's)"
        rows.append(row(label, median, spread, "steps/s"))
    return rows


def main(argv=None) -> None:
    args = grid_arguments(__doc__.split("\n\n")[0], argv)
    torch.set_num_threads(1)
    print_header()
    for n in args.uavs:
        for b in args.envs:
            print("\n".join(report(b, n, args.repeats)))


if __name__ == "__main__":
    main()
