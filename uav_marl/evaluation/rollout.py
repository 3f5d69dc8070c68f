"""Batched evaluation episodes of a policy on fixed seeds: every policy evaluated with the same
seed meets the same landmarks."""

from __future__ import annotations

import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from uav_marl.algorithms import AlgorithmConfig
from uav_marl.builders import make_env
from uav_marl.config import Config
from uav_marl.metrics import episode_metrics
from uav_marl.planning.relay_bound import tree_spacing


@torch.no_grad()
def run_episodes(
    policy,
    cfg: Config,
    *,
    episodes: int,
    seed: int,
    device: torch.device,
    greedy: bool = True,
    landmark_range: float | None = None,
    all_positions: bool = False,
) -> tuple[dict[str, float | list[float]], dict]:
    """Run ``episodes`` episodes in one batched env seeded with ``seed`` (so every policy
    evaluated with the same seed meets the same landmarks).

    Args:
        policy: a TensorDict module (e.g. a trained policy), or a callable that builds one
            from the env (a scripted policy class such as ``RelayPolicy``).
        greedy: argmax decoding (TorchRL's ``DETERMINISTIC`` exploration) or, if False,
            actions sampled from the policy (seeded by ``seed`` too).
        landmark_range: draw the landmarks within this half-width (the env's
            ``landmark_range``, in ``(0, limit]``: a curriculum's stage) instead of ``limit``;
            observations keep their scale.

    Returns:
        ``(metrics, episode)``: :func:`~uav_marl.metrics.episode_metrics` over the episodes plus
        ``per_episode/<team_return|coverage_final|connected_rate>``, one figure per episode in
        env order (the first k of them are what ``episodes=k`` with the same seed gives under
        greedy decoding: the landmarks are drawn row by row), ``per_episode/landmark_position``
        (``[episodes, m, 2]``) and ``per_episode/landmark_visited`` (``[episodes, m]``, 1 once
        visited by the end) in the same order, and the trajectory of the first
        episode for the figures (``position [T+1, n, 2]``,
        ``landmark_position``, ``landmark_visited [T+1, m]``, ``l_wave``, ``limit``, ``link``:
        the link model's :meth:`~uav_marl.envs.links.LinkModel.config`).
    """
    torch.manual_seed(seed)
    algo = cfg.algo if isinstance(cfg.algo, AlgorithmConfig) else None  # None: a scripted policy
    env = make_env(cfg.env, algo, cfg.model, num_envs=episodes, device=device, seed=seed)
    if landmark_range is not None:
        env.base_env.landmark_range = landmark_range
    if not isinstance(policy, torch.nn.Module):
        policy = policy(env)
    mode = ExplorationType.DETERMINISTIC if greedy else ExplorationType.RANDOM
    with set_exploration_type(mode):
        reset = env.reset()
        data = env.rollout(cfg.env.max_steps, policy, tensordict=reset, auto_reset=False)
    swarm = env.base_env
    metrics = episode_metrics(data, swarm.link, tree_spacing(swarm))
    nxt = data["next"]  # [episodes, max_steps]: one episode per env, ending at the last step
    metrics["per_episode/team_return"] = nxt["agents", "reward"].sum((1, 2, 3)).tolist()
    metrics["per_episode/coverage_final"] = nxt["coverage"][:, -1].tolist()
    metrics["per_episode/connected_rate"] = nxt["connected"].float().mean(1).tolist()
    # Each landmark's place and whether it was visited by the end ([episodes, m, 2], [episodes,
    # m]): which landmarks a policy reaches (uav_marl.analysis.plotting.plot_reachability).
    metrics["per_episode/landmark_position"] = reset["landmark_position"].tolist()
    metrics["per_episode/landmark_visited"] = nxt["landmark_visited"][:, -1].int().tolist()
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
        "link": swarm.link.config(),
    }
    if swarm.dims == 3:  # the side view's altitude band
        episode["z_max"] = swarm.z_max
    if all_positions:
        steps = nxt["agents", "position"]  # [episodes, T, n, D]
        episode["positions"] = torch.cat([reset["agents", "position"].unsqueeze(1), steps], 1).cpu()
    return metrics, episode
