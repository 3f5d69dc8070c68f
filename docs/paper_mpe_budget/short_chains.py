"""What the paper's reward pays for reaching a landmark, against stopping short of it.

The scripted relay, with every chain's end placed ``short`` units before its landmark (the
chain sized for the shortened distance, so it stays linked), scored on the paper's swarm
(``experiment=paper_mpe``: Table II swarm and weights, MPE actuation) on 256 held-out episodes
(seed 12345) against the usual references (0 hovering, 1 the default relay). Then, for each
checkpoint given, how close its greedy policy's UAVs ever come to the landmarks it never
visits, and how far those landmarks are from the BS.

    python docs/paper_mpe_budget/short_chains.py [--checkpoint RUN_DIR ...]

R_l is minus the distance of the nearest UAV to each unvisited landmark, so a chain that
stops ``short`` units away loses only about ``short`` per step on that landmark, while a
visit needs a UAV within ``env.visit_radius`` (0.5). The output is in
``docs/paper_mpe_budget/short_chains.md``.
"""

from __future__ import annotations

import argparse

import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf
from torchrl.envs.utils import ExplorationType, set_exploration_type

from uav_marl.builders import make_env
from uav_marl.config import CONF_DIR, Config, register_configs
from uav_marl.envs import RelayPolicy
from uav_marl.evaluation.score import scored_metrics
from uav_marl.metrics import closest_approach
from uav_marl.training.checkpoint import load_checkpoint, load_policy

EPISODES, SEED = 256, 12345


class ShortRelay(RelayPolicy):
    """``RelayPolicy`` whose chains end ``short`` units before their landmark (at the BS if
    the landmark is nearer than that)."""

    def __init__(self, env, spacing: float = 0.9, short: float = 0.0):
        super().__init__(env, spacing=spacing)
        self.short = short

    def targets(self, tensordict):
        landmarks = tensordict.get("landmark_position")  # [*B, m, 2]
        dist = landmarks.norm(dim=-1, keepdim=True).clamp(min=1e-9)
        shortened = tensordict.clone(False)
        shortened.set("landmark_position", landmarks * (dist - self.short).clamp(min=0) / dist)
        return super().targets(shortened)


def paper_config() -> Config:
    """``experiment=paper_mpe``: Table II swarm and weights, the MPE actuation."""
    register_configs()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
        return OmegaConf.to_object(compose("config", overrides=["experiment=paper_mpe"]))


def short_chain_rows(cfg: Config) -> list[str]:
    rows = [
        "| chain end short of the landmark | spacing | score | coverage | connected | UAVs away |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    for spacing in (0.9, 0.98):
        for short in (0.0, 0.25, 0.5, 1.0, 2.0, 3.0, 4.0):

            def policy(env, spacing=spacing, short=short):
                return ShortRelay(env, spacing=spacing, short=short)

            m, _ = scored_metrics(
                policy, cfg, episodes=EPISODES, seed=SEED, device=torch.device("cpu"), sampled=False
            )
            rows.append(
                f"| {short:g} | {spacing:g} | {m['score']:.2f} | {m['coverage_final']:.2f} "
                f"| {m['connected_rate']:.2f} | {m['n_flying_mean']:.1f} |"
            )
    return rows


@torch.no_grad()
def missed_landmarks(run_dir: str) -> str:
    """Greedy episodes of a checkpoint: the visited share, and for the landmarks never
    visited the quantiles of the nearest UAV's closest approach over the episode."""
    policy, cfg = load_policy(load_checkpoint(run_dir, map_location="cpu"), torch.device("cpu"))
    torch.manual_seed(SEED)
    env = make_env(cfg.env, cfg.algo, cfg.model, num_envs=EPISODES, device="cpu", seed=SEED)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        data = env.rollout(cfg.env.max_steps, policy, tensordict=env.reset(), auto_reset=False)
    nxt = data["next"]
    closest = closest_approach(nxt, nxt["done"].squeeze(-1))  # [B, m]: one episode per env
    visited = nxt["landmark_visited"][:, -1]  # [B, m]
    from_bs = nxt["landmark_position"][:, 0].norm(dim=-1)  # [B, m]
    missed = closest[~visited]
    q = [float(x) for x in missed.quantile(torch.tensor([0.1, 0.5, 0.9]))]
    return (
        f"| {run_dir} | {visited.float().mean():.2f} | {q[0]:.1f} / {q[1]:.1f} / {q[2]:.1f} "
        f"| {from_bs[visited].median():.1f} | {from_bs[~visited].median():.1f} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--checkpoint", nargs="*", default=[], help="run directories")
    args = parser.parse_args()
    torch.set_num_threads(1)
    print("\n".join(short_chain_rows(paper_config())))
    if args.checkpoint:
        print()
        print("| checkpoint | landmarks visited | closest approach to a missed landmark, "
              "10/50/90% | median distance from the BS: visited | missed |")  # fmt: skip
        print("|---|---:|---:|---:|---:|")
        for run_dir in args.checkpoint:
            print(missed_landmarks(run_dir))


if __name__ == "__main__":
    main()
