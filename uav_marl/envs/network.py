"""Routing metrics over the swarm's network, batched: hop counts, widest paths and what each
landmark can send to the BS.

For positions ``[*B, n, 2]`` and a link model (:mod:`uav_marl.envs.links`), per state:

- ``hops [*B, n]``: the shortest path from each UAV to the BS, in links (-1: cut off);
- ``bottleneck [*B, n]``: the capacity (bit/s) of the widest path from each UAV to the BS,
  the most it can send over any route (0: cut off);
- ``landmark_capacity [*B, m]``: what each landmark, a ground node served by the UAV nearest
  to it, can send to the BS: the smaller of the access link (landmark to that UAV, the radio
  budget without interference, 0 at or beyond the link range) and that UAV's bottleneck.
  Counting the access link keeps a UAV parked at the BS from "serving" a landmark 13 units
  away at full rate;
- ``landmark_route [*B, m]``: that nearest UAV's bottleneck alone (the route without the
  access link).

Pure tensor code (repeated squaring, :mod:`uav_marl.envs.graph`), no Python loop over
environments or nodes; large batches are cut into blocks of at most ``block`` elements of
the ``[*, N, N, N]`` squaring so that memory stays bounded.
"""

from __future__ import annotations

import torch

from uav_marl.envs.dynamics import ground_distances, on_ground
from uav_marl.envs.graph import hop_counts, node_positions, pairwise_distance, widest_path
from uav_marl.envs.links import LinkModel

NETWORK_KEYS = ("hops", "bottleneck", "landmark_capacity", "landmark_route")


def routes(
    node_dist: torch.Tensor,
    landmark_uav_dist: torch.Tensor,
    link: LinkModel,
    adj: torch.Tensor | None = None,
    nodes: torch.Tensor | None = None,
) -> dict[str, torch.Tensor]:
    """The routing metrics (module docstring) from the distances a step has computed.

    Args:
        node_dist: ``[*B, N, N]`` distances of ``[BS, u_1, ..., u_n]``.
        landmark_uav_dist: ``[*B, m, n]`` landmark-UAV distances as the link counts them
            (:func:`~uav_marl.envs.dynamics.ground_distances`' second).
        link: the env's link model; adj: its adjacency of ``node_dist``, if computed already;
            nodes: the nodes' positions ``[*B, N, D]`` (what a ground-aware link needs).

    Returns:
        ``{"hops": [*B, n] long, "bottleneck": [*B, n], "landmark_capacity": [*B, m],
        "landmark_route": [*B, m]}``.
    """
    adj = link.adjacency(node_dist, nodes) if adj is None else adj
    bottleneck = widest_path(link.quality(node_dist, adj, nodes).capacity)[..., 1:]
    access, nearest = landmark_uav_dist.min(dim=-1)  # [*B, m]: the serving UAV
    route = bottleneck.gather(-1, nearest)
    return {
        "hops": hop_counts(adj)[..., 1:],
        "bottleneck": bottleneck,
        "landmark_capacity": torch.minimum(link.capacity_at(access), route),
        "landmark_route": route,
    }


def _network_block(
    uav_pos: torch.Tensor, landmark_pos: torch.Tensor, link: LinkModel
) -> dict[str, torch.Tensor]:
    nodes = node_positions(uav_pos)
    landmarks = on_ground(landmark_pos, uav_pos.shape[-1])
    counted = ground_distances(landmarks, uav_pos, link)[1]
    return routes(pairwise_distance(nodes, nodes), counted, link, nodes=nodes)


def network_state(
    uav_pos: torch.Tensor,
    landmark_pos: torch.Tensor,
    link: LinkModel,
    *,
    block: int = 2**24,
) -> dict[str, torch.Tensor]:
    """The routing metrics of states (module docstring), the BS at the origin.

    Args:
        uav_pos: ``[*B, n, D]``; landmark_pos: ``[*B, m, 2]`` (on the ground); link: the
            env's link model.
        block: the most elements of one ``[rows, N, N, N]`` squaring (rows of the flattened
            batch are processed in blocks of that size).

    Returns:
        ``{"hops": [*B, n] long, "bottleneck": [*B, n], "landmark_capacity": [*B, m],
        "landmark_route": [*B, m]}``.
    """
    batch, (n, m) = uav_pos.shape[:-2], (uav_pos.shape[-2], landmark_pos.shape[-2])
    flat_uav = uav_pos.reshape(-1, n, uav_pos.shape[-1])
    flat_lm = landmark_pos.reshape(-1, m, landmark_pos.shape[-1])
    rows = max(1, block // (n + 1) ** 3)
    parts = [
        _network_block(u, lm, link)
        for u, lm in zip(flat_uav.split(rows), flat_lm.split(rows), strict=True)
    ]
    return {
        key: torch.cat([p[key] for p in parts]).reshape(*batch, *parts[0][key].shape[1:])
        for key in NETWORK_KEYS
    }
