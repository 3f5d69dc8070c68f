"""One env step's maths on plain tensors: kinematics, visited flags, rewards, observation.

``UavSwarmEnv._step`` is :func:`transition` plus TorchRL bookkeeping (the action check, the
step counter, the output TensorDict); the env benchmark runs it bare as its raw-tensor
reference.
"""

from __future__ import annotations

import torch

from uav_marl.envs.dynamics import integrate, observation
from uav_marl.envs.graph import nearest_distance
from uav_marl.envs.links import LinkModel
from uav_marl.envs.rewards import reward_term_tensors


def transition(
    pos: torch.Tensor,
    vel: torch.Tensor,
    direction: torch.Tensor,
    landmarks: torch.Tensor,
    visited: torch.Tensor,
    others: torch.Tensor,
    agent_ids: torch.Tensor | None,
    *,
    accel: float,
    velocity_decay: float,
    dt: float,
    visit_radius: float,
    link: LinkModel,
    bs_radius: float,
    weights: tuple[float, ...],
    obs_scale: tuple[float, float] | None = None,
    capacity_rate: float | None = None,
    visit: bool = False,
    delivery_rate: float | None = None,
    observe: bool = True,
):
    """Apply one step of actions and score the new state.

    Args:
        pos, vel: ``[B, n, 2]`` before the step; direction: ``[B, n, 2]`` unit action
            directions; landmarks: ``[B, m, 2]``; visited: ``[B, m]`` bool.
        others, agent_ids: as :func:`~uav_marl.envs.dynamics.observation` takes them.
        accel, velocity_decay, dt: kinematics (:func:`~uav_marl.envs.dynamics.integrate`).
        visit_radius: a landmark within this distance of a UAV becomes visited.
        link, bs_radius, capacity_rate, delivery_rate: as
            :func:`~uav_marl.envs.rewards.reward_terms` takes them (the link model,
            :mod:`uav_marl.envs.links`).
        visit: also R_v, the landmarks this step visits first.
        weights: ``(w_l, w_u, w_c, w_b)``, in ``REWARD_TERMS`` order, then the weights of the
            optional terms asked for (``w_capacity``, ``w_visit``, ``w_delivery``).
        obs_scale: the observation's ``scale`` (:func:`~uav_marl.envs.dynamics.observation`).
        observe: False skips the observation (returned as None): a rollout that needs only
            the rewards (the planner's) saves about a quarter of the step.

    Returns:
        ``(pos, vel, visited, terms, reward, obs)`` after the step: ``[B, n, 2]``,
        ``[B, n, 2]``, ``[B, m]``, the unweighted terms ``[B, n]`` each, the weighted
        reward ``[B, n]`` and the observation ``[B, n, obs_dim]`` (None without ``observe``).
    """
    pos, vel = integrate(pos, vel, direction, accel=accel, velocity_decay=velocity_decay, dt=dt)
    # One landmark-UAV distance matrix serves the visited flags and R_l (which must see them).
    nearest = nearest_distance(landmarks, pos)  # [B, m]
    reached = nearest <= visit_radius
    newly = reached & ~visited if visit else None
    visited = visited | reached
    terms = reward_term_tensors(
        pos,
        landmarks,
        visited,
        link=link,
        bs_radius=bs_radius,
        nearest=nearest,
        capacity_rate=capacity_rate,
        newly_visited=newly,
        delivery_rate=delivery_rate,
    )
    reward = sum(w * term for w, term in zip(weights, terms, strict=True))
    obs = (
        observation(pos, vel, landmarks, visited, others, agent_ids, obs_scale) if observe else None
    )
    return pos, vel, visited, terms, reward, obs
