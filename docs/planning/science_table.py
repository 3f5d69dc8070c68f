"""The science table with the planning yardstick (issue 30, item 5).

``python docs/planning/science_table.py [--episodes 64] [--iterations 100] [--out
docs/planning/science_table.md]`` evaluates, on ``quick``, ``paper_mpe`` and ``paper_mpe``
under ``env/link=sinr``, the same held-out episodes (seed 12345) with hovering, random
actions, the scripted relay, the relay variant of issue 19 (``spacing=0.98``), the planner
(Table II's reward of each env, started from the relay) and the shipped learned policies,
each with its team return, ``score`` (0 hovering, 1 the relay), ``score_best`` (1 the best
of hovering, the relay and the planner on each episode), coverage, connectivity, landmark
approach, UAVs away and excess UAVs. The planner's episodes are planned once per env (the
plan cache, ``uav_marl.planning.plan_cache``) for its row and for ``score_best``.

Learned policies are greedy, on their checkpoint's own env, with the link model of the row's
env: ``paper_mpe``'s checkpoints were trained under the unit disc, so under ``sinr`` they
are evaluated on a link model they never saw (said in the row).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from functools import partial
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from uav_marl.builders import env_keywords
from uav_marl.config import CONF_DIR, Config, register_configs
from uav_marl.envs import RandomPolicy, RelayPolicy, StayPolicy
from uav_marl.evaluation import write_evaluation
from uav_marl.planning import PlannerConfig, PlannerPolicy
from uav_marl.planning.yardstick import best_returns
from uav_marl.training.checkpoint import load_checkpoint, load_policy

ENVS = {
    "quick": ["experiment=quick"],
    "paper_mpe": ["experiment=paper_mpe"],
    "paper_mpe, sinr": ["experiment=paper_mpe", "env/link=sinr"],
}
# The shipped policies and the 60-minute runs of issue 19, by the preset they were trained on.
CHECKPOINTS = {
    "paper_mpe": {
        "MAT, pure RL, 2 h (`docs/mat_paper_mpe/mat_2h_preset`)": (
            "docs/mat_paper_mpe/mat_2h_preset/checkpoint.pt"
        ),
        "MAPPO, pure RL, 60 min, seed 0": (
            "docs/paper_mpe_budget/runs/pure_s0/checkpoints/checkpoint.pt"
        ),
        "MAPPO, **taught** by the relay, 60 min (`pretrained/paper_mpe_taught`)": (
            "pretrained/paper_mpe_taught/checkpoint.pt"
        ),
    },
}
COLUMNS = (
    ("team_return_mean", "team return", "{:,.0f}"),
    ("score", "score", "{:.2f}"),
    ("score_best", "score_best", "{:.2f}"),
    ("coverage_final", "coverage", "{:.2f}"),
    ("connected_rate", "connected", "{:.2f}"),
    ("landmark_approach", "closest approach", "{:.2f}"),
    ("n_flying_mean", "UAVs away", "{:.2f}"),
    ("excess_uavs", "excess UAVs", "{:.2f}"),
)


def env_config(overrides: list[str]):
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        return OmegaConf.to_object(compose("config", overrides=overrides)).env


def rows_of_env(name: str, env_cfg, episodes: int, planner: PlannerConfig, out: Path) -> list:
    cfg = Config(env=env_cfg)
    started = time.perf_counter()
    yardstick = best_returns(env_cfg, episodes=episodes, seed=12345, config=planner)
    print(f"{name}: yardstick in {time.perf_counter() - started:.0f} s ({yardstick['file']})")
    policies = {
        "hovering at the BS": StayPolicy,
        "random actions": partial(RandomPolicy, seed=12345),
        "scripted relay (spacing 0.9, the scale's 1)": RelayPolicy,
        "relay, spacing 0.98 (issue 19)": partial(RelayPolicy, spacing=0.98),
        "**planner** (Table II's reward, from the relay)": partial(
            PlannerPolicy, env_kwargs=env_keywords(env_cfg), config=planner
        ),
    }
    rows = []
    for label, policy in policies.items():
        rows.append((label, evaluate(policy, cfg, episodes, yardstick, out / name / label)))
    trained_on = name.split(",")[0]
    for label, path in CHECKPOINTS.get(trained_on, {}).items():
        policy, run_cfg = load_policy(load_checkpoint(path), torch.device("cpu"))
        if run_cfg.env.link != env_cfg.link:
            label += f" (trained under {run_cfg.env.link.name})"
            run_cfg = replace(run_cfg, env=replace(run_cfg.env, link=env_cfg.link))
        rows.append((label, evaluate(policy, run_cfg, episodes, yardstick, out / name / label)))
    return rows


def evaluate(policy, cfg, episodes: int, yardstick: dict, out_dir: Path) -> dict:
    with torch.random.fork_rng(devices=[]):
        return write_evaluation(
            policy, cfg, out_dir, episodes=episodes, seed=12345, device=torch.device("cpu"),
            figures=False, gif=False, sampled=False, label="table", yardstick=yardstick,
        )  # fmt: skip


def markdown(tables: dict[str, list], episodes: int, planner: PlannerConfig) -> str:
    lines = [
        "# The science table with the planning yardstick (issue 30)",
        "",
        f"Output of `python docs/planning/science_table.py --episodes {episodes} --iterations "
        f"{planner.iterations}`: {episodes} held-out episodes (seed 12345) per env; planner "
        f"population {planner.population}, {planner.elites} elites, {planner.iterations} "
        f"iterations, smoothing {planner.smoothing}, started from the relay. `score`: 0 "
        "hovering, 1 the relay; `score_best`: 1 the best of hovering, the relay and the planner "
        "on each episode (a plan knows the landmarks and the dynamics: a yardstick, not a "
        "policy). Learned policies greedy.",
        "",
    ]
    for name, rows in tables.items():
        lines += [f"## {name}", ""]
        lines.append("| policy | " + " | ".join(title for _, title, _ in COLUMNS) + " |")
        lines.append("|---|" + "---:|" * len(COLUMNS))
        for label, metrics in rows:
            cells = [
                fmt.format(metrics[key]) if key in metrics else "n/a" for key, _, fmt in COLUMNS
            ]
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=64)
    parser.add_argument("--iterations", type=int, default=100)
    parser.add_argument("--envs", nargs="+", default=list(ENVS))
    parser.add_argument("--out", type=Path, default=Path("docs/planning/science_table.md"))
    args = parser.parse_args()
    register_configs()
    planner = PlannerConfig(iterations=args.iterations)
    runs = Path("runs/science_table")
    tables = {}
    for name in args.envs:
        tables[name] = rows_of_env(name, env_config(ENVS[name]), args.episodes, planner, runs)
        args.out.write_text(markdown(tables, args.episodes, planner))
        print(f"wrote {args.out}", flush=True)


if __name__ == "__main__":
    main()
