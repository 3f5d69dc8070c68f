"""The paper's four per-UAV reward terms (Section II-A), as pure batched tensor functions.

Conventions (``DESIGN.md``): the BS sits at ``bs_pos`` (origin by default); a UAV is *at the
BS* when its distance to it is ``<= bs_radius``; which nodes are linked is the link model's
to say (:mod:`uav_marl.envs.links`; the paper's unit disc links nodes closer than
``l_wave``). Every function is batched over leading dimensions ``*B``. One function per term,
each from the graph quantities the env step computes once (distances, adjacency, at-BS
flags); :func:`reward_terms` computes them from positions.

Beyond the paper, optional terms (``OPTIONAL_TERMS``, in this order after the paper's four),
each computed only when asked for, so the paper's reward costs what it did:

- :func:`capacity_reward` (``capacity``, with ``capacity_rate``): the shortfall of each
  landmark's rate to the BS;
- :func:`visit_reward` (``visit``, with ``newly_visited``): the landmarks visited for the first
  time this step, so that each landmark pays once per episode (a one-time bonus per newly
  covered target: Theile et al. 2020);
- :func:`delivery_reward` (``delivery``, with ``delivery_rate``): the landmarks whose data is
  heard at the BS this step (data collected per step: Bayerlein et al. 2021), or under a rate
  the share of it each sends.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict

from uav_marl.envs.dynamics import ground_distances, on_ground
from uav_marl.envs.graph import (
    nearest_distance,
    node_positions,
    pairwise_distance,
    transitive_closure,
)
from uav_marl.envs.links import LinkModel, UnitDisc
from uav_marl.envs.network import routes

REWARD_TERMS = ("landmark", "separation", "connectivity", "base")
CAPACITY_TERM = "capacity"  # w_capacity
VISIT_TERM = "visit"  # w_visit
DELIVERY_TERM = "delivery"  # w_delivery
OPTIONAL_TERMS = (CAPACITY_TERM, VISIT_TERM, DELIVERY_TERM)


def landmark_reward(nearest: torch.Tensor, visited: torch.Tensor) -> torch.Tensor:
    """R_l: minus the distance from each unvisited landmark to its nearest UAV, summed.

    Args:
        nearest: ``[*B, m]`` distance from each landmark to its nearest UAV
            (:func:`~uav_marl.envs.graph.nearest_distance`); visited: ``[*B, m]`` bool.

    Returns:
        ``[*B]`` (shared by all UAVs).
    """
    return -(nearest * (~visited).to(nearest.dtype)).sum(dim=-1)


def separation_reward(uav_dist: torch.Tensor, at_bs: torch.Tensor, l_wave: float) -> torch.Tensor:
    """R_u: keep about ``l_wave`` from the nearest other UAV.

    0 for a UAV at the BS. Otherwise, with ``d`` the distance to its nearest other UAV:
    ``min(0, l_wave - d)`` if that neighbour is at the BS, else ``-|l_wave - d|``.
    A lone UAV (n = 1) has no neighbour and gets 0.

    Args:
        uav_dist: ``[*B, n, n]`` UAV-UAV distances; at_bs: ``[*B, n]`` bool.
        l_wave: the preferred spacing: the link model's range (``l_wave`` under the unit
            disc and under ``sinr``'s derived threshold).

    Returns:
        ``[*B, n]``.
    """
    n = uav_dist.shape[-1]
    if n == 1:
        return torch.zeros_like(uav_dist[..., 0])
    eye = torch.eye(n, dtype=torch.bool, device=uav_dist.device)
    d, neighbour = uav_dist.masked_fill(eye, float("inf")).min(dim=-1)  # [*B, n]
    neighbour_at_bs = torch.gather(at_bs, -1, neighbour)
    gap = l_wave - d
    r = torch.where(neighbour_at_bs, gap.clamp(max=0.0), -gap.abs())
    return torch.where(at_bs, torch.zeros_like(r), r)


def connectivity_reward(adj: torch.Tensor) -> torch.Tensor:
    """R_c = -N_zero / (n (n + 1)), N_zero the number of zero entries of ``A^n``.

    0 when every UAV reaches the BS over a multi-hop path; ``-2 / (n + 1)`` when exactly one
    UAV is cut off. Exact for any n (boolean reachability, no integer powers).

    Args:
        adj: ``[*B, n + 1, n + 1]`` bool adjacency (true diagonal).

    Returns:
        ``[*B]`` (shared by all UAVs).
    """
    n = adj.shape[-1] - 1
    n_zero = (~transitive_closure(adj)).sum(dim=(-2, -1))  # A^n is the closure of n+1 nodes
    return -n_zero.to(torch.float32) / (n * (n + 1))


def capacity_reward(landmark_capacity: torch.Tensor, rate: float) -> torch.Tensor:
    """R_cap: minus the mean shortfall of each landmark's rate to the BS from ``rate``.

    ``-mean_l (1 - min(C_l, rate) / rate)``, in ``[-1, 0]``: 0 when every landmark can send
    ``rate`` bit/s to the BS, -1 when none can send anything.

    Args:
        landmark_capacity: ``[*B, m]`` bit/s (:func:`~uav_marl.envs.network.routes`).
        rate: the required rate, bit/s (> 0).

    Returns:
        ``[*B]`` (shared by all UAVs).
    """
    return -(1.0 - landmark_capacity.clamp(max=rate) / rate).mean(dim=-1)


def visit_reward(newly_visited: torch.Tensor) -> torch.Tensor:
    """R_v: the number of landmarks visited for the first time this step.

    A landmark stays visited for the rest of the episode, so over an episode R_v sums to the
    landmarks visited (each paid once, at its first visit; one visited at the reset itself,
    within ``visit_radius`` of a UAV at the BS, is never paid).

    Args:
        newly_visited: ``[*B, m]`` bool, visited now and not before this step.

    Returns:
        ``[*B]`` (shared by all UAVs).
    """
    return newly_visited.sum(dim=-1).to(torch.float32)


def delivery_reward(landmark_capacity: torch.Tensor, rate: float) -> torch.Tensor:
    """R_d: the landmarks whose data reaches the BS this step.

    A landmark is served by its nearest UAV; it is heard when that UAV is within the link
    range of it and has a route to the BS (``landmark_capacity > 0``,
    :func:`~uav_marl.envs.network.routes`). ``rate = 0``: each heard landmark counts 1;
    ``rate > 0``: each counts ``min(C_l, rate) / rate``, the share of ``rate`` it sends
    (under ``sinr`` the rate falls with interference; under the unit disc every link carries
    at least the full range's rate, 49 Mbit/s by default).

    Args:
        landmark_capacity: ``[*B, m]`` bit/s (:func:`~uav_marl.envs.network.routes`).
        rate: 0, or the rate asked of each landmark, bit/s.

    Returns:
        ``[*B]`` in ``[0, m]`` (shared by all UAVs).
    """
    if rate == 0:
        return (landmark_capacity > 0).sum(dim=-1).to(torch.float32)
    return (landmark_capacity.clamp(max=rate) / rate).sum(dim=-1)


def base_reward(at_bs: torch.Tensor) -> torch.Tensor:
    """R_b: -1 for a flying UAV, 0 at the BS.

    Args:
        at_bs: ``[*B, n]`` bool.

    Returns:
        ``[*B, n]``.
    """
    return -(~at_bs).to(torch.float32)


def reward_term_tensors(
    uav_pos: torch.Tensor,
    landmark_pos: torch.Tensor,
    visited: torch.Tensor,
    *,
    link: LinkModel,
    bs_radius: float,
    bs_pos: torch.Tensor | None = None,
    nearest: torch.Tensor | None = None,
    capacity_rate: float | None = None,
    newly_visited: torch.Tensor | None = None,
    delivery_rate: float | None = None,
) -> tuple[torch.Tensor, ...]:
    """:func:`reward_terms` as a tuple of tensors in ``REWARD_TERMS`` order, then those of
    ``OPTIONAL_TERMS`` asked for (R_cap with ``capacity_rate``, R_v with ``newly_visited``,
    R_d with ``delivery_rate``), each ``[*B, n]`` (plain tensors, so that ``torch.compile``
    can fuse the whole step).

    ``nearest`` optionally gives the ``[*B, m]`` distance from each landmark to its nearest
    UAV, when the caller has it already (the env step does, to update ``visited``).
    """
    batch, n = uav_pos.shape[:-2], uav_pos.shape[-2]
    landmark_pos = on_ground(landmark_pos, uav_pos.shape[-1])  # the same tensor in the plane
    if bs_pos is not None:
        bs_pos = on_ground(bs_pos.unsqueeze(-2), uav_pos.shape[-1]).squeeze(-2)
    nodes = node_positions(uav_pos, bs_pos)  # the BS is node 0
    node_dist = pairwise_distance(nodes, nodes)
    at_bs = node_dist[..., 0, 1:] <= bs_radius
    shared_shape = (*batch, n)
    landmark_uav = None
    routed = capacity_rate is not None or delivery_rate is not None
    if routed:  # [*B, m, n]: the slant distances (R_l) and what the link counts (access)
        slant, landmark_uav = ground_distances(landmark_pos, uav_pos, link)
        nearest = slant.amin(dim=-1)
    elif nearest is None:
        nearest = nearest_distance(landmark_pos, uav_pos)
    landmark = landmark_reward(nearest, visited)
    adj = link.adjacency(node_dist, nodes)
    terms = (
        landmark.unsqueeze(-1).expand(shared_shape),
        separation_reward(node_dist[..., 1:, 1:], at_bs, link.range),
        connectivity_reward(adj).unsqueeze(-1).expand(shared_shape),
        base_reward(at_bs),
    )
    if not routed and newly_visited is None:
        return terms
    capacity = (
        routes(node_dist, landmark_uav, link, adj, nodes)["landmark_capacity"] if routed else None
    )
    extra = []
    if capacity_rate is not None:
        extra.append(capacity_reward(capacity, capacity_rate))
    if newly_visited is not None:
        extra.append(visit_reward(newly_visited))
    if delivery_rate is not None:
        extra.append(delivery_reward(capacity, delivery_rate))
    return (*terms, *(term.unsqueeze(-1).expand(shared_shape) for term in extra))


def term_names(
    capacity: bool = False, visit: bool = False, delivery: bool = False
) -> tuple[str, ...]:
    """The names of :func:`reward_term_tensors`' terms, in its order, for the optional terms
    asked for."""
    asked = (capacity, visit, delivery)
    return (*REWARD_TERMS, *(t for t, on in zip(OPTIONAL_TERMS, asked, strict=True) if on))


def reward_terms(
    uav_pos: torch.Tensor,
    landmark_pos: torch.Tensor,
    visited: torch.Tensor,
    *,
    l_wave: float | None = None,
    bs_radius: float,
    bs_pos: torch.Tensor | None = None,
    link: LinkModel | None = None,
    capacity_rate: float | None = None,
    newly_visited: torch.Tensor | None = None,
    delivery_rate: float | None = None,
) -> TensorDict:
    """The unweighted reward terms of every UAV.

    Args:
        uav_pos: ``[*B, n, 2]`` UAV positions.
        landmark_pos: ``[*B, m, 2]`` landmark positions.
        visited: ``[*B, m]`` bool, landmarks already visited this episode.
        l_wave: radio range L_wave of the paper's unit disc (when no ``link`` is given).
        bs_radius: a UAV within this distance of the BS is at the BS.
        bs_pos: ``[*B, 2]`` BS position, or None for the origin.
        link: the link model (:mod:`uav_marl.envs.links`); None: ``UnitDisc(l_wave)``.
        capacity_rate: also R_cap (``"capacity"``) for this required rate, bit/s.
        newly_visited: ``[*B, m]`` bool, the landmarks first visited this step: also R_v
            (``"visit"``).
        delivery_rate: also R_d (``"delivery"``) for this rate, bit/s (0: heard at all).

    Returns:
        TensorDict of batch size ``[*B, n]`` with ``landmark``, ``separation``,
        ``connectivity`` and ``base`` (then ``capacity``, ``visit``, ``delivery`` when asked
        for), each ``[*B, n]`` (shared terms broadcast to every UAV).
    """
    if link is None:
        if l_wave is None:
            raise ValueError("reward_terms needs l_wave (the unit disc's range) or a link model")
        link = UnitDisc(l_wave)
    terms = reward_term_tensors(
        uav_pos,
        landmark_pos,
        visited,
        link=link,
        bs_radius=bs_radius,
        bs_pos=bs_pos,
        capacity_rate=capacity_rate,
        newly_visited=newly_visited,
        delivery_rate=delivery_rate,
    )
    names = term_names(
        capacity_rate is not None, newly_visited is not None, delivery_rate is not None
    )
    return TensorDict(
        dict(zip(names, terms, strict=True)),
        batch_size=uav_pos.shape[:-1],
        device=uav_pos.device,
    )
