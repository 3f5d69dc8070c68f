"""The ad hoc network graph of the swarm: adjacency, multi-hop reachability, routing.

Nodes are ``[BS, u_1, ..., u_n]`` (the base station is node 0); every node links to itself.
Which other nodes are linked is the env's link model's to say (:mod:`uav_marl.envs.links`);
:func:`adjacency` and :func:`adjacency_from_distances` are the paper's unit-disc rule
(``distance < l_wave``), kept for callers outside the env. All functions are pure tensor
code, batched over any leading dimensions ``*B``.

Reachability is computed with boolean matrix products by repeated squaring, so it is exact
for any swarm size (the paper's integer power ``A^n`` overflows for tens of UAVs, but only
whether an entry is zero matters).
"""

from __future__ import annotations

import math

import torch

from uav_marl.checks import check_range
from uav_marl.envs.links import UnitDisc


def node_positions(uav_pos: torch.Tensor, bs_pos: torch.Tensor | None = None) -> torch.Tensor:
    """Stack the BS in front of the UAVs.

    Args:
        uav_pos: ``[*B, n, 2]``.
        bs_pos: ``[*B, 2]`` or ``None`` for the origin.

    Returns:
        ``[*B, n + 1, 2]``, node 0 being the BS.
    """
    if bs_pos is None:
        bs = uav_pos.new_zeros((*uav_pos.shape[:-2], 1, uav_pos.shape[-1]))
    else:
        bs = bs_pos.unsqueeze(-2).expand(*uav_pos.shape[:-2], 1, uav_pos.shape[-1])
    return torch.cat([bs, uav_pos], dim=-2)


def pairwise_distance(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Euclidean distances between two point sets (exact, unlike ``torch.cdist``'s mm path).

    Args:
        a: ``[*B, p, 2]``; b: ``[*B, q, 2]``.

    Returns:
        ``[*B, p, q]``.
    """
    return (a.unsqueeze(-2) - b.unsqueeze(-3)).norm(dim=-1)


def nearest_distance(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Distance from each point of ``a [*B, p, 2]`` to its nearest point of ``b [*B, q, 2]``:
    ``[*B, p]``."""
    return pairwise_distance(a, b).amin(dim=-1)


def adjacency_from_distances(node_dist: torch.Tensor, l_wave: float) -> torch.Tensor:
    """``[*B, N, N]`` node distances -> bool adjacency under the paper's unit disc
    (:class:`~uav_marl.envs.links.UnitDisc`: ``< l_wave``, true diagonal)."""
    return UnitDisc(l_wave).adjacency(node_dist)


def adjacency(
    uav_pos: torch.Tensor, l_wave: float, bs_pos: torch.Tensor | None = None
) -> torch.Tensor:
    """Adjacency matrix of the network graph.

    Args:
        uav_pos: ``[*B, n, 2]``.
        l_wave: radio range; a link exists when the distance is ``< l_wave``.
        bs_pos: ``[*B, 2]`` or ``None`` for the origin.

    Returns:
        ``[*B, n + 1, n + 1]`` bool, symmetric, with a true diagonal.
    """
    nodes = node_positions(uav_pos, bs_pos)
    return adjacency_from_distances(pairwise_distance(nodes, nodes), l_wave)


def _product(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Boolean product of 0/1 float matrices, kept 0/1 (exact in float32 for any swarm size)."""
    return torch.matmul(a, b).clamp_(max=1.0)


def transitive_closure(adj: torch.Tensor) -> torch.Tensor:
    """Which node pairs are joined by some path: ``A^(N-1)``'s nonzero pattern.

    ``ceil(log2(N - 1))`` squarings of a 0/1 float matrix (paths may pause on the diagonal,
    so ``A^k`` for any ``k >= N - 1`` is the closure).

    Args:
        adj: ``[*B, N, N]`` bool adjacency with a true diagonal.

    Returns:
        ``[*B, N, N]`` bool.
    """
    reach = adj.to(torch.float32)
    n_nodes = adj.shape[-1]
    for _ in range(math.ceil(math.log2(n_nodes - 1)) if n_nodes > 2 else 0):
        reach = _product(reach, reach)
    return reach > 0


def reachability(adj: torch.Tensor, hops: int | None = None) -> torch.Tensor:
    """Which node pairs are joined by a path of at most ``hops`` links.

    This is the zero pattern of ``A^hops`` (``A`` has a true diagonal, so paths may pause).
    ``hops >= N - 1`` (or None) is the full closure, :func:`transitive_closure`; smaller
    bounds use binary exponentiation, ``O(log2(hops))`` boolean products.

    Args:
        adj: ``[*B, N, N]`` bool adjacency with a true diagonal.
        hops: path length bound; ``None`` means ``N - 1`` (full transitive closure).

    Returns:
        ``[*B, N, N]`` bool.
    """
    n_nodes = adj.shape[-1]
    hops = n_nodes - 1 if hops is None else hops
    check_range("hops", hops, 0, integer=True)
    if hops >= n_nodes - 1:
        return transitive_closure(adj)
    eye = torch.eye(n_nodes, device=adj.device).expand(adj.shape)
    reach, power = eye, adj.to(torch.float32)
    while hops:
        if hops & 1:
            reach = _product(reach, power)
        hops >>= 1
        if hops:
            power = _product(power, power)
    return reach > 0


def _semiring_closure(weights: torch.Tensor, combine, reduce) -> torch.Tensor:
    """All-pairs best paths by repeated squaring over a (combine, reduce) semiring.

    ``weights [*B, N, N]`` with the identity of ``combine`` on the diagonal;
    ``ceil(log2(N - 1))`` squarings ``w[i, j] <- reduce_k combine(w[i, k], w[k, j])``, each on
    a ``[*B, N, N, N]`` tensor: paths of up to ``2^s`` links after ``s`` squarings, and no
    path needs more than ``N - 1``. No Python loop over nodes or environments.
    """
    n_nodes = weights.shape[-1]
    for _ in range(math.ceil(math.log2(n_nodes - 1)) if n_nodes > 2 else 0):
        weights = reduce(combine(weights.unsqueeze(-1), weights.unsqueeze(-3)), dim=-2)
    return weights


def _min(x: torch.Tensor, dim: int) -> torch.Tensor:
    return x.amin(dim=dim)


def _max(x: torch.Tensor, dim: int) -> torch.Tensor:
    return x.amax(dim=dim)


def hop_counts(adj: torch.Tensor) -> torch.Tensor:
    """Minimum number of hops from the BS (node 0) to every node (shortest paths).

    Min-plus repeated squaring of the hop matrix (1 per link, 0 on the diagonal): exact
    integers in float32 for any swarm size.

    Args:
        adj: ``[*B, N, N]`` bool adjacency with a true diagonal.

    Returns:
        ``[*B, N]`` long; 0 for the BS, ``-1`` for nodes that cannot reach the BS.
    """
    eye = torch.eye(adj.shape[-1], dtype=torch.bool, device=adj.device)
    one, inf = torch.ones((), device=adj.device), torch.full((), math.inf, device=adj.device)
    hops = torch.where(adj, one, inf).masked_fill(eye, 0.0)
    hops = _semiring_closure(hops, torch.add, _min)[..., 0, :]
    return torch.where(torch.isinf(hops), -1, hops).long()


def widest_path(capacity: torch.Tensor) -> torch.Tensor:
    """Bottleneck capacity of the widest path from the BS (node 0) to every node.

    The widest path maximises its narrowest link; max-min repeated squaring of the link
    capacities. Links are undirected, so it is also the widest path from each node to the BS.

    Args:
        capacity: ``[*B, N, N]`` link capacities (0 where there is no link, ``+inf`` on the
            diagonal), e.g. :class:`~uav_marl.envs.links.LinkQuality`'s ``capacity``.

    Returns:
        ``[*B, N]``: ``+inf`` for the BS, 0 for nodes that cannot reach it.
    """
    return _semiring_closure(capacity, torch.minimum, _max)[..., 0, :]


def connected_to_bs(adj: torch.Tensor) -> torch.Tensor:
    """Whether each UAV reaches the BS over some multi-hop path.

    Args:
        adj: ``[*B, n + 1, n + 1]`` bool adjacency.

    Returns:
        ``[*B, n]`` bool.
    """
    return reachability(adj)[..., 0, 1:]
