"""Pure tensor functions of the swarm's motion and observation (no TorchRL, no state).

``UavSwarmEnv`` is these functions plus ``rewards.reward_terms`` wrapped in TorchRL's
``EnvBase``; the env benchmark runs them bare as its raw-tensor reference.
"""

from __future__ import annotations

import torch

from uav_marl.envs.graph import nearest_distance, pairwise_distance

# MPE order: 0 none, 1 +x, 2 -x, 3 +y, 4 -y.
ACTION_DIRECTIONS = ((0.0, 0.0), (1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0))
N_ACTIONS = len(ACTION_DIRECTIONS)
# In the air (env.dims=3): the same five in the horizontal plane, then 5 up (+z), 6 down (-z).
ACTION_DIRECTIONS_3D = (
    *((x, y, 0.0) for x, y in ACTION_DIRECTIONS),
    (0.0, 0.0, 1.0),
    (0.0, 0.0, -1.0),
)
DIMS = (2, 3)  # the plane (the paper's) and the air


def action_directions(dims: int) -> tuple[tuple[float, ...], ...]:
    """The unit thrust of every action index in ``dims`` dimensions (2: 5 actions, 3: 7)."""
    if dims not in DIMS:
        raise ValueError(f"dims must be one of {DIMS} (the plane or the air), got {dims!r}")
    return ACTION_DIRECTIONS if dims == 2 else ACTION_DIRECTIONS_3D


def bound_altitude(
    pos: torch.Tensor, vel: torch.Tensor, z_min: float, z_max: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """Keep altitude (the last coordinate) in ``[z_min, z_max]``: a UAV that would leave the
    band stops at its bound (position clamped; a vertical speed that carries it out, zeroed).

    Args:
        pos, vel: ``[*B, n, 3]``.

    Returns:
        ``(pos, vel)``, ``[*B, n, 3]`` each.
    """
    z, vz = pos[..., 2], vel[..., 2]
    outward = ((z >= z_max) & (vz > 0)) | ((z <= z_min) & (vz < 0))  # at a bound, leaving
    pos = torch.cat([pos[..., :2], z.clamp(z_min, z_max).unsqueeze(-1)], dim=-1)
    vel = torch.cat([vel[..., :2], torch.where(outward, 0.0, vz).unsqueeze(-1)], dim=-1)
    return pos, vel


def on_ground(points: torch.Tensor, dims: int) -> torch.Tensor:
    """Ground points ``[*B, k, 2]`` (the BS, the landmarks) in ``dims`` coordinates: the same
    tensor in the plane (or when it has ``dims`` already), altitude 0 appended in the air
    (``[*B, k, 3]``)."""
    if points.shape[-1] == dims:
        return points
    return torch.nn.functional.pad(points, (0, dims - points.shape[-1]))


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
        pos, vel, direction: ``[*B, n, D]`` (D = 2 in the plane, 3 in the air).

    Returns:
        ``(pos, vel)`` after the step, ``[*B, n, D]`` each.
    """
    vel = vel * velocity_decay + direction * (accel * dt)
    return pos + vel * dt, vel


def within_reach(landmark_pos: torch.Tensor, uav_pos: torch.Tensor, radius: float) -> torch.Tensor:
    """Landmarks ``[*B, m, D]`` within ``radius`` of some UAV ``[*B, n, D]`` -> ``[*B, m]`` bool."""
    return nearest_distance(landmark_pos, uav_pos) <= radius


def ground_distances(
    landmark_pos: torch.Tensor, uav_pos: torch.Tensor, link
) -> tuple[torch.Tensor, torch.Tensor]:
    """The landmark-UAV distances ``[*B, m, n]`` of landmarks ``[*B, m, D]`` (on the ground)
    and UAVs ``[*B, n, D]``: ``(slant, counted)``, the distances themselves and what the link
    model counts them as (:meth:`~uav_marl.envs.links.LinkModel.ground_distance`: the same
    tensor under ``unit_disc`` and ``sinr``, the free-space equivalent of the air-to-ground
    path loss under ``a2g``)."""
    slant = pairwise_distance(landmark_pos, uav_pos)
    if not link.ground_aware:
        return slant, slant
    if uav_pos.shape[-1] == 3:
        height = uav_pos[..., 2].unsqueeze(-2) - landmark_pos[..., 2].unsqueeze(-1)
    else:
        height = torch.zeros_like(slant)
    return slant, link.ground_distance(slant, height)


def visited_by(
    landmark_pos: torch.Tensor, uav_pos: torch.Tensor, link, visit_radius: float
) -> torch.Tensor:
    """Landmarks ``[*B, m, D]`` (on the ground) that some UAV ``[*B, n, D]`` visits under the
    link model ``link`` -> ``[*B, m]`` bool: a counted ground distance
    (:func:`ground_distances`) at most the link's
    :meth:`~uav_marl.envs.links.LinkModel.visit_reach` of ``visit_radius`` (the radius itself
    under ``unit_disc`` and ``sinr``)."""
    if not link.ground_aware:
        return within_reach(landmark_pos, uav_pos, visit_radius)
    counted = ground_distances(landmark_pos, uav_pos, link)[1]
    return counted.amin(-1) <= link.visit_reach(visit_radius)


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
        pos, vel: ``[B, n, D]``; landmark_pos: ``[B, m, D]`` (on the ground: altitude 0 in
            the air); visited: ``[B, m]`` bool.
        others: :func:`others_index` of ``n``.
        agent_ids: ``[n, n]`` identity to append as one-hot ids, or None.
        scale: ``(position_scale, velocity_scale)``: every position feature (own, relative
            landmark and relative UAV positions) is divided by the first, every velocity
            feature by the second; None leaves them in world units.

    Returns:
        ``[B, n, 2D + (D + 1)m + 2D(n - 1) (+ n)]`` (D = 2: ``4 + 3m + 4(n - 1) (+ n)``).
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
