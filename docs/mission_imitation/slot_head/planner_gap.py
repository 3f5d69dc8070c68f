"""What the planner's last 3.5% over the relay is (issue 49, item 3): on the 64 held-out episodes
of ``experiment=mission`` (seed 12345), the relay and the planner (a yardstick: it knows the
landmarks and the dynamics) flown side by side, and per episode the team return, each reward
term's sum, the UAVs flown, the step each landmark is first visited and each UAV's return.

``python docs/mission_imitation/slot_head/planner_gap.py [--episodes 64]`` (the planner's plans
come from the plan cache, ``$UAV_MARL_CACHE/plans``; planned when absent, ~6 minutes).
Prints where the gap lies: which episodes, which terms, which UAVs, and what the planner does
that the relay does not.
"""

from __future__ import annotations

import argparse
from functools import partial

import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from uav_marl.builders import env_keywords, make_env
from uav_marl.config import CONF_DIR, register_configs
from uav_marl.envs import RelayPolicy, StayPolicy
from uav_marl.planning import PlannerConfig, PlannerPolicy

TERMS = ("landmark", "separation", "connectivity", "base", "visit")


@torch.no_grad()
def fly(policy_factory, cfg, episodes: int, seed: int) -> dict:
    torch.manual_seed(seed)
    env = make_env(
        cfg.env, None, cfg.model, num_envs=episodes, device=torch.device("cpu"), seed=seed
    )
    policy = policy_factory(env)
    reset = env.reset()
    data = env.rollout(cfg.env.max_steps, policy, tensordict=reset, auto_reset=False)
    nxt = data["next"]
    weights = env.base_env.reward_weights  # the weights in use (derived ones resolved)
    terms = {
        k: (weights[k] * nxt["agents", "reward_terms", k]).sum((1, 2, 3)) for k in TERMS
    }  # [E]: the weighted term's team sum
    visited = nxt["landmark_visited"]  # [E, T, m]
    first = torch.where(visited.any(1), visited.float().argmax(1), -1)  # [E, m]
    position = nxt["agents", "position"]  # [E, T, n, 2]
    flown = (position.norm(dim=-1) > 0.5).any(1)  # [E, n]: left the BS at some step
    return {
        "team": nxt["agents", "reward"].sum((1, 2, 3)),
        "uav": nxt["agents", "reward"].sum((1, 3)),  # [E, n]
        "terms": terms,
        "first_visit": first,  # [E, m], -1: never
        "coverage": visited[:, -1].float().mean(-1),
        "flown": flown.float().sum(-1),
        "connected": nxt["connected"].float().mean(1).squeeze(-1),
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--episodes", type=int, default=64)
    args = parser.parse_args()
    torch.set_num_threads(1)
    register_configs()
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = OmegaConf.to_object(compose("config", overrides=["experiment=mission"]))
    relay = fly(RelayPolicy, cfg, args.episodes, 12345)
    planner = fly(
        partial(PlannerPolicy, env_kwargs=env_keywords(cfg.env), config=PlannerConfig()),
        cfg,
        args.episodes,
        12345,
    )
    stay = fly(StayPolicy, cfg, args.episodes, 12345)
    gap = planner["team"] - relay["team"]  # [E]
    scale = (relay["team"] - stay["team"]).mean()
    best_scale = planner["team"].mean() - stay["team"].mean()
    print(
        f"mean team return: relay {relay['team'].mean():.0f}, "
        f"planner {planner['team'].mean():.0f}, hovering {stay['team'].mean():.0f}; "
        f"the planner's gap over the relay = {gap.mean() / best_scale:.3f} of the planner's "
        f"scale (1 - the relay's score_best), {gap.mean() / scale:.3f} of the relay's"
    )
    order = gap.argsort(descending=True)
    share = gap[order].cumsum(0) / gap.sum()
    top = int((share < 0.5).sum()) + 1
    print(
        f"episodes: the planner is better on {(gap > 0).sum()} of {args.episodes}, worse on "
        f"{(gap < 0).sum()}; half the gap comes from the {top} best episodes {order[:top].tolist()}"
    )
    print("| term (weighted team sum per episode) | relay | planner | planner - relay |")
    print("|---|---:|---:|---:|")
    for k in TERMS:
        r, p = relay["terms"][k].mean(), planner["terms"][k].mean()
        print(f"| {k} | {r:.0f} | {p:.0f} | {p - r:+.0f} |")
    for name, key in (
        ("coverage", "coverage"),
        ("UAVs flown", "flown"),
        ("connected", "connected"),
    ):
        print(f"{name}: relay {relay[key].mean():.3f}, planner {planner[key].mean():.3f}")
    both = (relay["first_visit"] >= 0) & (planner["first_visit"] >= 0)
    earlier = (relay["first_visit"] - planner["first_visit"])[both].float()
    planner_only = (planner["first_visit"] >= 0) & (relay["first_visit"] < 0)
    relay_only = (relay["first_visit"] >= 0) & (planner["first_visit"] < 0)
    print(
        f"landmarks both visit: {int(both.sum())}; the planner visits them "
        f"{earlier.mean():.1f} steps earlier on average (median {earlier.median():.0f}); "
        f"visited by the planner only: {int(planner_only.sum())}, "
        f"by the relay only: {int(relay_only.sum())}"
    )
    per_uav = (planner["uav"] - relay["uav"]).mean(0)
    print("per UAV (index order), planner - relay return:", [round(v, 0) for v in per_uav.tolist()])
    fewer = relay["flown"] - planner["flown"]
    print(
        f"episodes where the planner flies fewer UAVs: {(fewer > 0).sum()} (their gap "
        f"{gap[fewer > 0].mean():.0f} per episode), the same number: {(fewer == 0).sum()} "
        f"(gap {gap[fewer == 0].mean():.0f})"
    )


def spacing_sweep(episodes: int = 64) -> None:
    """The relay at other chain spacings (its one knob): how much of the gap a teacher closes by
    spacing its chains nearer the separation term's preferred ``l_wave``."""
    register_configs()
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = OmegaConf.to_object(compose("config", overrides=["experiment=mission"]))
    stay = fly(StayPolicy, cfg, episodes, 12345)["team"].mean()
    planner = fly(
        partial(PlannerPolicy, env_kwargs=env_keywords(cfg.env), config=PlannerConfig()),
        cfg,
        episodes,
        12345,
    )["team"].mean()
    print("| relay spacing | team return | score_best | coverage | connected | separation |")
    print("|---:|---:|---:|---:|---:|---:|")
    for spacing in (0.8, 0.9, 0.95, 0.98, 0.99, 0.999):
        out = fly(partial(RelayPolicy, spacing=spacing), cfg, episodes, 12345)
        best = (out["team"].mean() - stay) / (planner - stay)
        print(
            f"| {spacing} | {out['team'].mean():.0f} | {best:.3f} | {out['coverage'].mean():.3f} "
            f"| {out['connected'].mean():.3f} | {out['terms']['separation'].mean():.0f} |"
        )


if __name__ == "__main__":
    main()
    spacing_sweep()
