"""Which UAV takes which slot: the relay's allocation by minimum-cost matching of the UAVs'
positions to its slots instead of by index (issue 49's geometric teacher).

The relay gives chains to consecutive UAV indices, so a UAV's slot depends on its index; a
student must read its place off its one-hot id. Matched, the same slots go to the UAVs that
reach them with the least total travel (:func:`min_cost_assignment`), so a UAV's slot is a
function of where the swarm is, not of its index. The slots themselves are the relay's
(:func:`matched_allocation` permutes its allocation's rows): the matched relay's slots are a
permutation of the index-ordered relay's.
"""

from __future__ import annotations

import itertools
from functools import cache

import torch

MATCHING_MAX_UAVS = 8  # exact matching by enumerating the n! assignments (8! = 40,320)
CHUNK = 4096  # rows of the batch matched at a time (memory: CHUNK x n! x n floats)
TIE = 1e-5  # relative cost within which the identity counts as the cheapest


@cache
def _permutations(n: int) -> torch.Tensor:
    """Every permutation of ``range(n)``, lexicographic (the identity first): ``[n!, n]``."""
    return torch.tensor(list(itertools.permutations(range(n))), dtype=torch.long)


def min_cost_assignment(points: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """The assignment of ``n`` points ``[*B, n, D]`` to ``n`` targets ``[*B, n, D]`` with the
    least total distance: ``[*B, n]`` long, ``out[..., i]`` the target of point ``i``. Exact
    (every assignment enumerated) for ``n <= MATCHING_MAX_UAVS``; the identity wins where it
    is as cheap (within ``TIE``: all UAVs at the BS), other ties go to the first assignment in
    lexicographic order."""
    n = points.shape[-2]
    if not 1 <= n <= MATCHING_MAX_UAVS:
        raise ValueError(
            f"matching assigns 1..{MATCHING_MAX_UAVS} UAVs exactly (n! assignments), got n={n}"
        )
    lead = points.shape[:-2]
    cost = (points.unsqueeze(-2) - targets.unsqueeze(-3)).norm(dim=-1)  # [*B, n, n]
    flat = cost.reshape(-1, n * n)
    perms = _permutations(n).to(points.device)  # [P, n]
    index = torch.arange(n, device=points.device) * n + perms  # [P, n]: cost[i, perm[i]]
    best = []
    for chunk in flat.split(CHUNK):
        total = chunk[:, index].sum(-1)  # [C, P]
        low, pick = total.min(-1)
        # The identity (permutation 0) wherever it is as cheap to float precision: UAVs that
        # coincide (at the BS) keep their index order instead of flickering between equals.
        keep = total[:, 0] <= low + TIE * (1 + low.abs())
        best.append(torch.where(keep, 0, pick))
    return perms[torch.cat(best)].reshape(*lead, n)


def matched_allocation(allocation, positions: torch.Tensor, slots: torch.Tensor):
    """The relay's ``allocation`` (:class:`~uav_marl.envs.heuristics.RelayAllocation`, the
    plane's) with its rows matched to the UAVs at ``positions [*B, n, D]``: UAV ``i`` takes the
    row of slot ``min_cost_assignment(positions, slots)[..., i]`` (``slots [*B, n, D]``, the
    allocation's own)."""
    if allocation.slot is not None or allocation.place is not None:
        raise ValueError(
            "matching permutes the plane's relay allocation; the air relay's tree has its hub "
            "on UAV 0 (use assignment='index' in the air)"
        )
    match = min_cost_assignment(positions[..., : slots.shape[-1]], slots)  # [*B, n]

    def rows(t: torch.Tensor) -> torch.Tensor:
        if t.dim() == match.dim():
            return t.gather(-1, match)
        return t.gather(-2, match.unsqueeze(-1).expand_as(t))

    return allocation._replace(
        weight=rows(allocation.weight), last=rows(allocation.last), first=rows(allocation.first)
    )


ASSIGNMENTS = ("index", "matching")

__all__ = ["ASSIGNMENTS", "MATCHING_MAX_UAVS", "matched_allocation", "min_cost_assignment"]
