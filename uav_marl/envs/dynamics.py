"""Pure tensor functions of the swarm's motion and observation (no TorchRL, no state).

``UavSwarmEnv`` is these functions plus ``rewards.reward_terms`` wrapped in TorchRL's
``EnvBase``; the env benchmark runs them bare as its raw-tensor reference.
"""

from __future__ import annotations

import torch

from uav_marl.envs.graph import nearest_distance

# MPE order: 0 none, 1 +x, 2 -x, 3 +y, 4 -y.
ACTION_DIRECTIONS = ((0.0, 0.0), (1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0))
N_ACTIONS = len(ACTION_DIRECTIONS)


def integrate(
    pos: torch.Tensor,
    vel: torch.Tensor,
    direction: torch.Tensor,
    *,
    accel: float,
    velocity_decay: float,
    dt: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """One step of ``v <- v * velocity_decay + accel * direction * dt``, ``p <- p + v * dt``.

    Args:
        pos, vel, direction: ``[*B, n, 2]``.

    Returns:
        ``(pos, vel)`` after the step, ``[*B, n, 2]`` each.
    """
    vel = vel * velocity_decay + direction * (accel * dt)
    return pos + vel * dt, vel


def within_reach(landmark_pos: torch.Tensor, uav_pos: torch.Tensor, radius: float) -> torch.Tensor:
    """Landmarks ``[*B, m, 2]`` within ``radius`` of some UAV ``[*B, n, 2]`` -> ``[*B, m]`` bool."""
    return nearest_distance(landmark_pos, uav_pos) <= radius


def others_index(n: int, device: torch.device | str | None = None) -> torch.Tensor:
    """Flat indices into an ``[n, n]`` grid of the pairs ``(i, j != i)``, row-major: row ``i``
    lists the other UAVs of ``i`` in index order. Shape ``[n * (n - 1)]``."""
    grid = torch.arange(n * n, device=device).view(n, n)
    return grid[~torch.eye(n, dtype=torch.bool, device=device)]


def observation(
    pos: torch.Tensor,
    vel: torch.Tensor,
    landmark_pos: torch.Tensor,
    visited: torch.Tensor,
    others: torch.Tensor,
    agent_ids: torch.Tensor | None,
    scale: tuple[float, float] | None = None,
) -> torch.Tensor:
    """Per-UAV observation (layout documented on ``UavSwarmEnv``).

    Args:
        pos, vel: ``[B, n, 2]``; landmark_pos: ``[B, m, 2]``; visited: ``[B, m]`` bool.
        others: :func:`others_index` of ``n``.
        agent_ids: ``[n, n]`` identity to append as one-hot ids, or None.
        scale: ``(position_scale, velocity_scale)``: every position feature (own, relative
            landmark and relative UAV positions) is divided by the first, every velocity
            feature by the second; None leaves them in world units.

    Returns:
        ``[B, n, 4 + 3m + 4(n - 1) (+ n)]``.
    """
    b, n, _ = pos.shape
    if scale is not None:
        pos, landmark_pos, vel = pos / scale[0], landmark_pos / scale[0], vel / scale[1]
    rel_landmarks = landmark_pos.unsqueeze(-3) - pos.unsqueeze(-2)  # [B, n, m, 2]
    flags = visited.to(pos.dtype).unsqueeze(-2).expand(b, n, visited.shape[-1])
    parts = [vel, pos, rel_landmarks.flatten(-2), flags]
    if n > 1:
        rel_pos = (pos.unsqueeze(-3) - pos.unsqueeze(-2)).flatten(-3, -2)[:, others]
        rel_vel = (vel.unsqueeze(-3) - vel.unsqueeze(-2)).flatten(-3, -2)[:, others]
        parts += [rel_pos.reshape(b, n, -1), rel_vel.reshape(b, n, -1)]
    if agent_ids is not None:
        parts.append(agent_ids.expand(b, n, n))
    return torch.cat(parts, dim=-1)
