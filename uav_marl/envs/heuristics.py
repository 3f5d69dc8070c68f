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
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from uav_marl.checks import check_range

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
    """The air relay's first hop (:func:`first_hop`; env units, horizontal distances): the
    UAV nearest the BS of every chain of two or more flies at ``altitude``, where the BS's
    link reaches farthest, at most ``reach`` from the BS; the next UAV, at the chain's
    altitude (:attr:`RelayAltitudes.chain`), at most ``gap`` beyond it; a landmark within
    ``direct`` of the BS is served by one UAV at the chain's altitude, linked to the BS itself.
    """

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
    two or more."""

    weight: torch.Tensor  # [*B, n, m]
    last: torch.Tensor  # [*B, n] bool
    first: torch.Tensor  # [*B, n] bool: the UAV nearest the BS of a chain of two or more


def relay_allocation(
    landmarks: torch.Tensor,
    visited: torch.Tensor,
    n: int,
    link_length: float,
    first_hop: FirstHop | None = None,
) -> RelayAllocation:
    """The scripted relay's allocation (:class:`RelayPolicy`): chains of
    ``ceil(D_l / link_length)`` UAVs to the open landmarks, nearest first, on consecutive
    indices; every other UAV at the BS (the origin). Each UAV has at most one non-zero weight,
    so its slot ``weight @ landmarks`` is exact.

    Args:
        landmarks: ``[*B, m, 2]``; visited: ``[*B, m]`` bool; n: the number of UAVs;
            link_length: the largest horizontal gap between neighbours of a chain (> 0).
        first_hop: the air relay's (:func:`first_hop`): a chain's first UAV high, at most
            ``reach`` out, the rest at most ``gap`` then ``link_length`` apart, spread
            evenly by one factor (``ceil`` of the same kind: the fewest UAVs that hold); a
            landmark within ``direct`` one UAV. None: ``ceil(D / link_length)`` UAVs evenly
            spaced, today's relay.
    """
    dist = landmarks.norm(dim=-1)  # [*B, m]
    order = dist.argsort(dim=-1)  # service order: nearest first
    dist = dist.gather(-1, order)
    open_ = ~visited.gather(-1, order)
    if first_hop is None:
        chain = torch.ceil(dist / link_length).clamp(min=1).long()  # k_l: [*B, m]
    else:  # 1 within direct reach, else the first hop and 1 + ceil(rest / link_length)
        rest = (dist - first_hop.reach - first_hop.gap).clamp(min=0.0)
        chain = torch.where(dist <= first_hop.direct, 1, 2 + torch.ceil(rest / link_length).long())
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
    if first_hop is None:
        fraction = (rank + 1).to(landmarks.dtype) / chain.unsqueeze(-2).to(landmarks.dtype)
    else:
        fraction = _air_fractions(
            rank, chain.unsqueeze(-2), dist.unsqueeze(-2), link_length, first_hop
        )
    sorted_weight = torch.where(member, fraction, 0.0)  # [*B, n, m] in service order
    # Back to the env's landmark order: column order[k] holds service position k.
    weight = torch.zeros_like(sorted_weight).scatter(
        -1, order.unsqueeze(-2).expand_as(sorted_weight), sorted_weight
    )
    last = (member & (rank + 1 == chain.unsqueeze(-2))).any(-1)
    first = (member & (rank == 0) & (chain.unsqueeze(-2) > 1)).any(-1)
    return RelayAllocation(weight, last, first)


def _air_fractions(rank, chain, dist, link_length: float, hop: FirstHop) -> torch.Tensor:
    """The air relay's hop fractions ``[*B, n, m]`` (of ``rank [*B, n, m]``, ``chain`` and
    ``dist`` ``[*B, 1, m]``): the first hop at ``min(reach, D)``, the others after it at gaps
    ``gap, link_length, ...`` scaled by one factor so that the last is over the landmark."""
    x0 = dist.clamp(max=hop.reach)
    span = hop.gap + (chain - 2).clamp(min=0).to(dist.dtype) * link_length
    scale = ((dist - x0) / span).clamp(max=1.0)
    out = x0 + scale * (hop.gap + (rank - 1).clamp(min=0).to(dist.dtype) * link_length)
    x = torch.where(chain == 1, dist, torch.where(rank == 0, x0, out))
    return x / dist.clamp(min=1e-9)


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
) -> torch.Tensor:
    """The scripted relay's slot of every UAV (:class:`RelayPolicy`'s allocation,
    :func:`relay_allocation`): ``weight @ landmarks``, the BS (the origin) for a UAV at home.

    Args:
        landmarks: ``[*B, m, 2]``; visited: ``[*B, m]`` bool; n: the number of UAVs;
            link_length: the largest horizontal gap between neighbours of a chain (> 0).
        altitudes: in the air, where the chains fly (:func:`relay_plan`); None in the plane.
        first_hop: the air relay's first hop (:func:`first_hop`), or None.

    Returns:
        ``[*B, n, 2]`` (``[*B, n, 3]`` with ``altitudes``): where each UAV should be now.
    """
    allocation = relay_allocation(landmarks, visited, n, link_length, first_hop)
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
    slots = allocation.weight @ landmarks  # [*B, n, 2]
    if altitudes is None:
        return slots
    height = torch.where(allocation.last, altitudes.visit, altitudes.chain)
    if first_hop is not None:
        height = torch.where(allocation.first, first_hop.altitude, height)
    z = torch.where((allocation.weight > 0).any(-1), height, altitudes.home).unsqueeze(-1)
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
    (``a2g``, no interference; issue 51): the first hop of every chain high where the BS
    hears farthest (:func:`first_hop`), the rest at the altitude of the widest footprint,
    spaced at ``spacing`` times the UAV-UAV range. In the air otherwise: every chain at one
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
    (:func:`uses_altitude`) the first UAV of every chain of two or more flies high, at the
    altitude where the BS's link reaches farthest (:func:`first_hop`: 2.65 units in urban),
    at most 0.9 of that reach out, and the rest of the chain low, at the altitude of the
    widest footprint (``visit_radius tan(42.44 deg)`` in urban), spaced at ``spacing`` times
    the UAV-UAV range (free space at any altitude); otherwise (the unit disc, ``sinr``,
    interference) the chains fly at the one altitude whose straight chain keeps its links at
    the widest spacing (:func:`relay_altitudes`) and the last UAV comes down to the
    footprint's altitude over its landmark. The UAVs at home sit at ``z_min``; the controller
    below picks among the three axes (5 up, 6 down).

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
    """

    def __init__(self, env, spacing: float = RELAY_SPACING):
        super().__init__(env, [POSITION_KEY, VELOCITY_KEY, "landmark_position", "landmark_visited"])
        check_range(
            "spacing (a fraction of the chain range)", spacing, 0, 1, low_open=True, high_open=True
        )
        swarm = _swarm(env)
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
        the plane's terms: the chains' altitudes are not part of it)."""
        return relay_allocation(
            tensordict.get("landmark_position"),
            tensordict.get("landmark_visited"),
            self.n_uavs,
            self.link_length,
            self.first_hop,
        )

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


__all__ = [
    "FirstHop",
    "RandomPolicy",
    "RelayAllocation",
    "RelayAltitudes",
    "RelayPlan",
    "RelayPolicy",
    "StayPolicy",
    "allocation_classes",
    "allocation_fractions",
    "bs_reach",
    "first_hop",
    "relay_allocation",
    "relay_altitudes",
    "relay_plan",
    "relay_slots",
    "slots_of",
    "uses_altitude",
]


# The scripted policies by name (``uav-marl-eval policy=<name>``), and the two that set the
# score's scale: 0 is hovering at the BS (``stay``), 1 is the scripted relay (``relay``).
SCRIPTED_POLICIES = {"stay": StayPolicy, "random": RandomPolicy, "relay": RelayPolicy}
REFERENCES = ("stay", "relay")
