"""Evaluate a checkpoint: deterministic episodes on fixed seeds -> metrics JSON and figures.

``uav-marl-eval checkpoint=<run_dir or checkpoint.pt> episodes=16 seed=12345`` (Hydra app;
``overrides`` changes env keys, e.g. ``+overrides.l_wave=4``). ``run_episodes`` is also what
``train`` calls at the end of every run.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import hydra
import torch
from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDictBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from uav_marl.builders import EPISODE_REWARD_KEY, make_env, make_policy, resolve_device
from uav_marl.checkpoint import load_checkpoint
from uav_marl.config import CONF_DIR, Config, EvalConfig, register_configs
from uav_marl.envs import REWARD_TERMS
from uav_marl.modules import MATActor


@torch.no_grad()
def run_episodes(
    actor: MATActor, cfg: Config, *, episodes: int, seed: int, device: torch.device
) -> tuple[dict[str, float | list[float]], dict]:
    """Run ``episodes`` deterministic (argmax) episodes in one batched env seeded with ``seed``.

    Returns:
        ``(metrics, episode)``: metrics averaged over episodes, and the trajectory of the
        first episode for the figures (``position [T+1, n, 2]``, ``landmark_position``,
        ``landmark_visited [T+1, m]``, ``l_wave``, ``limit``).
    """
    torch.manual_seed(seed)
    env = make_env(cfg.env, cfg.model, num_envs=episodes, device=device, seed=seed)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        reset = env.reset()
        data = env.rollout(cfg.env.max_steps, actor, tensordict=reset, auto_reset=False)
    metrics = episode_metrics(data)
    first = data[0]
    episode = {
        "position": torch.cat(
            [reset["agents", "position"][0:1], first["next", "agents", "position"]]
        )
        .cpu()
        .numpy(),
        "landmark_position": reset["landmark_position"][0].cpu().numpy(),
        "landmark_visited": torch.cat(
            [reset["landmark_visited"][0:1], first["next", "landmark_visited"]]
        )
        .cpu()
        .numpy(),
        "l_wave": cfg.env.l_wave,
        "limit": cfg.env.limit,
    }
    return metrics, episode


def episode_metrics(data: TensorDictBase) -> dict[str, float | list[float]]:
    """Scalar metrics of a rollout ``[B, T]``.

    ``episode_reward_mean``: return of finished episodes averaged over episodes and UAVs (the
    paper's Fig. 4); ``episode_reward_per_uav`` (Fig. 5); ``term_per_step/<k>``: mean
    unweighted reward term per UAV and step; ``connected_rate``, ``n_flying_mean``: per-step
    means; ``coverage_final``: landmarks visited at the end of finished episodes.
    """
    nxt = data.get("next")
    done = nxt.get("done").squeeze(-1)
    metrics: dict[str, float | list[float]] = {}
    if bool(done.any()):
        ep_reward = nxt.get(EPISODE_REWARD_KEY)[done]  # [episodes, n, 1]
        metrics["episode_reward_mean"] = float(ep_reward.mean())
        metrics["episode_reward_per_uav"] = ep_reward.mean(0).squeeze(-1).tolist()
        metrics["coverage_final"] = float(nxt.get("coverage")[done].mean())
        metrics["episodes"] = int(done.sum())
    for k in REWARD_TERMS:
        metrics[f"term_per_step/{k}"] = float(nxt.get(("agents", "reward_terms", k)).mean())
    metrics["reward_per_step"] = float(nxt.get(("agents", "reward")).mean())
    metrics["connected_rate"] = float(nxt.get("connected").float().mean())
    metrics["n_flying_mean"] = float(nxt.get("n_flying").float().mean())
    return metrics


def load_policy(checkpoint: dict, device: torch.device) -> tuple[MATActor, Config]:
    """Rebuild the actor (with its value normaliser) and the training config of a checkpoint."""
    cfg: Config = OmegaConf.to_object(
        OmegaConf.merge(OmegaConf.structured(Config), checkpoint["config"])
    )
    actor, critic = make_policy(
        cfg.model,
        obs_dim=checkpoint["obs_dim"],
        n_agents=cfg.env.n_uavs,
        value_norm=checkpoint["value_norm"] is not None,
        device=device,
    )
    actor.transformer.load_state_dict(checkpoint["transformer"])
    if critic.value_norm is not None:
        critic.value_norm.load_state_dict(checkpoint["value_norm"])
    actor.eval()
    return actor, cfg


def write_evaluation(
    actor,
    cfg: Config,
    out_dir: Path,
    *,
    episodes: int,
    seed: int,
    device: torch.device,
    figures: bool,
    gif: bool,
) -> dict:
    """Run the episodes and write ``eval_metrics.json`` and the Fig. 6 snapshots / GIF."""
    from uav_marl import plotting

    metrics, episode = run_episodes(actor, cfg, episodes=episodes, seed=seed, device=device)
    metrics = {"episodes": episodes, "seed": seed, **metrics}
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "eval_metrics.json").write_text(json.dumps(metrics, indent=2))
    if figures:
        plotting.plot_snapshots(episode, out_dir / "fig6_snapshots.png")
        if gif:
            plotting.animate_episode(episode, out_dir / "episode.gif")
    return metrics


register_configs()


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="eval")
def main(dict_cfg: DictConfig) -> dict:
    from hydra.core.hydra_config import HydraConfig

    eval_cfg: EvalConfig = OmegaConf.to_object(dict_cfg)
    if eval_cfg.episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {eval_cfg.episodes}")
    device = resolve_device(eval_cfg.device, name="device")
    checkpoint = load_checkpoint(eval_cfg.checkpoint, map_location=device)
    actor, cfg = load_policy(checkpoint, device)
    for key, value in eval_cfg.overrides.items():
        if key not in asdict(cfg.env):
            raise ValueError(
                f"overrides.{key}: not an env key; choose from {sorted(asdict(cfg.env))}"
            )
        setattr(cfg.env, key, value)
    out_dir = Path(HydraConfig.get().runtime.output_dir)
    metrics = write_evaluation(
        actor,
        cfg,
        out_dir,
        episodes=eval_cfg.episodes,
        seed=eval_cfg.seed,
        device=device,
        figures=eval_cfg.figures,
        gif=eval_cfg.gif,
    )
    print(json.dumps({k: v for k, v in metrics.items() if not isinstance(v, list)}, indent=2))
    print(f"wrote {out_dir}")
    return metrics


__all__ = ["episode_metrics", "load_policy", "run_episodes", "write_evaluation", "main"]


if __name__ == "__main__":
    main()
