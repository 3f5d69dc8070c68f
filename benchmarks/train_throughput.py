"""Whole-iteration training speed at the paper's iteration size, as ``uav-marl-train`` runs it.

``python -m benchmarks.train_throughput [--envs 256] [--steps 100] [--uavs 6] [--iterations 3]``
``[--max-steps 100] [--chunk-frames N] [--gradient-workers N] [--compile] [--device cuda]``

Per iteration: TorchRL ``Collector`` over ``UavSwarmEnv`` with ``MATActor`` (``--envs`` x
``--steps`` frames), then the learner's update (GAE, value norm, 10 epochs x 1 minibatch,
gradient accumulated over ``chunk_frames`` chunks): the training loop's own core,
``uav_marl.training.loop.iterations``. Prints frames/s of the whole iteration,
the collection / update split, the peak memory, and the time 5,000 such iterations take.
``--compile`` builds the pipeline as ``compile=true`` does (env step and MAT forward compiled).
"""

from __future__ import annotations

import argparse
import statistics

import torch
from torchrl.collectors import Collector

from benchmarks.common import make_setup, peak_rss_mb, print_header, row
from uav_marl.algorithms import AlgorithmConfig, MATConfig
from uav_marl.builders import resolve_device
from uav_marl.training.loop import Learner
from uav_marl.training.loop import iterations as iterations_of
from uav_marl.training.update import gradient_settings


def bench(
    num_envs: int,
    steps: int,
    n_uavs: int,
    iterations: int,
    algo: AlgorithmConfig,
    device: torch.device,
    compile: bool = False,
    max_steps: int = 100,
) -> dict[str, list[float]]:
    """Seconds per iteration (``collect``, ``update``, ``total``) of ``iterations`` timed
    iterations after a warm-up one; each collects ``steps`` steps of ``num_envs`` envs whose
    episodes last ``max_steps``."""
    torch.manual_seed(0)
    env, actor, loss = make_setup(
        num_envs, n_uavs, max_steps=max_steps, algo=algo, device=device, compile=compile
    )
    frames = num_envs * steps
    learner = Learner.build(loss, algo, device, frames)
    collector = Collector(
        env,
        actor,
        frames_per_batch=frames,
        total_frames=frames * (iterations + 1),
        device=device,
        auto_register_policy_transforms=False,
    )
    times: dict[str, list[float]] = {"collect": [], "update": [], "total": []}
    synchronize = device.type == "cuda"
    loop = iterations_of(collector, learner, synchronize=synchronize)
    for i, (_, _, seconds) in enumerate(loop):
        if i > 0:  # the first iteration warms up allocators and kernels
            times["collect"].append(seconds["collect_s"])
            times["update"].append(seconds["update_s"])
            times["total"].append(seconds["collect_s"] + seconds["update_s"])
    collector.shutdown()
    learner.gradient.close()
    return times


def report(
    num_envs: int,
    steps: int,
    n_uavs: int,
    iterations: int,
    algo: AlgorithmConfig,
    device: torch.device,
    compile: bool = False,
    max_steps: int = 100,
) -> list[str]:
    """Table rows of :func:`bench`: whole iteration, collection, update, 5,000 iterations."""
    t = bench(num_envs, steps, n_uavs, iterations, algo, device, compile, max_steps)
    frames = num_envs * steps
    chunk, workers = gradient_settings(algo, device)
    label = (
        f"{num_envs} envs x {steps} steps, n={n_uavs}, {algo.epochs} epochs, "
        f"{f'chunks of {chunk}' if chunk else 'one pass'}, {workers} workers"
        f"{', compiled' if compile else ''}"
    )

    def fps_row(name: str, seconds: list[float]) -> str:
        fps = [frames / x for x in seconds]
        return row(
            f"{name}, {label}", statistics.median(fps), (max(fps) - min(fps)) / 2, "frames/s"
        )

    total = statistics.median(t["total"])
    return [
        fps_row("whole iteration (collect + GAE + PPO)", t["total"]),
        fps_row("  collection", t["collect"]),
        f"|   update (GAE + PPO epochs), {label} | {statistics.median(t['update']):.2f} | | s |",
        f"|   5,000 iterations, {label} | {5000 * total / 3600:.1f} | | hours |",
    ]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--envs", type=int, nargs="+", default=[256])
    parser.add_argument("--steps", type=int, default=100, help="rollout steps per iteration")
    parser.add_argument("--max-steps", type=int, default=100, help="episode length")
    parser.add_argument("--uavs", type=int, nargs="+", default=[6])
    parser.add_argument("--iterations", type=int, default=3)
    parser.add_argument(
        "--chunk-frames", type=int, default=None, help="default: 1600 on a CPU, one pass on a GPU"
    )
    parser.add_argument("--gradient-workers", type=int, default=MATConfig.gradient_workers)
    parser.add_argument("--device", default="auto")
    parser.add_argument(
        "--compile", action="store_true", help="as compile=true: env step and MAT forward compiled"
    )
    args = parser.parse_args(argv)
    device = resolve_device(args.device)
    algo = MATConfig(chunk_frames=args.chunk_frames, gradient_workers=args.gradient_workers)
    print_header()
    for n in args.uavs:
        for b in args.envs:
            rows = report(
                b, args.steps, n, args.iterations, algo, device, args.compile, args.max_steps
            )
            print("\n".join(rows))
    print(f"| peak memory (RSS) of this process | {peak_rss_mb():,.0f} | | MB |")
    if device.type == "cuda":
        print(f"| peak CUDA memory | {torch.cuda.max_memory_allocated() / 2**20:,.0f} | | MB |")


if __name__ == "__main__":
    main()
