"""Scripted policies of the swarm: the references a learned policy is scored against.

Each policy is a TensorDict module that reads only the env's public state keys
(``("agents", "position")``, ``("agents", "velocity")``, ``"landmark_position"``,
``"landmark_visited"``) and writes ``("agents", "action")``, so it runs wherever a learned
policy does: ``env.rollout(T, RelayPolicy(env))`` or as a ``Collector``'s policy. Every
policy is batched over any leading dims ``[*B]``; no Python loop over envs or UAVs.

- :class:`StayPolicy`: every UAV hovers at the BS (action 0): the "no better than staying
  home" reference (score 0).
- :class:`RandomPolicy`: uniform random actions from its own generator.
- :class:`RelayPolicy`: chains of relays from the BS to the landmarks (score 1).
- :class:`ScoutPolicy`: one UAV visits the landmarks alone, the others hover at the BS.
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from uav_marl.checks import check_range
from uav_marl.envs.assignment import ASSIGNMENTS, MATCHING_MAX_UAVS, matched_allocation

POSITION_KEY = ("agents", "position")
VELOCITY_KEY = ("agents", "velocity")
ACTION_KEY = ("agents", "action")
RELAY_SPACING = 0.9  # the relay's chain spacing, a fraction of the link model's chain range
# What a run's label adds when its observation carries relay_slots (env.relay_slot_feature).
RELAY_SLOTS_LABEL = ", observing the relay's slots"


def _swarm(env):
    """The ``UavSwarmEnv`` under any TorchRL transforms."""
    return getattr(env, "base_env", env)


def relay_link_length(link, n: int, spacing: float, needed_by: str, altitude: float = 0.0) -> float:
    """The largest gap between neighbours of a relay chain of ``n`` UAVs: ``spacing`` times
    ``link.chain_range(n)`` (at ``altitude`` in the air); refused, naming ``needed_by``, where
    no chain keeps its links."""
    chain = link.chain_range(n, altitude=altitude)
    if chain == 0:
        raise ValueError(
            f"no chain of UAVs keeps its links under {link!r} at any spacing: {needed_by} "
            "cannot form one (lower link.activity, or raise link.carrier_sense)"
        )
    return spacing * chain


class RelayAltitudes(NamedTuple):
    """Where the relay flies in the air (env.dims=3), env units: its chains' UAVs at
    ``chain``, the last UAV of each chain (over its landmark) at ``visit``, the others home at
    the BS at ``home``."""

    chain: float
    visit: float
    home: float


def relay_altitudes(swarm, n_candidates: int = 61) -> RelayAltitudes:
    """The relay's altitudes in the env ``swarm`` (a ``UavSwarmEnv`` with ``dims=3``): the
    visiting UAV at the altitude of the widest footprint under the link model
    (:meth:`~uav_marl.envs.links.LinkModel.best_altitude`: ``z_min`` under ``unit_disc`` and
    ``sinr``, ``visit_radius tan(theta*)`` under ``a2g``); the chain's relays at the altitude
    of ``[z_min, z_max]`` (``n_candidates`` evenly spaced) whose straight chain keeps its
    links at the widest spacing (:meth:`~uav_marl.envs.links.LinkModel.chain_range` at that
    altitude; the lowest of the best); home at ``z_min``."""
    link, low, high = swarm.link, swarm.z_min, swarm.z_max
    visit = link.best_altitude(swarm.visit_radius, low, high)
    candidates = torch.linspace(low, high, n_candidates).tolist()
    ranges = [link.chain_range(swarm.n_uavs, resolution=500, altitude=h) for h in candidates]
    chain = candidates[max(range(n_candidates), key=lambda i: (ranges[i], -i))]
    return RelayAltitudes(chain=chain, visit=visit, home=low)


class FirstHop(NamedTuple):
    """The air relay's first hop (:func:`first_hop`; env units, horizontal distances): its
    hub, the UAV every chain of two or more starts from, flies at ``altitude``, where the
    BS's link reaches farthest, at most ``reach`` from the BS; a chain's next UAV, at the
    chain's altitude (:attr:`RelayAltitudes.chain`), at most ``gap`` beyond it; a landmark
    within ``direct`` of the BS is served by one UAV at the chain's altitude, linked to the BS
    itself (:func:`air_tree_allocation`)."""

    altitude: float
    reach: float
    gap: float
    direct: float


def bs_reach(link, altitude: float, resolution: int = 2000) -> float:
    """The horizontal distance (env units) within which a UAV at ``altitude`` links the BS on
    the ground under ``link`` (the first failing of ``resolution`` distances up to
    :attr:`~uav_marl.envs.links.LinkModel.range`, by the model's own adjacency)."""
    x = torch.linspace(0.0, link.range, resolution + 1)
    zero = torch.zeros_like(x)
    nodes = torch.stack(
        [
            torch.stack([zero, zero, zero], -1),
            torch.stack([x, zero, torch.full_like(x, altitude)], -1),
        ],
        dim=-2,
    )  # [S, 2, 3]: the BS, the UAV
    node_dist = (nodes.unsqueeze(-2) - nodes.unsqueeze(-3)).norm(dim=-1)
    linked = link.adjacency(node_dist, nodes)[:, 0, 1]
    bad = (~linked).nonzero()
    return float(link.range if len(bad) == 0 else x[max(int(bad[0, 0]) - 1, 0)])


def uses_altitude(swarm) -> bool:
    """Whether the relay of ``swarm`` flies a first hop high (:func:`first_hop`): in the air
    under a link model that sees the ground (``a2g``) without interference (activity 0),
    where UAV-UAV links are free space at every altitude and only the BS's link needs a
    steep angle. Elsewhere (the plane, the unit disc, ``sinr``, interference) the relay is
    the one-altitude relay."""
    link = swarm.link
    return swarm.dims == 3 and link.ground_aware and getattr(link, "activity", 0.0) == 0.0


def first_hop(swarm, spacing: float = RELAY_SPACING, n_candidates: int = 61) -> FirstHop:
    """The air relay's first hop in ``swarm`` (:func:`uses_altitude`): the altitude of
    ``[z_min, z_max]`` (``n_candidates`` evenly spaced, the lowest of the best) at which the
    BS's link reaches farthest (:func:`bs_reach`); ``reach`` that reach times ``spacing``;
    ``gap`` the horizontal part of a link of ``spacing`` times the UAV-UAV range between it
    and the chain's altitude (the footprint's,
    :meth:`~uav_marl.envs.links.LinkModel.best_altitude`);
    ``direct`` ``spacing`` times the BS's reach at the chain's altitude."""
    link, low, high = swarm.link, swarm.z_min, swarm.z_max
    candidates = torch.linspace(low, high, n_candidates).tolist()
    reaches = [bs_reach(link, h, resolution=500) for h in candidates]
    best = max(range(n_candidates), key=lambda i: (reaches[i], -i))
    chain = link.best_altitude(swarm.visit_radius, low, high)
    drop = candidates[best] - chain
    hop = spacing * link.range
    if drop >= hop:
        raise ValueError(
            f"the relay's first hop at altitude {candidates[best]:.2f} cannot link a UAV "
            f"{drop:.2f} below it within {hop:.2f} (spacing x link range): lower env.z_max"
        )
    return FirstHop(
        altitude=candidates[best],
        reach=spacing * reaches[best],
        gap=(hop**2 - drop**2) ** 0.5,
        direct=spacing * bs_reach(link, chain),
    )


class RelayAllocation(NamedTuple):
    """The relay's allocation of every UAV (:func:`relay_allocation`), in the env's landmark
    order: UAV ``i`` belongs to landmark ``j``'s chain where ``weight[..., i, j] > 0``, at
    that fraction of the way from the BS (``(rank + 1) / chain``: 1 over the landmark; the air
    relay's, :class:`FirstHop`, its own); a row of zeros is a UAV at home (the BS). ``last``:
    the UAV over its landmark (fraction 1); ``first``: the one nearest the BS of a chain of
    two or more (in the air relay's tree, the hub every chain starts from). ``slot``: the air
    relay's horizontal slots, where the weights are fractions of the way from the hub.
    ``place`` and ``hub``: the air relay's allocation as choices (:func:`air_place_count`),
    what a slot head in the air learns."""

    weight: torch.Tensor  # [*B, n, m]
    last: torch.Tensor  # [*B, n] bool
    first: torch.Tensor  # [*B, n] bool: the UAV nearest the BS of a chain of two or more
    # [*B, n, 2]: the air relay's horizontal slots (:func:`air_tree_allocation`), whose chains
    # start at a shared hub, not the BS; None where ``weight @ landmarks`` is the slot.
    slot: torch.Tensor | None = None
    # [*B, n] long: each UAV's place in the air relay's tree, 0 home, 1 the hub, 2 + j P + p
    # a member of landmark j's chain (env order) at step s of a chain of k (p =
    # air_pair_index(s, k)); None outside the air relay.
    place: torch.Tensor | None = None
    # [*B] long: the air relay's hub among its candidates (env order, :func:`hub_candidate_count`);
    # None elsewhere.
    hub: torch.Tensor | None = None


class ServiceOrder(NamedTuple):
    """The landmarks in the relay's service order, nearest the BS first (:func:`service_order`)."""

    order: torch.Tensor  # [*B, m]: service position k holds landmark order[k]
    dist: torch.Tensor  # [*B, m]: their distances from the BS, ascending
    open_: torch.Tensor  # [*B, m] bool: not visited yet


def service_order(landmarks: torch.Tensor, visited: torch.Tensor) -> ServiceOrder:
    """Landmarks ``[*B, m, 2]`` and their flags ``[*B, m]`` sorted nearest to the BS first."""
    dist = landmarks.norm(dim=-1)  # [*B, m]
    order = dist.argsort(dim=-1)
    return ServiceOrder(order, dist.gather(-1, order), ~visited.gather(-1, order))


def to_env_order(sorted_weight: torch.Tensor, order: torch.Tensor) -> torch.Tensor:
    """Weights ``[*B, n, m]`` in service order back to the env's landmark order (column
    ``order[k]`` holds service position ``k``)."""
    return torch.zeros_like(sorted_weight).scatter(
        -1, order.unsqueeze(-2).expand_as(sorted_weight), sorted_weight
    )


def relay_allocation(
    landmarks: torch.Tensor,
    visited: torch.Tensor,
    n: int,
    link_length: float,
    first_hop: FirstHop | None = None,
    positions: torch.Tensor | None = None,
) -> RelayAllocation:
    """The scripted relay's allocation (:class:`RelayPolicy`): chains of
    ``ceil(D_l / link_length)`` UAVs to the open landmarks, nearest first, on consecutive
    indices; every other UAV at the BS (the origin). Each UAV has at most one non-zero weight,
    so its slot ``weight @ landmarks`` is exact.

    Args:
        landmarks: ``[*B, m, 2]``; visited: ``[*B, m]`` bool; n: the number of UAVs;
            link_length: the largest horizontal gap between neighbours of a chain (> 0).
        first_hop: the air relay's (:func:`first_hop`): its allocation is then
            :func:`air_tree_allocation` (one high hub shared by every chain, the chains low
            from it; ``slot`` set, the weights fractions of the way from the hub). None:
            ``ceil(D / link_length)`` UAVs evenly spaced, the plane's relay.
        positions: the UAVs' ``[*B, n, D]``, which the air relay's tree reads (a hub up at
            its altitude stays where it is when that fits the swarm); the plane's allocation
            does not.
    """
    if first_hop is not None:
        return air_tree_allocation(landmarks, visited, n, link_length, first_hop, positions)
    order, dist, open_ = service_order(landmarks, visited)
    chain = torch.ceil(dist / link_length).clamp(min=1).long()  # k_l: [*B, m]
    need = torch.where(open_, chain, 0)
    served = open_ & (need.cumsum(-1) <= n)
    # Offset of each chain: every chain before it that is still open, plus those visited
    # before the first open landmark (their UAVs keep their slots' numbering).
    before_first_open = (open_.long().cumsum(-1) == 0) & ~open_
    counted = torch.where(open_ | before_first_open, chain, 0)
    start = (counted.cumsum(-1) - counted) % n  # [*B, m]
    uav = torch.arange(n, device=landmarks.device)  # [n]
    rank = (uav.view(n, 1) - start.unsqueeze(-2)) % n  # [*B, n, m]: index inside chain
    member = served.unsqueeze(-2) & (rank < chain.unsqueeze(-2))  # at most one per UAV
    fraction = (rank + 1).to(landmarks.dtype) / chain.unsqueeze(-2).to(landmarks.dtype)
    sorted_weight = torch.where(member, fraction, 0.0)  # [*B, n, m] in service order
    weight = to_env_order(sorted_weight, order)
    last = (member & (rank + 1 == chain.unsqueeze(-2))).any(-1)
    first = (member & (rank == 0) & (chain.unsqueeze(-2) > 1)).any(-1)
    return RelayAllocation(weight, last, first)


HUB_DIRECTIONS = 24  # the air relay's hub candidates: toward each landmark, and 24 bearings
HUB_UP = 0.9  # the hub is up (and stays where it is) from this fraction of its altitude


def air_tree_allocation(
    landmarks: torch.Tensor,
    visited: torch.Tensor,
    n: int,
    link_length: float,
    hop: FirstHop,
    positions: torch.Tensor | None = None,
    n_directions: int = HUB_DIRECTIONS,
) -> RelayAllocation:
    """The air relay's allocation (:func:`uses_altitude`, issue 51): one high hub shared by
    every chain, the chains low from it. The BS hears a UAV far only at a steep angle, so the
    hub (UAV 0) flies at ``hop.altitude`` within ``hop.reach`` of the BS; a chain to landmark
    ``j`` is ``1 + ceil((|l_j - H| - hop.gap) / link_length)`` UAVs after the hub ``H`` (the
    first at most ``hop.gap`` from it, then at most ``link_length`` apart, spread by one factor
    so that the last is over the landmark), or one UAV linked to the BS itself for a landmark
    within ``hop.direct``. The hub serves the longest prefix of the open landmarks in service
    order (nearest first) with ``n`` UAVs; the others wait, as the plane's relay's do. Its
    candidates: where the hub UAV is now (pulled within ``reach``), ``min(reach, D_j)``
    toward each landmark, ``reach`` toward ``n_directions`` bearings, and the BS itself. A
    hub up at its altitude (``HUB_UP`` of it) stays where it is wherever that fits the swarm,
    so no chain breaks while it flies to a cheaper place (measured: connected 0.985 -> 1.00 on
    paper3d's held-out episodes); else (on its way up, or where its place no longer fits) it
    takes the first of the fewest UAVs. The chains take the UAV indices alternately from the
    bottom (UAV 1 up) and the top (UAV ``n - 1`` down) in service order (nearest first,
    visited landmarks counted), each from its landmark's end (the nearest landmark's visitor
    is UAV 1, the next one's UAV ``n - 1``), so with two landmarks no chain's UAVs change
    roles when the other chain grows, shrinks or is done (measured: one landmark of 128 was
    never visited while a chain's length flickered). With one landmark served and no hub up
    to keep, it is the chain the one-hub-per-chain relay flew (its first hop at
    ``min(reach, D)``).

    Args:
        landmarks: ``[*B, m, 2]``; visited: ``[*B, m]`` bool; n: the number of UAVs;
            link_length: the largest gap between neighbours of a chain after its first UAV.
        positions: the UAVs' ``[*B, n, D]``: UAV 0's place is the first hub candidate (None:
            no such candidate).

    Returns:
        :class:`RelayAllocation` with ``slot [*B, n, 2]`` (``weight``: each member's fraction
        of the way from its chain's origin, the hub or the BS, to its landmark).
    """
    dtype, dev = landmarks.dtype, landmarks.device
    m = landmarks.shape[-2]
    order, dist, open_ = service_order(landmarks, visited)
    points = landmarks.gather(-2, order.unsqueeze(-1).expand_as(landmarks))  # [*B, m, 2]
    direct = dist <= hop.direct  # [*B, m]: one UAV, linked to the BS
    unit = points / dist.clamp(min=1e-9).unsqueeze(-1)
    toward = unit * dist.clamp(max=hop.reach).unsqueeze(-1)  # [*B, m, 2]
    bearing = torch.arange(n_directions, device=dev, dtype=dtype) * (2 * torch.pi / n_directions)
    around = hop.reach * torch.stack([bearing.cos(), bearing.sin()], -1)  # [A, 2]
    at_bs = torch.zeros(1, 2, device=dev, dtype=dtype)
    fixed = torch.cat([around, at_bs]).expand(*points.shape[:-2], -1, -1)
    hubs = [toward, fixed]
    if positions is not None:  # where the hub is now, pulled within reach of the BS
        now = positions[..., 0, :2]
        now = now * (hop.reach / now.norm(dim=-1, keepdim=True).clamp(min=hop.reach))
        hubs.insert(0, now.unsqueeze(-2))
    hubs = torch.cat(hubs, dim=-2)  # [*B, C, 2]
    beyond = (points.unsqueeze(-3) - hubs.unsqueeze(-2)).norm(dim=-1)  # [*B, C, m]
    after = 1 + torch.ceil(((beyond - hop.gap) / link_length).clamp(min=0.0)).long()
    count = torch.where(direct.unsqueeze(-2), 1, after)  # [*B, C, m]: UAVs of each chain
    # Served prefixes p = 1..m of the open landmarks: [*B, P, m]; UAVs each needs per hub.
    prefix = torch.arange(1, m + 1, device=dev)
    served = open_.unsqueeze(-2) & (open_.long().cumsum(-1).unsqueeze(-2) <= prefix.view(m, 1))
    hub_needed = (served & ~direct.unsqueeze(-2)).any(-1)  # [*B, P]
    total = hub_needed.unsqueeze(-1) + (served.unsqueeze(-2) * count.unsqueeze(-3)).sum(-1)
    fewest, choice = total.min(-1)  # [*B, P]: the first hub of the fewest UAVs
    if positions is not None:  # a hub up at its altitude stays where it is if that fits
        up = positions[..., 0, 2] >= HUB_UP * hop.altitude  # [*B]
        choice = torch.where(up.unsqueeze(-1) & (total[..., 0] <= n), 0, choice)
    longest = torch.where(fewest <= n, prefix, 0).amax(-1)  # [*B]: 0 serves none
    pick = (longest - 1).clamp(min=0)
    served = served.gather(-2, pick.view(*pick.shape, 1, 1).expand(*pick.shape, 1, m)).squeeze(-2)
    served = served & (longest > 0).unsqueeze(-1)
    hub_on = (served & ~direct).any(-1)  # [*B]
    c = choice.gather(-1, pick.unsqueeze(-1))  # [*B, 1]
    hub = hubs.gather(-2, c.unsqueeze(-1).expand(*c.shape, 2)).squeeze(-2)  # [*B, 2]
    chain = torch.where(
        served, count.gather(-2, c.unsqueeze(-1).expand(*c.shape, m)).squeeze(-2), 0
    )
    # Indices: the chains alternate between the bottom (from UAV 1 up) and the top (from UAV
    # n - 1 down) in service order (visited landmarks included), each with its visitor at its
    # outer end, so no chain's UAVs change roles when another chain's length changes or
    # another landmark is visited (with two landmarks).
    side = torch.arange(m, device=dev).expand_as(served) % 2  # [*B, m]: 0 bottom, 1 top
    below = torch.where(side == 0, chain, 0)
    above = torch.where(side == 1, chain, 0)
    start = 1 + below.cumsum(-1) - below  # [*B, m]: a bottom chain's visitor
    end = n - (above.cumsum(-1) - above)  # a top chain's visitor is end - 1
    uav = torch.arange(n, device=dev).view(n, 1)
    from_end = torch.where(
        (side == 0).unsqueeze(-2), uav - start.unsqueeze(-2), end.unsqueeze(-2) - 1 - uav
    )  # [*B, n, m]: 0 over the landmark
    member = (from_end >= 0) & (from_end < chain.unsqueeze(-2))
    step = (
        (chain.unsqueeze(-2) - 1 - from_end).clamp(min=0).to(dtype)
    )  # [*B, n, m]: 0 nearest the hub
    origin = torch.where(direct.unsqueeze(-1), 0.0, hub.unsqueeze(-2))  # [*B, m, 2]
    span = (points - origin).norm(dim=-1)  # [*B, m]
    room = hop.gap + (chain - 1).clamp(min=0).to(dtype) * link_length
    scale = (span / room.clamp(min=1e-9)).clamp(max=1.0).unsqueeze(-2)  # [*B, 1, m]
    along = torch.where(
        direct.unsqueeze(-2), span.unsqueeze(-2), scale * (hop.gap + step * link_length)
    )
    fraction = torch.where(
        span.unsqueeze(-2) > 1e-9, along / span.clamp(min=1e-9).unsqueeze(-2), 1.0
    )
    sorted_weight = torch.where(member, fraction, 0.0)  # [*B, n, m] in service order
    slot = sorted_weight @ (points - origin) + member.to(dtype) @ origin  # [*B, n, 2]
    first = hub_on.unsqueeze(-1) & (uav.view(n) == 0)  # [*B, n]
    slot = torch.where(first.unsqueeze(-1), hub.unsqueeze(-2), slot)
    last = (member & (from_end == 0)).any(-1)
    # The allocation as choices (a slot head in the air learns them): each UAV's place
    # (home, hub, or landmark, step and chain length) and the hub's candidate in env order.
    pair = air_pair_index(step.long(), chain.unsqueeze(-2))  # [*B, n, m]
    joined = order.unsqueeze(-2) * air_pair_count(n) + pair  # [*B, n, m]: env-order landmark
    place = torch.where(member, 2 + joined, 0).amax(-1)
    place = torch.where(first, 1, place)
    c0 = c.squeeze(-1)
    if positions is None:  # no "now" candidate: the others move up one
        c0 = c0 + 1
    toward_c = (c0 >= 1) & (c0 <= m)
    landmark_c = order.gather(-1, (c0 - 1).clamp(0, m - 1).unsqueeze(-1)).squeeze(-1)
    hub_c = torch.where(toward_c, 1 + landmark_c, c0)
    return RelayAllocation(to_env_order(sorted_weight, order), last, first, slot, place, hub_c)


def air_pair_count(n: int) -> int:
    """How many (step, chain length) pairs a chain after the air relay's hub can give a UAV:
    lengths ``k = 1 .. n - 1``, steps ``s = 0 .. k - 1`` from the hub: ``n (n - 1) / 2``."""
    return n * (n - 1) // 2


def air_pair_index(step: torch.Tensor, chain: torch.Tensor) -> torch.Tensor:
    """The index ``k (k - 1) / 2 + s`` of step ``s`` (0 nearest the hub) of a chain of ``k``
    (:func:`air_pair_count`), elementwise on long tensors."""
    return chain * (chain - 1) // 2 + step


def air_place_count(n: int, m: int) -> int:
    """The places of the air relay's tree (:attr:`RelayAllocation.place`): home, the hub, and
    ``m`` landmarks times :func:`air_pair_count` ``(n)``."""
    return 2 + m * air_pair_count(n)


def hub_candidate_count(m: int, n_directions: int = HUB_DIRECTIONS) -> int:
    """The air relay's hub candidates (:attr:`RelayAllocation.hub`, env order): 0 where UAV 0
    is now (pulled within reach), ``1 + j`` toward landmark ``j``, ``1 + m + a`` toward
    bearing ``a`` of ``n_directions``, and last the BS."""
    return 1 + m + n_directions + 1


class AirSlotGeometry(NamedTuple):
    """The numbers that turn the air relay's choices into slots (:class:`~uav_marl.modules.
    AirSlotHead`), env units: :class:`FirstHop`'s ``reach``, ``gap``, ``direct`` and its hub's
    ``altitude``; the chains' spacing ``link_length`` and altitude ``low``; ``home``, the
    altitude at the BS."""

    reach: float
    gap: float
    direct: float
    hub_altitude: float
    link_length: float
    low: float
    home: float


def air_slot_geometry(swarm, spacing: float = RELAY_SPACING) -> AirSlotGeometry:
    """The air relay's :class:`AirSlotGeometry` in ``swarm`` (:func:`relay_plan`; a
    ``ValueError`` where the relay does not use altitude, :func:`uses_altitude`)."""
    if not uses_altitude(swarm):
        raise ValueError(
            "a slot head in the air learns the air relay's tree, which flies under env.link=a2g "
            f"without interference in env.dims=3 (got dims={swarm.dims}, "
            f"link={type(swarm.link).__name__})"
        )
    length, altitudes, hop = relay_plan(swarm, spacing)
    return AirSlotGeometry(
        hop.reach, hop.gap, hop.direct, hop.altitude, length, altitudes.chain, altitudes.home
    )


def allocation_fractions(n: int) -> torch.Tensor:
    """The fractions ``(rank + 1) / chain`` a relay chain of at most ``n`` UAVs can give a UAV,
    distinct and ascending: ``[F]`` (``n = 6``: 12 of them, 1/6 .. 1)."""
    check_range("n (UAVs)", n, 1, integer=True)
    values = {(r + 1) / k for k in range(1, n + 1) for r in range(k)}
    return torch.tensor(sorted(values), dtype=torch.float32)


def allocation_classes(weight: torch.Tensor, fractions: torch.Tensor) -> torch.Tensor:
    """An allocation as one choice per UAV: 0 home, ``1 + j F + f`` a place in landmark
    ``j``'s chain at ``fractions[f]`` (:func:`allocation_fractions`). ``weight [*B, n, m]``
    (:class:`RelayAllocation`) -> ``[*B, n]`` long in ``0 .. m F``."""
    fractions = fractions.to(weight)
    f = (weight.unsqueeze(-1) - fractions).abs().argmin(-1)  # [*B, n, m]
    joined = weight > 0
    landmark = joined.long().argmax(-1)  # the one chain it joins (0 when none)
    index = f.gather(-1, landmark.unsqueeze(-1)).squeeze(-1)
    choice = 1 + landmark * fractions.numel() + index
    return torch.where(joined.any(-1), choice, 0)


def relay_slots(
    landmarks: torch.Tensor,
    visited: torch.Tensor,
    n: int,
    link_length: float,
    altitudes: RelayAltitudes | None = None,
    first_hop: FirstHop | None = None,
    positions: torch.Tensor | None = None,
) -> torch.Tensor:
    """The scripted relay's slot of every UAV (:class:`RelayPolicy`'s allocation,
    :func:`relay_allocation`): ``weight @ landmarks``, the BS (the origin) for a UAV at home.

    Args:
        landmarks: ``[*B, m, 2]``; visited: ``[*B, m]`` bool; n: the number of UAVs;
            link_length: the largest horizontal gap between neighbours of a chain (> 0).
        altitudes: in the air, where the chains fly (:func:`relay_plan`); None in the plane.
        first_hop: the air relay's first hop (:func:`first_hop`), or None.
        positions: the UAVs' ``[*B, n, D]`` (the air relay's tree reads them).

    Returns:
        ``[*B, n, 2]`` (``[*B, n, 3]`` with ``altitudes``): where each UAV should be now.
    """
    allocation = relay_allocation(landmarks, visited, n, link_length, first_hop, positions)
    return slots_of(allocation, landmarks, altitudes, first_hop)


def slots_of(
    allocation: RelayAllocation,
    landmarks: torch.Tensor,
    altitudes: RelayAltitudes | None = None,
    first_hop: FirstHop | None = None,
) -> torch.Tensor:
    """The slots ``[*B, n, 2]`` (``[*B, n, 3]`` with ``altitudes``) of an ``allocation``
    (:func:`relay_allocation`) of landmarks ``[*B, m, 2]``: :func:`relay_slots` once the
    allocation is known."""
    slots = allocation.weight @ landmarks if allocation.slot is None else allocation.slot
    if altitudes is None:
        return slots
    height = torch.where(allocation.last, altitudes.visit, altitudes.chain)
    away = (allocation.weight > 0).any(-1)  # [*B, n]
    if first_hop is not None:
        height = torch.where(allocation.first, first_hop.altitude, height)
        away = away | allocation.first
    z = torch.where(away, height, altitudes.home).unsqueeze(-1)
    return torch.cat([slots, z], dim=-1)


class RelayPlan(NamedTuple):
    """What the relay of a swarm flies (:func:`relay_plan`): the gap between neighbours of a
    chain, its altitudes in the air (None in the plane) and the air relay's first hop (None
    but under :func:`uses_altitude`)."""

    link_length: float
    altitudes: RelayAltitudes | None
    first_hop: FirstHop | None


def relay_plan(swarm, spacing: float = RELAY_SPACING, needed_by: str = "the relay") -> RelayPlan:
    """The relay's plan in ``swarm`` (a ``UavSwarmEnv``). In the plane: chains spaced at
    ``spacing`` times the link model's chain range. In the air under :func:`uses_altitude`
    (``a2g``, no interference; issue 51): one hub shared by the chains high where the BS
    hears farthest (:func:`first_hop`), the chains at the altitude of the widest footprint,
    spaced at ``spacing`` times the UAV-UAV range (:func:`air_tree_allocation`). In the air
    otherwise: every chain at one
    altitude (:func:`relay_altitudes`), spaced at its chain range there."""
    if swarm.dims == 2:
        return RelayPlan(
            relay_link_length(swarm.link, swarm.n_uavs, spacing, needed_by), None, None
        )
    if not uses_altitude(swarm):
        altitudes = relay_altitudes(swarm)
        length = relay_link_length(swarm.link, swarm.n_uavs, spacing, needed_by, altitudes.chain)
        return RelayPlan(length, altitudes, None)
    hop = first_hop(swarm, spacing)
    low = swarm.link.best_altitude(swarm.visit_radius, swarm.z_min, swarm.z_max)
    altitudes = RelayAltitudes(chain=low, visit=low, home=swarm.z_min)
    return RelayPlan(spacing * swarm.link.range, altitudes, hop)


class _ScriptedPolicy(TensorDictModuleBase):
    """Writes index actions ``[*B, n]`` (one-hot ``[*B, n, 5]`` if the env expects them)."""

    def __init__(self, env, in_keys):
        super().__init__()
        swarm = _swarm(env)
        self.n_uavs = swarm.n_uavs
        self.n_actions = swarm.n_actions
        self.one_hot = swarm.one_hot_actions
        self.in_keys = list(in_keys)
        self.out_keys = [ACTION_KEY]

    def _write(self, tensordict: TensorDictBase, action: torch.Tensor) -> TensorDictBase:
        if self.one_hot:
            action = torch.nn.functional.one_hot(action, self.n_actions)
        tensordict.set(ACTION_KEY, action)
        return tensordict


class StayPolicy(_ScriptedPolicy):
    """Every UAV hovers: action 0 everywhere (the swarm never leaves the BS).

    Its return has a closed form: with every UAV at the BS, R_u, R_c and R_b are 0 and each
    UAV gets ``w_l * R_l`` of the landmarks that are not visited (those within
    ``visit_radius`` of the BS are visited at reset).
    """

    def __init__(self, env):
        super().__init__(env, [POSITION_KEY])

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        pos = tensordict.get(POSITION_KEY)  # [*B, n, 2]
        hover = torch.zeros(pos.shape[:-1], dtype=torch.long, device=pos.device)
        return self._write(tensordict, hover)


class RandomPolicy(_ScriptedPolicy):
    """Uniform random actions (``0..4``, in the air ``0..6``) from the policy's own generator
    (``seed``)."""

    def __init__(self, env, seed: int = 0):
        super().__init__(env, [POSITION_KEY])
        self.generator = torch.Generator(device=_swarm(env).device)
        self.generator.manual_seed(int(seed))

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        pos = tensordict.get(POSITION_KEY)
        action = torch.randint(
            self.n_actions, pos.shape[:-1], generator=self.generator, device=pos.device
        )
        return self._write(tensordict, action)


class RelayPolicy(_ScriptedPolicy):
    """Chains of relay UAVs from the BS to the landmarks, flown out, held, flown home.

    Allocation (recomputed each step from the state, so it needs no memory):

    - landmarks are served nearest to the BS first; landmark ``l`` at distance ``D_l`` needs
      a chain of ``k_l = ceil(D_l / (spacing * range))`` UAVs, placed at ``j / k_l`` of the
      way for ``j = 1..k_l`` (the last one on the landmark), so consecutive UAVs, and the
      first one and the BS, are less than ``spacing * range`` apart: linked (``range``: the
      link model's :meth:`~uav_marl.envs.links.LinkModel.chain_range`, the spacing below
      which a straight chain of the swarm's UAVs keeps its links: ``l_wave`` under the unit
      disc, shorter under ``sinr``'s interference, half of it at activity 0.5; the other
      chain and the UAVs at the BS may still cut a link there);
    - the unvisited landmarks are served in that order while their chains fit in the swarm;
      a landmark whose chain would not fit waits until a served one is visited and frees
      its UAVs;
    - chains occupy consecutive UAV indices (modulo ``n``) in service order, from an offset
      that counts every landmark visited before the first unvisited one, so a chain keeps
      its UAVs while the landmarks before it are visited;
    - every other UAV (all of them, once every landmark is visited) flies to the BS.

    In the air (``env.dims=3``; :func:`relay_plan`): under ``a2g`` without interference
    (:func:`uses_altitude`) one hub (UAV 0) shared by every chain flies high, at the
    altitude where the BS's link reaches farthest (:func:`first_hop`: 2.65 units in urban),
    at most 0.9 of that reach out, and the chains low from it, at the altitude of the
    widest footprint (``visit_radius tan(42.44 deg)`` in urban), spaced at ``spacing`` times
    the UAV-UAV range (free space at any altitude; :func:`air_tree_allocation`); otherwise
    (the unit disc, ``sinr``, interference) the chains fly at the one altitude whose straight
    chain keeps its links at the widest spacing (:func:`relay_altitudes`) and the last UAV
    comes down to the footprint's altitude over its landmark. The UAVs at home sit at
    ``z_min``; the controller below picks among the three axes (5 up, 6 down).

    Under the same thrust along the same line the UAVs of a chain move together, the nearer
    stopping first, so the chain stays linked on the way out and back. (Without any velocity
    decay, ``velocity_decay = 1``, the braking rule lets a chain stretch past ``l_wave`` for
    a few steps.)

    Controller: per UAV the point it would coast to with no more thrust is
    ``p + v * dt * velocity_decay / (1 - velocity_decay)`` (the geometric sum of the decaying
    velocity; braking distance ``v |v| / (2 accel)`` when ``velocity_decay = 1``). The UAV
    thrusts along the axis on which that point misses the target most, toward the target,
    and hovers (action 0) when it misses by less than half of what one step of thrust moves
    it (``accel * dt^2 / (1 - velocity_decay)``): bang-bang control that respects ``accel``,
    ``velocity_decay`` and ``dt`` and settles on its target.

    Args:
        env: the ``UavSwarmEnv`` (or a ``TransformedEnv`` over one): its link model's
            ``chain_range``, ``accel``, ``velocity_decay``, ``dt`` and ``n_uavs``.
        spacing: chain spacing as a fraction of the chain range, in (0, 1): links need a
            distance below it. Default 0.9.
        assignment: ``"index"`` (chains on consecutive UAV indices, the score's relay) or
            ``"matching"`` (the same slots to the UAVs by minimum-cost matching of their
            positions, :mod:`~uav_marl.envs.assignment`; the plane, at most 8 UAVs; a teacher
            option, ``warm_start.teacher_kwargs.assignment``).
    """

    def __init__(self, env, spacing: float = RELAY_SPACING, assignment: str = "index"):
        super().__init__(env, [POSITION_KEY, VELOCITY_KEY, "landmark_position", "landmark_visited"])
        check_range(
            "spacing (a fraction of the chain range)", spacing, 0, 1, low_open=True, high_open=True
        )
        if assignment not in ASSIGNMENTS:
            raise ValueError(f"assignment must be one of {ASSIGNMENTS}, got {assignment!r}")
        swarm = _swarm(env)
        if assignment == "matching" and (swarm.dims != 2 or swarm.n_uavs > MATCHING_MAX_UAVS):
            raise ValueError(
                f"assignment='matching' matches 1..{MATCHING_MAX_UAVS} UAVs to the relay's "
                f"slots in the plane (env.dims=2), got n={swarm.n_uavs}, dims={swarm.dims}"
            )
        self.assignment = assignment
        self.plan = relay_plan(swarm, spacing)
        self.link_length, self.altitudes, self.first_hop = self.plan
        self.accel, self.decay, self.dt = swarm.accel, swarm.velocity_decay, swarm.dt
        # Half of what one step of thrust moves the coasting point (without decay: the step).
        coast_gain = 1.0 / (1.0 - self.decay) if self.decay < 1.0 else 1.0
        self.deadband = 0.5 * self.accel * self.dt**2 * coast_gain

    def targets(
        self, tensordict: TensorDictBase, allocation: RelayAllocation | None = None
    ) -> torch.Tensor:
        """Where each UAV should be now: ``[*B, n, D]`` (the BS is the origin), from
        ``allocation`` when it is known already (:meth:`allocation` of the same state)."""
        if allocation is None:
            allocation = self.allocation(tensordict)
        landmarks = tensordict.get("landmark_position")
        return slots_of(allocation, landmarks, self.altitudes, self.first_hop)

    def allocation(self, tensordict: TensorDictBase) -> RelayAllocation:
        """Which chain each UAV belongs to now, and where in it (:func:`relay_allocation`; in
        the plane's terms: the chains' altitudes are not part of it). With
        ``assignment="matching"`` the slots go to the UAVs by minimum-cost matching of their
        positions (:func:`~uav_marl.envs.assignment.matched_allocation`), not by index (a state
        without positions, as fresh layouts are drawn, gets the index order: the same slots)."""
        landmarks = tensordict.get("landmark_position")
        positions = tensordict.get(POSITION_KEY)
        allocation = relay_allocation(
            landmarks,
            tensordict.get("landmark_visited"),
            self.n_uavs,
            self.link_length,
            self.first_hop,
            positions,
        )
        if self.assignment == "matching" and positions is not None:  # none: the index order
            allocation = matched_allocation(allocation, positions, allocation.weight @ landmarks)
        return allocation

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        return self.act(tensordict)

    def act(
        self, tensordict: TensorDictBase, allocation: RelayAllocation | None = None
    ) -> TensorDictBase:
        """:meth:`forward`, with the state's ``allocation`` when the caller has it already (a
        teacher labelling both: computed once)."""
        pos = tensordict.get(POSITION_KEY)
        vel = tensordict.get(VELOCITY_KEY)
        if self.decay < 1.0:
            coast = vel * (self.dt * self.decay / (1.0 - self.decay))
        else:
            coast = vel * vel.abs() / (2 * self.accel)
        miss = self.targets(tensordict, allocation) - (pos + coast)  # [*B, n, D]
        axis = miss.abs().argmax(-1, keepdim=True)  # 0: x, 1: y (2: z in the air)
        along = miss.gather(-1, axis).squeeze(-1)
        # MPE order: 1 +x, 2 -x, 3 +y, 4 -y (then 5 +z, 6 -z).
        action = 1 + 2 * axis.squeeze(-1) + (along < 0).long()
        action = torch.where(along.abs() < self.deadband, 0, action)
        return self._write(tensordict, action)


class ScoutPolicy(RelayPolicy):
    """A lone scout: UAV 0 flies to the open landmarks one at a time, nearest to the BS first
    (in the air at the relay's visiting altitude), and home once every one is visited; the
    others hover at the BS. No chain keeps it linked: what pure-RL MAT learned on
    ``quick3d`` (docs/three_d.md), a reference for what the reward pays without the links.
    The relay's controller flies it."""

    def allocation(self, tensordict: TensorDictBase) -> RelayAllocation:
        landmarks = tensordict.get("landmark_position")  # [*B, m, 2]
        visited = tensordict.get("landmark_visited")  # [*B, m]
        dist = landmarks.norm(dim=-1).masked_fill(visited, torch.inf)
        target = dist.argmin(-1)  # [*B]: the nearest open landmark
        weight = landmarks.new_zeros(*visited.shape[:-1], self.n_uavs, visited.shape[-1])
        open_left = ~visited.all(-1, keepdim=True)  # [*B, 1]
        weight[..., 0, :] = torch.nn.functional.one_hot(target, visited.shape[-1]) * open_left
        last = weight.sum(-1) > 0
        return RelayAllocation(weight, last, torch.zeros_like(last))


__all__ = [
    "AirSlotGeometry",
    "FirstHop",
    "RandomPolicy",
    "RelayAllocation",
    "RelayAltitudes",
    "RelayPlan",
    "RelayPolicy",
    "ScoutPolicy",
    "StayPolicy",
    "air_pair_count",
    "air_pair_index",
    "air_place_count",
    "air_slot_geometry",
    "air_tree_allocation",
    "allocation_classes",
    "allocation_fractions",
    "bs_reach",
    "first_hop",
    "hub_candidate_count",
    "relay_allocation",
    "relay_altitudes",
    "relay_plan",
    "relay_slots",
    "slots_of",
    "uses_altitude",
]


# The scripted policies by name (``uav-marl-eval policy=<name>``), and the two that set the
# score's scale: 0 is hovering at the BS (``stay``), 1 is the scripted relay (``relay``).
SCRIPTED_POLICIES = {
    "stay": StayPolicy,
    "random": RandomPolicy,
    "relay": RelayPolicy,
    "scout": ScoutPolicy,
}
REFERENCES = ("stay", "relay")
