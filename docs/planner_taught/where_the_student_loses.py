"""Where a student taught by the planner loses the plan's return (issue 37's question).

Takes a planner-taught run's warm-started checkpoint (iteration 0, before PPO) and the plans
it was fitted to (``<run>/teacher_plans.pt``, the first ``--plans`` of them: round 0's, made
from the relay's sequence with the full planner), and compares, on those training layouts:

- **along the plan** (the plan's own states, what cloning fits): the student's greedy
  agreement with the plan per step, split by what the plan does there: *waits* (action 0,
  no thrust), *turns* (an action other than the UAV's previous one) or *goes on*;
- **in closed loop** (the student flying on its own): the share of UAVs routed to the BS
  per step and per UAV, the step each UAV first leaves the plan, and the team return lost
  against the plan per third of the episode.

Writes ``where_the_student_loses.json`` and ``.png`` to ``--out``. Taught by the planner:
never pure RL.

    python docs/planner_taught/where_the_student_loses.py runs/ei/mappo_s0_warm \
        --plans-from runs/ei/mappo_s0 --out docs/planner_taught
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from uav_marl.analysis.plotting import save_figure
from uav_marl.builders import make_env
from uav_marl.envs.network import network_state
from uav_marl.objectives.teacher import own_greedy_actions
from uav_marl.training.checkpoint import load_checkpoint, load_policy
from uav_marl.training.teaching.expert_iteration import PLANS_FILE, fly, replay_plans

ACTION = ("agents", "action")


def routed(data, link) -> torch.Tensor:
    """``[E, T, n]`` bool: each UAV has a route to the BS after each step."""
    nxt = data["next"]
    net = network_state(nxt["agents", "position"], nxt["landmark_position"], link)
    return net["hops"] >= 0


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run", type=Path, help="the run dir of the warm-started checkpoint")
    parser.add_argument("--plans-from", type=Path, default=None, help="default: the run")
    parser.add_argument("--plans", type=int, default=64)
    parser.add_argument("--out", type=Path, default=Path("docs/planner_taught"))
    args = parser.parse_args(argv)
    device = torch.device("cpu")
    checkpoint = load_checkpoint(args.run)
    actor, cfg = load_policy(checkpoint, device)
    plans = torch.load((args.plans_from or args.run) / PLANS_FILE, weights_only=False)
    layouts = plans["layouts"][: args.plans]
    actions = plans["actions"][: args.plans].long()
    returns = plans["returns"][: args.plans]
    e, steps, n = actions.shape
    env = make_env(cfg.env, cfg.algo, cfg.model, num_envs=e, device=device, seed=0)
    link = env.base_env.link
    torch.manual_seed(0)
    along = replay_plans(env, actions, layouts, returns)  # [E, T] on the plan's states
    agree = (own_greedy_actions(actor, along) == actions).float()  # [E, T, n]
    previous = torch.cat([torch.zeros_like(actions[:, :1]), actions[:, :-1]], 1)
    waits = actions == 0
    turns = ~waits & (actions != previous)
    goes_on = ~waits & ~turns
    student = fly(env, actor, steps, greedy=True, layouts=layouts)
    plan_routed, student_routed = routed(along, link), routed(student, link)
    flown = student.get(ACTION)
    left = flown != actions  # [E, T, n]
    first_leave = torch.where(left.any(1), left.float().argmax(1), torch.full((e, n), steps))
    plan_reward = along["next", "agents", "reward"].sum((-2, -1))  # [E, T]
    student_reward = student["next", "agents", "reward"].sum((-2, -1))
    gap = (plan_reward - student_reward).mean(0)  # [T]: return lost per step
    thirds = [float(part.sum()) for part in gap.tensor_split(3)]
    summary = {
        "run": str(args.run),
        "plans": e,
        "plan_return": float(plan_reward.sum(1).mean()),
        "student_return": float(student_reward.sum(1).mean()),
        "agreement_along_plan": float(agree.mean()),
        "agreement_where_plan_waits": float(agree[waits].mean()),
        "agreement_where_plan_turns": float(agree[turns].mean()),
        "agreement_where_plan_goes_on": float(agree[goes_on].mean()),
        "share_of_decisions": {
            "waits": float(waits.float().mean()),
            "turns": float(turns.float().mean()),
            "goes_on": float(goes_on.float().mean()),
        },
        "routed_plan": float(plan_routed.float().mean()),
        "routed_student": float(student_routed.float().mean()),
        "routed_student_per_uav": student_routed.float().mean((0, 1)).tolist(),
        "routed_plan_per_uav": plan_routed.float().mean((0, 1)).tolist(),
        "first_step_off_plan_per_uav_median": first_leave.float().median(0).values.tolist(),
        "return_lost_per_third": thirds,
        "agreement_along_plan_per_uav": agree.mean((0, 1)).tolist(),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "where_the_student_loses.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary, indent=2))

    import matplotlib.pyplot as plt

    t = np.arange(1, steps + 1)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))

    def per_step(values, mask):
        m = mask.float().sum((0, 2))
        return ((values * mask).sum((0, 2)) / m.clamp(min=1)).numpy(), m.numpy() > 0

    for label, mask in (("plan waits", waits), ("plan turns", turns), ("plan goes on", goes_on)):
        curve, ok = per_step(agree, mask)
        axes[0].plot(t[ok], curve[ok], label=label)
    axes[0].set(title="student's greedy agreement along the plan", xlabel="step", ylim=(0, 1.02))
    axes[0].legend(fontsize="small")
    axes[1].plot(t, plan_routed.float().mean((0, 2)).numpy(), label="plan", color="black")
    for i in range(n):
        axes[1].plot(t, student_routed[:, :, i].float().mean(0).numpy(), lw=0.9,
                     label=f"student, UAV {i}")  # fmt: skip
    axes[1].set(title="UAVs routed to the BS (closed loop)", xlabel="step", ylim=(0, 1.02))
    axes[1].legend(fontsize="x-small", ncol=2)
    axes[2].plot(t, np.cumsum(gap.numpy()))
    axes[2].set(title="team return lost against the plan, cumulative", xlabel="step")
    fig.suptitle(f"taught by the planner (not pure RL): warm-started student on {e} training plans")
    save_figure(fig, args.out / "where_the_student_loses.png")
    print(f"wrote {args.out / 'where_the_student_loses.json'} and .png")


if __name__ == "__main__":
    main()
