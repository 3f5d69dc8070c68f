"""How many UAVs the network needs: relays on a spanning tree over the BS and the landmarks.

The paper's condition 4 asks for as few UAVs flying as the network needs. Every landmark
still to be reached needs a UAV at it, linked to the BS through relays whose links are
shorter than ``L_wave`` (the unit disc's strict ``distance < L_wave``). The fewest relays is
the Steiner tree problem with minimum Steiner points and bounded edge length, NP-hard; the classic
construction (Lin & Xue 1999, "Steiner tree problem with minimum number of Steiner points
and bounded edge-length") takes the minimum spanning tree over the terminals (BS and
landmarks) and spaces ``ceil(|e| / R) - 1`` relays evenly on each edge ``e``, a
constant-factor approximation of the minimum. Here the links are strict, so an edge of
exactly ``k R`` needs ``k`` relays: ``floor(|e| / R)`` each. That count is an *upper bound*
on the fewest relays (a Steiner point may serve several edges): a policy can fly fewer UAVs
than it only by placing relays better than the tree does.

A visited landmark stays visited and R_l no longer asks for it (``uav_marl.envs.rewards``), so
the metric built on it (``excess_uavs`` in :mod:`uav_marl.metrics`) counts the open landmarks
only: a swarm that visited every landmark and flew home needs nothing more.

In the air (``env.dims=3``) a chain's links are not all ``L_wave`` long: under ``a2g`` the
BS hears its first UAV only at an elevation. Without interference (the air relay's tree,
issue 51) UAV-UAV links are free space at any altitude, so only an edge from the BS pays for
the elevation: its first relay flies high within the BS's reach, the next within a UAV-UAV
link of it down at the footprint's altitude, the rest ``L_wave`` apart (:class:`AirSpacing`,
the link model's own limits, not the relay's 0.9 spacing). Otherwise the relays are spaced at
the chain range of the one altitude the relay flies its chains at (:func:`tree_spacing`).

Batched over episodes: Prim's algorithm with one step per terminal (``m`` steps on
``[E, m + 1]`` tensors), no loop over episodes.
"""

from __future__ import annotations

from typing import NamedTuple

import torch


class AirSpacing(NamedTuple):
    """The bound's spacing in the air under ``a2g`` without interference (env units,
    horizontal): relays ``range`` apart (the UAV-UAV range), except on an edge from the BS of
    length ``D``: none below ``direct`` (the BS hears a UAV at the footprint's altitude), one
    (the high first hop) up to ``first`` (the BS's farthest reach plus a UAV-UAV link down to
    the footprint's altitude), ``floor((D - first) / range) + 2`` beyond."""

    range: float
    direct: float
    first: float


def spacing_range(spacing: float | AirSpacing) -> float:
    """The relays' spacing away from the BS (env units) of a :func:`tree_spacing`: a float
    itself, an :class:`AirSpacing`'s ``range``; 0 where no chain holds at any spacing."""
    return spacing.range if isinstance(spacing, AirSpacing) else spacing


def tree_spacing(swarm) -> float | AirSpacing:
    """The spacing (env units) the bound spaces relays at in ``swarm`` (a ``UavSwarmEnv``):
    its link model's :attr:`~uav_marl.envs.links.LinkModel.range` in the plane; in the air
    the :meth:`~uav_marl.envs.links.LinkModel.chain_range` of a straight chain of the swarm
    at the altitude the relay flies its chains at
    (:func:`~uav_marl.envs.heuristics.relay_altitudes`): the widest spacing a chain from the
    BS keeps its links at (the plane's range again under ``unit_disc``, at ``z_min = 0``;
    0 where no chain holds at any spacing); under ``a2g`` without interference the air
    relay's tree's limits (:class:`AirSpacing`)."""
    from uav_marl.envs.heuristics import first_hop, relay_altitudes, uses_altitude

    if swarm.dims == 2:
        return swarm.link.range
    if uses_altitude(swarm):
        hop = first_hop(swarm, spacing=1.0)  # the link's own limits
        return AirSpacing(range=swarm.link.range, direct=hop.direct, first=hop.reach + hop.gap)
    altitude = relay_altitudes(swarm).chain
    return swarm.link.chain_range(swarm.n_uavs, resolution=500, altitude=altitude)


def spanning_tree_relays(
    landmarks: torch.Tensor, l_wave: float | AirSpacing, open_: torch.Tensor | None = None
) -> torch.Tensor:
    """Relays ``[E]`` (int64) on the minimum spanning tree over the BS (the origin) and the
    landmarks ``[E, m, 2]`` (those of ``open_ [E, m]`` only, when given):
    ``sum over the tree's edges of floor(|e| / l_wave)``; with an :class:`AirSpacing`, its
    count on the edges from the BS."""
    spacing = spacing_range(l_wave)
    if spacing <= 0:
        raise ValueError(f"l_wave must be > 0, got {spacing}")
    edges, from_bs = tree_edge_lengths(landmarks, open_, with_bs_edges=True)  # [E, m]
    relays = torch.floor(edges / spacing).long()
    if isinstance(l_wave, AirSpacing):
        beyond = torch.floor((edges - l_wave.first) / spacing).long() + 2
        air = torch.where(edges < l_wave.direct, 0, torch.where(edges <= l_wave.first, 1, beyond))
        relays = torch.where(from_bs & (edges > 0), air, relays)
    return relays.sum(-1)


def tree_edge_lengths(
    landmarks: torch.Tensor, open_: torch.Tensor | None = None, with_bs_edges: bool = False
) -> torch.Tensor | tuple[torch.Tensor, torch.Tensor]:
    """The edge lengths ``[E, m]`` of the minimum spanning tree over the BS (node 0, the
    origin) and the landmarks ``[E, m, 2]`` (Prim's algorithm from the BS); with ``open_``
    ``[E, m]`` the tree spans the open landmarks only and the missing edges are 0. With
    ``with_bs_edges`` also ``[E, m]`` bool: which edges join the BS itself."""
    e, m, _ = landmarks.shape
    nodes = torch.cat([landmarks.new_zeros(e, 1, 2), landmarks], 1)  # [E, m + 1, 2]
    dist = torch.cdist(nodes, nodes)  # [E, m + 1, m + 1]
    in_tree = torch.zeros(e, m + 1, dtype=torch.bool, device=landmarks.device)
    in_tree[:, 0] = True
    if open_ is not None:
        in_tree[:, 1:] = ~open_  # never joined, never a way in
    reach = dist[:, 0].clone()  # [E, m + 1]: distance of each node to the tree
    via_bs = torch.ones_like(in_tree)  # [E, m + 1]: that distance is to the BS
    lengths, bs_edges = [], []
    for _ in range(m):
        candidate = reach.masked_fill(in_tree, torch.inf)
        length, node = candidate.min(-1)  # [E]
        lengths.append(torch.where(torch.isinf(length), 0.0, length))
        bs_edges.append(via_bs.gather(1, node[:, None])[:, 0])
        in_tree.scatter_(1, node[:, None], True)
        new = dist.gather(1, node.view(e, 1, 1).expand(-1, 1, m + 1))[:, 0]
        via_bs = via_bs & ~(new < reach)
        reach = torch.minimum(reach, new)
    lengths = torch.stack(lengths, -1)
    return (lengths, torch.stack(bs_edges, -1)) if with_bs_edges else lengths


def minimum_uavs(
    landmarks: torch.Tensor,
    l_wave: float | AirSpacing,
    visit_radius: float = 0.0,
    open_: torch.Tensor | None = None,
) -> torch.Tensor:
    """UAVs away from the BS ``[E]`` that the spanning-tree construction needs to reach the
    landmarks: one at each landmark farther than ``visit_radius`` from the BS (nearer ones
    are visited at reset, as the env does) plus :func:`spanning_tree_relays` (an upper bound
    on the fewest, see the module docstring); with ``open_ [E, m]``, for the open (unvisited)
    landmarks only."""
    far = landmarks.norm(dim=-1) > visit_radius  # [E, m]
    if open_ is not None:
        far = far & open_
    return far.long().sum(-1) + spanning_tree_relays(landmarks, l_wave, far)
