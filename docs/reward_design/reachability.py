"""The reachability map of a mission preset: which landmarks of the held-out episodes the
best-known plan reaches, which only the relay reaches, and which neither reaches.

Reads the planner's evaluation (``uav-marl-plan preset=<preset> episodes=64``'s
``eval_metrics.json``: ``per_episode/landmark_visited`` and ``landmark_position``), flies the
relay on the same episodes, and writes ``reachability_<preset>.png`` and the counts:

    python docs/reward_design/reachability.py runs/mission_check/eval_metrics.json --preset mission
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from uav_marl.analysis.plotting import plot_reachability, reach_classes
from uav_marl.config import CONF_DIR, register_configs
from uav_marl.envs import RelayPolicy
from uav_marl.evaluation.rollout import run_episodes


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("plan_metrics", type=Path, help="the planner's eval_metrics.json")
    parser.add_argument("--preset", default="mission")
    parser.add_argument("--out", type=Path, default=Path("docs/reward_design"))
    args = parser.parse_args(argv)
    plan = json.loads(args.plan_metrics.read_text())
    register_configs()
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = OmegaConf.to_object(compose("config", overrides=[f"experiment={args.preset}"]))
    relay, _ = run_episodes(
        RelayPolicy, cfg, episodes=plan["episodes"], seed=plan["seed"], device=torch.device("cpu")
    )
    landmarks = np.array(plan["per_episode/landmark_position"])
    if not np.allclose(landmarks, np.array(relay["per_episode/landmark_position"])):
        raise ValueError(f"{args.plan_metrics} was not planned on the {args.preset} episodes")
    visited = {
        "planner": np.array(plan["per_episode/landmark_visited"]),
        "relay": np.array(relay["per_episode/landmark_visited"]),
    }
    classes = reach_classes(visited)
    per_episode = visited["planner"].sum(1) - visited["relay"].sum(1)
    distance = np.linalg.norm(landmarks, axis=-1)
    summary = {
        "preset": args.preset,
        "episodes": int(plan["episodes"]),
        "coverage_planner": float(visited["planner"].mean()),
        "coverage_relay": float(visited["relay"].mean()),
        "episodes_planner_below_relay": np.flatnonzero(per_episode < 0).tolist(),
        "episodes_planner_above_relay": np.flatnonzero(per_episode > 0).tolist(),
        "landmarks_reached_by_neither": int((classes == 2).sum()),
        "nearest_landmark_reached_by_neither": float(distance[classes == 2].min())
        if (classes == 2).any()
        else None,
        "farthest_landmark_reached_by_the_planner": float(distance[classes == 0].max()),
    }
    out = args.out / f"reachability_{args.preset}.png"
    title = f"experiment={args.preset}, {summary['episodes']} held-out episodes"
    plot_reachability(
        landmarks, visited, out, l_wave=cfg.env.l_wave, limit=cfg.env.limit, title=title
    )
    (args.out / f"reachability_{args.preset}.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary, indent=2))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
