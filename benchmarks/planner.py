"""Cost of the planning yardstick: candidates per second and the best return against the
number of iterations of the cross-entropy planner (``uav_marl.planning``).

``python -m benchmarks.planner [--preset paper_mpe] [--episodes 64] [--population 256]
[--iterations 200]``: plans the episodes of the evaluation seed (the layouts
``uav-marl-eval`` meets) from the relay's sequences, and prints the mean best team return,
its score on the relay's scale (0 hovering, 1 the relay) and the fraction of the final
improvement over the relay reached, at a few iteration counts, with the seconds so far, and
the first iteration whose mean best return is within 1% of the last iteration's (with the
seconds it took: the cost of planning to within 1% of the run's converged return, where the
last iterations no longer move it). The reference is the relay itself (iteration 0),
measured in the same run.
"""

from __future__ import annotations

import argparse
import time

import torch

from benchmarks.common import machine
from uav_marl.builders import env_keywords
from uav_marl.planning import PlannerConfig, plan_episodes, sequence_returns
from uav_marl.planning.yardstick import evaluation_layouts


def preset_env_kwargs(preset: str) -> dict:
    from benchmarks.common import compose_config

    cfg = compose_config([f"experiment={preset}"])
    return env_keywords(cfg.env), cfg.env


def report(preset: str, episodes: int, config: PlannerConfig, seed: int = 12345) -> list[str]:
    kwargs, env_cfg = preset_env_kwargs(preset)
    landmarks = evaluation_layouts(env_cfg, episodes=episodes, seed=seed)
    steps = kwargs["max_steps"]
    hover = sequence_returns(
        kwargs, landmarks, torch.zeros(episodes, steps, kwargs["n_uavs"], dtype=torch.long)
    )
    stamps: dict[int, float] = {}
    start = time.perf_counter()
    result = plan_episodes(
        kwargs, landmarks, config, progress=lambda i, _: stamps.__setitem__(i, time.perf_counter())
    )
    total = time.perf_counter() - start
    relay = result.init_returns
    gap = (result.returns - relay).mean().item()
    rows = []
    marks = sorted({0, *(i for i in (10, 25, 50, 100, 150, 200, 300) if i < config.iterations)})
    for i in [*marks, config.iterations]:
        best = result.curve[i]
        score = ((best - hover) / (relay - hover)).mean().item()
        reached = (best - relay).mean().item() / gap if gap > 0 else float("nan")
        seconds = stamps.get(i, start) - start
        rows.append(
            f"| {preset}, {episodes} episodes, iteration {i} | {best.mean().item():,.1f} "
            f"| {score:.3f} | {reached:.3f} | {seconds:.0f} |"
        )
    final = result.curve[-1].mean().item()
    within = (result.curve.mean(1) - final).abs() <= 0.01 * abs(final)
    first = int(within.nonzero()[0, 0])  # the last iteration always qualifies
    seconds = stamps.get(first, start) - start
    rows.append(
        f"| first iteration within 1% of iteration {config.iterations}'s return | {first} "
        f"| | | {seconds:.0f} |"
    )
    rows.append(
        f"| candidates per second ({config.population} per episode) | "
        f"{result.candidates / total:,.0f} | | | {total:.0f} |"
    )
    rows.append(f"| env steps per second | {result.candidates * steps / total:,.0f} | | | |")
    return rows


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--preset", default="paper_mpe")
    parser.add_argument("--episodes", type=int, default=64)
    parser.add_argument("--population", type=int, default=256)
    parser.add_argument("--elites", type=int, default=25)
    parser.add_argument("--iterations", type=int, default=200)
    parser.add_argument("--smoothing", type=float, default=0.5)
    parser.add_argument("--elite-memory", action="store_true", help="planner.elite_memory=true")
    parser.add_argument("--patience", type=int, default=0, help="planner.patience")
    parser.add_argument("--init-confidence", type=float, default=0.5)
    args = parser.parse_args(argv)
    config = PlannerConfig(
        population=args.population,
        elites=args.elites,
        iterations=args.iterations,
        smoothing=args.smoothing,
        elite_memory=args.elite_memory,
        patience=args.patience,
        init_confidence=args.init_confidence,
    )
    print(machine())
    print("| case | mean best team return | score (relay = 1) | of the final gain | s |")
    print("|---|---:|---:|---:|---:|")
    for row in report(args.preset, args.episodes, config):
        print(row, flush=True)


if __name__ == "__main__":
    main()
