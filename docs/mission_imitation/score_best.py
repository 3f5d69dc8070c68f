"""``score_best`` of runs on ``experiment=mission``'s 64 evaluation episodes, from the planner's
per-episode returns that ``docs/reward_design/mission_check`` keeps (``uav-marl-eval
policy=planner preset=mission episodes=64``: 100 CEM iterations from the relay's sequences, ~35
minutes of this machine), so that scoring a run does not plan the same episodes again.

Per episode the best-known return is the best of hovering, the relay and the planner (as
``uav-marl-eval yardstick=true`` takes it); ``score_best = (R - R_stay) / (R_best - R_stay)`` on
the episodes' means: 1 is the best-known plan, the relay's own figure is printed beside. The
evaluation layouts are checked equal to the planner's. Writes ``score_best.json`` to ``--out``.

    python docs/mission_imitation/score_best.py docs/mission_imitation/runs/*/eval_metrics.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from benchmarks.common import compose_config
from uav_marl.builders import env_keywords
from uav_marl.evaluation.score import normalised_score
from uav_marl.planning.cem import relay_sequences, sequence_returns
from uav_marl.planning.yardstick import evaluation_layouts

PLANNER = Path("docs/reward_design/mission_check/eval_metrics.json")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("evaluations", type=Path, nargs="+", help="eval_metrics.json files")
    parser.add_argument("--planner", type=Path, default=PLANNER)
    parser.add_argument("--out", type=Path, default=Path("docs/mission_imitation"))
    args = parser.parse_args(argv)
    planner = json.loads(args.planner.read_text())
    episodes, seed = planner["episodes"], planner["seed"]
    cfg = compose_config(["experiment=mission"])
    landmarks = evaluation_layouts(cfg.env, episodes=episodes, seed=seed)
    planned = torch.tensor(planner["per_episode/landmark_position"])
    assert torch.allclose(landmarks, planned), "the planner's episodes are not these"
    kwargs = env_keywords(cfg.env)
    steps = cfg.env.max_steps
    hover = torch.zeros(episodes, steps, cfg.env.n_uavs, dtype=torch.long)
    stay = sequence_returns(kwargs, landmarks, hover)
    relay = relay_sequences(kwargs, landmarks, steps)[1]
    plan = torch.tensor(planner["per_episode/team_return"])
    best = torch.maximum(torch.maximum(relay, plan), stay)
    out = {
        "planner": str(args.planner),
        "episodes": episodes,
        "seed": seed,
        "relay": normalised_score(float(relay.mean()), float(stay.mean()), float(best.mean())),
        "planner_score_best": normalised_score(
            float(plan.mean()), float(stay.mean()), float(best.mean())
        ),
        "runs": {},
    }
    for path in args.evaluations:
        metrics = json.loads(path.read_text())
        assert metrics["episodes"] == episodes and metrics["seed"] == seed, path
        assert torch.allclose(torch.tensor(metrics["per_episode/landmark_position"]), planned)
        ret = torch.tensor(metrics["per_episode/team_return"]).mean()
        out["runs"][str(path)] = {
            "score_best": normalised_score(float(ret), float(stay.mean()), float(best.mean())),
            "score": metrics["score"],
            "coverage_final": metrics["coverage_final"],
            "connected_rate": metrics["connected_rate"],
            "teacher": metrics.get("teacher"),
            "relay_slot_feature": metrics.get("relay_slot_feature", False),
        }
    (args.out / "score_best.json").write_text(json.dumps(out, indent=2))
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
