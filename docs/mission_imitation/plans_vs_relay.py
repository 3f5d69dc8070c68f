"""Item 5's diagnosis: are the planner's plans readable off the relay's slots? The plans of an
expert-iteration run (``<run>/teacher_plans.pt``: layouts ``[L, m, 2]``, actions ``[L, T, n]``)
replayed through ``experiment=mission`` with ``env.relay_slot_feature=true``; at every state of
a plan, the plan's action against the relay's (what a student that reads the slot learns to
do), and how far each UAV flies from the slot the relay would give it. A plan is **taught by
the planner**, which knows the layouts and the dynamics. Writes ``plans_vs_relay.json``.

    python docs/mission_imitation/plans_vs_relay.py \
        docs/mission_imitation/runs/mission_ei_mappo128_s0
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from benchmarks.common import compose_config
from uav_marl.builders import make_env
from uav_marl.envs import RelayPolicy
from uav_marl.envs.heuristics import ACTION_KEY, POSITION_KEY
from uav_marl.training.teaching.expert_iteration import replay_plans


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run", type=Path, help="a run folder holding teacher_plans.pt")
    parser.add_argument("--plans", type=int, default=64, help="the first N plans (round 0)")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "plans_vs_relay.json")
    args = parser.parse_args(argv)
    plans = torch.load(args.run / "teacher_plans.pt", weights_only=True)
    layouts, actions = plans["layouts"][: args.plans], plans["actions"][: args.plans].long()
    returns = plans["returns"][: args.plans]
    cfg = compose_config(["experiment=mission", "env.relay_slot_feature=true"])
    env = make_env(cfg.env, cfg.algo, cfg.model, num_envs=len(layouts), device="cpu", seed=0)
    data = replay_plans(env, actions, layouts, returns)  # [E, T]
    relay = RelayPolicy(env)
    relay_action = relay(data.select(*relay.in_keys).clone())[ACTION_KEY]  # [E, T, n]
    plan_action = data[ACTION_KEY]
    agree = plan_action == relay_action
    slot_feature = data["agents", "observation"][..., -2:]  # the slot relative to the UAV
    gap = slot_feature.norm(dim=-1)  # [E, T, n]: how far the UAV is from its relay slot
    waits = plan_action == 0
    thirds = torch.tensor_split(torch.arange(agree.shape[1]), 3)
    relay_gap = None
    with torch.no_grad():  # the relay's own gap to its slot on the same layouts
        own = env.rollout(agree.shape[1], relay, tensordict=env.reset_with_landmarks(layouts),
                          auto_reset=False)  # fmt: skip
        relay_gap = float(own["agents", "observation"][..., -2:].norm(dim=-1).mean())
    summary = {
        "command": "python docs/mission_imitation/plans_vs_relay.py " + str(args.run),
        "label": "plans taught by the planner (knows the layouts and the dynamics)",
        "plans": len(layouts),
        "plan_return_mean": float(returns.mean()),
        "agreement_plan_vs_relay": float(agree.float().mean()),
        "agreement_where_plan_waits": float(agree[waits].float().mean()),
        "agreement_where_plan_thrusts": float(agree[~waits].float().mean()),
        "plan_wait_share": float(waits.float().mean()),
        "agreement_by_third": [float(agree[:, t].float().mean()) for t in thirds],
        "agreement_by_uav": agree.float().mean((0, 1)).tolist(),
        "slot_gap_mean_plan": float(gap.mean()),
        "slot_gap_mean_relay": relay_gap,
        "slot_gap_by_third_plan": [float(gap[:, t].mean()) for t in thirds],
        "uav_spread_plan": float(data[POSITION_KEY].norm(dim=-1).mean()),
    }
    args.out.write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
