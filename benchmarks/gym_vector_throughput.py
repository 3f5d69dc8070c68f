"""Env steps/s of the natively batched gymnasium view vs gymnasium's ``SyncVectorEnv``.

``python -m benchmarks.gym_vector_throughput [--envs 16 256] [--uavs 6] [--repeats 5]``.
``gymnasium.make_vec("uav_marl/UavSwarm-v0", num_envs=N)`` is one ``UavSwarmEnv`` with
``num_envs = N`` (one tensor step per call); the reference is ``SyncVectorEnv`` over N single
envs of the same view (N steps per call). Both take the same pre-drawn NumPy actions for
``STEPS`` steps after a reset (past an episode end, so autoresets are timed too); the ratio
is the median of back-to-back pairs.
"""

from __future__ import annotations

import statistics

import gymnasium
import numpy as np
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from benchmarks.common import grid_arguments, measure_interleaved, print_header, rate, row
from uav_marl.envs import ENV_ID, UavSwarmGymEnv

STEPS = 120  # past the 100-step episode: one autoreset per env
KW = dict(accel=5.0)


def loop(vec, actions: np.ndarray):
    def run():
        vec.reset(seed=0)
        for a in actions:
            vec.step(a)

    return run


def bench(num_envs: int, n_uavs: int, repeats: int, steps: int = STEPS) -> dict[str, tuple]:
    native = gymnasium.make_vec(ENV_ID, num_envs=num_envs, n_uavs=n_uavs, **KW)
    sync = SyncVectorEnv(
        [lambda: UavSwarmGymEnv(n_uavs=n_uavs, **KW) for _ in range(num_envs)],
        autoreset_mode=AutoresetMode.NEXT_STEP,
    )
    actions = np.random.default_rng(0).integers(0, 5, size=(steps, num_envs, n_uavs))
    times = measure_interleaved(
        {"native": loop(native, actions), "sync": loop(sync, actions)}, repeats=repeats
    )
    work = num_envs * steps
    pairs = zip(times["sync"], times["native"], strict=True)
    return {
        "native": rate(work, times["native"]),
        "sync": rate(work, times["sync"]),
        "ratio": statistics.median(s / n for s, n in pairs),
    }


def report(num_envs: int, n_uavs: int, repeats: int, steps: int = STEPS) -> list[str]:
    """Table rows of :func:`bench`: both rates and the speed-up of the native view."""
    r = bench(num_envs, n_uavs, repeats, steps=steps)
    label = f"{num_envs} envs, n={n_uavs}"
    return [
        row(f"gymnasium make_vec (one batched env), {label}", *r["native"], "env-steps/s"),
        row(f"gymnasium SyncVectorEnv of single envs, {label}", *r["sync"], "env-steps/s"),
        f"| speed-up make_vec / SyncVectorEnv, {label} | {r['ratio']:.3g} | | |",
    ]


def main(argv=None) -> None:
    args = grid_arguments(__doc__, argv, envs=(16, 256))  # SyncVectorEnv of 4096 takes minutes
    print_header()
    for n in args.uavs:
        for b in args.envs:
            print("\n".join(report(b, n, args.repeats)))


if __name__ == "__main__":
    main()
