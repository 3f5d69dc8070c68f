"""Cost per frame of whole training configurations on one task, as ``uav-marl-train`` builds
them, interleaved iteration by iteration and reported as ratios against the first.

``python -m benchmarks.preset_cost [--base experiment=paper_mpe ...] [--iterations 4]``
``[--threads 1] [--variant NAME=OVERRIDE,OVERRIDE ...]``

Each variant is the Hydra config ``--base`` + its overrides (the run's own env, collector
size, network, epochs and minibatches); its env, loss, learner and TorchRL ``Collector`` are
built as the training loop builds them and it runs the loop's core
(``uav_marl.training.loop.iterations``: collect, GAE, PPO epochs). One iteration of each
variant in turn, ``--iterations`` rounds after an untimed warm-up round, so that other load on
the machine hits every variant alike. Prints, per variant, the collection's and the whole
iteration's frames/s, the update's seconds per iteration and the cost per frame relative to
the first variant (the reference: by default MAPPO 2 x 128, the learner of issue 19's
60-minute runs), and how many iterations an hour of it holds.

The default variants answer issue 28's cost question on the paper's swarm: today's MAT, the
recipe ``model=mat_swarm``, and the recipe with cheaper updates (fewer epochs, fewer and
larger minibatches). Whether the cheaper ones lose score is a training question
(docs/mat_paper_mpe/README.md, "Cost per frame").
"""

from __future__ import annotations

import argparse
import logging
import statistics

import torch
from torchrl.collectors import Collector

from benchmarks.common import compose_config, machine
from uav_marl.builders import make_env, make_loss, resolve_device
from uav_marl.config import Config
from uav_marl.training.loop import Learner
from uav_marl.training.loop import iterations as iterations_of

VARIANTS = {
    "MAPPO 2 x 128": ["algo=mappo", "model.num_cells=128"],
    "MAT (model=mat)": [],
    "MAT recipe (model=mat_swarm)": ["model=mat_swarm"],
    "recipe, 3 epochs": ["model=mat_swarm", "algo.epochs=3"],
    "recipe, 2 minibatches": ["model=mat_swarm", "algo.minibatches=2"],
}


def parse_variant(text: str) -> tuple[str, list[str]]:
    """``NAME=OVERRIDE,OVERRIDE`` (overrides may be empty) -> ``(NAME, [OVERRIDE, ...])``."""
    name, sep, overrides = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(
            f"--variant must be NAME=OVERRIDE[,OVERRIDE...], got {text!r}"
        )
    return name, [o for o in overrides.split(",") if o]


class Variant:
    """One configuration's collector and learner, advanced one iteration at a time."""

    def __init__(self, cfg: Config, device: torch.device, rounds: int):
        self.frames = cfg.collector.num_envs * cfg.collector.steps_per_env
        env = make_env(
            cfg.env, cfg.algo, cfg.model, num_envs=cfg.collector.num_envs, device=device,
            seed=cfg.experiment.seed,
        )  # fmt: skip
        loss = make_loss(
            cfg.algo, cfg.model, obs_dim=env.base_env.obs_dim, n_agents=env.base_env.n_uavs,
            device=device,
        )  # fmt: skip
        self.learner = Learner.build(loss, cfg.algo, device, self.frames)
        self.collector = Collector(
            env,
            loss.actor_network,
            frames_per_batch=self.frames,
            total_frames=self.frames * (rounds + 1),
            device=device,
            auto_register_policy_transforms=False,
        )
        self.loop = iterations_of(self.collector, self.learner, synchronize=device.type == "cuda")
        self.times: dict[str, list[float]] = {"collect": [], "update": [], "total": []}

    def step(self, timed: bool) -> None:
        _, _, seconds = next(self.loop)
        if timed:
            self.times["collect"].append(seconds["collect_s"])
            self.times["update"].append(seconds["update_s"])
            self.times["total"].append(seconds["collect_s"] + seconds["update_s"])

    def close(self) -> None:
        self.collector.shutdown()
        self.learner.gradient.close()


def table(results: dict[str, Variant]) -> list[str]:
    """Markdown rows: frames/s (collection, whole iteration), update s, cost per frame
    relative to the first variant, iterations per hour."""
    lines = [
        "| variant | collection frames/s | update s / iteration | whole iteration frames/s "
        "| cost per frame vs first | iterations per hour |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    reference = None
    for name, variant in results.items():
        collect = statistics.median(variant.times["collect"])
        update = statistics.median(variant.times["update"])
        total = statistics.median(variant.times["total"])
        per_frame = total / variant.frames
        reference = reference or per_frame
        lines.append(
            f"| {name} | {variant.frames / collect:,.0f} | {update:.2f} | "
            f"{variant.frames / total:,.0f} | {per_frame / reference:.2f}x | {3600 / total:,.0f} |"
        )
    return lines


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--base", nargs="+", default=["experiment=paper_mpe"])
    parser.add_argument("--iterations", type=int, default=4, help="timed rounds (>= 1)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (>= 1)")
    parser.add_argument("--device", default="auto")
    parser.add_argument(
        "--variant", type=parse_variant, action="append", default=None,
        help="NAME=OVERRIDE,OVERRIDE (repeatable; default: the issue-28 set)",
    )  # fmt: skip
    args = parser.parse_args(argv)
    if args.iterations < 1:
        parser.error(f"--iterations must be >= 1, got {args.iterations}")
    if args.threads < 1:
        parser.error(f"--threads must be >= 1, got {args.threads}")
    torch.set_num_threads(args.threads)
    device = resolve_device(args.device)
    variants = dict(args.variant) if args.variant else VARIANTS
    logging.getLogger("torchrl").setLevel(logging.WARNING)
    print(machine())
    print(f"base: {' '.join(args.base)}; {args.threads} torch thread(s), {device}\n")
    built = {
        name: Variant(compose_config([*args.base, *overrides]), device, args.iterations)
        for name, overrides in variants.items()
    }
    for round_ in range(args.iterations + 1):
        for variant in built.values():
            variant.step(timed=round_ > 0)
    print("\n".join(table(built)))
    for variant in built.values():
        variant.close()


if __name__ == "__main__":
    main()
