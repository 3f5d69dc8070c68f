"""One env step's maths on plain tensors: kinematics, visited flags, rewards, observation.

``UavSwarmEnv._step`` is :func:`transition` plus TorchRL bookkeeping (the action check, the
step counter, the output TensorDict); the env benchmark runs it bare as its raw-tensor
reference.
"""

from __future__ import annotations

import torch

from uav_marl.envs.dynamics import (
    bound_altitude,
    ground_distances,
    integrate,
    observation,
    on_ground,
)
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
    altitude_bounds: tuple[float, float] | None = None,
    capacity_rate: float | None = None,
    visit: bool = False,
    delivery_rate: float | None = None,
    observe: bool = True,
):
    """Apply one step of actions and score the new state.

    Args:
        pos, vel: ``[B, n, D]`` before the step (D = 2 in the plane, 3 in the air);
            direction: ``[B, n, D]`` unit action directions; landmarks: ``[B, m, 2]`` (on
            the ground); visited: ``[B, m]`` bool.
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
        altitude_bounds: ``(z_min, z_max)`` in the air
            (:func:`~uav_marl.envs.dynamics.bound_altitude`); None in the plane.
        observe: False skips the observation (returned as None): a rollout that needs only
            the rewards (the planner's) saves about a quarter of the step.

    Returns:
        ``(pos, vel, visited, terms, reward, obs)`` after the step: ``[B, n, D]``,
        ``[B, n, D]``, ``[B, m]``, the unweighted terms ``[B, n]`` each, the weighted
        reward ``[B, n]`` and the observation ``[B, n, obs_dim]`` (None without ``observe``).
    """
    pos, vel = integrate(pos, vel, direction, accel=accel, velocity_decay=velocity_decay, dt=dt)
    if altitude_bounds is not None:
        pos, vel = bound_altitude(pos, vel, *altitude_bounds)
    landmarks = on_ground(landmarks, pos.shape[-1])  # the same tensor in the plane
    # One landmark-UAV distance matrix serves the visited flags and R_l (which must see them).
    if link.ground_aware:  # visits count the air-to-ground loss, R_l the slant distance
        slant, counted = ground_distances(landmarks, pos, link)
        nearest = slant.amin(-1)
        reached = counted.amin(-1) <= link.visit_reach(visit_radius)
    else:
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
