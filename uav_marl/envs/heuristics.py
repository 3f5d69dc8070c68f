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


def relay_slots(
    landmarks: torch.Tensor,
    visited: torch.Tensor,
    n: int,
    link_length: float,
    altitudes: RelayAltitudes | None = None,
) -> torch.Tensor:
    """The scripted relay's slot of every UAV (:class:`RelayPolicy`'s allocation): chains of
    ``ceil(D_l / link_length)`` UAVs to the open landmarks, nearest first, on consecutive
    indices; every other UAV at the BS (the origin).

    Args:
        landmarks: ``[*B, m, 2]``; visited: ``[*B, m]`` bool; n: the number of UAVs;
            link_length: the largest horizontal gap between neighbours of a chain (> 0).
        altitudes: in the air, where the chains fly (:func:`relay_altitudes`); None in
            the plane.

    Returns:
        ``[*B, n, 2]`` (``[*B, n, 3]`` with ``altitudes``): where each UAV should be now.
    """
    dist = landmarks.norm(dim=-1)  # [*B, m]
    order = dist.argsort(dim=-1)  # service order: nearest first
    dist = dist.gather(-1, order)
    sorted_lm = landmarks.gather(-2, order.unsqueeze(-1).expand_as(landmarks))
    open_ = ~visited.gather(-1, order)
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
    weight = torch.where(member, fraction, 0.0)  # [*B, n, m]
    slots = weight @ sorted_lm  # [*B, n, 2]
    if altitudes is None:
        return slots
    last = member & (rank + 1 == chain.unsqueeze(-2))  # over its landmark
    height = torch.where(last, altitudes.visit, torch.where(member, altitudes.chain, 0.0))
    home = ~member.any(-1, keepdim=True)
    z = torch.where(home, altitudes.home, height.sum(-1, keepdim=True))
    return torch.cat([slots, z], dim=-1)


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

    In the air (``env.dims=3``, :func:`relay_altitudes`) the chains fly at the altitude whose
    straight chain keeps its links at the widest spacing (under ``a2g`` high, where the BS
    sees its first UAV steeply: 2.65 units in urban), the spacing is that chain range's, the
    last UAV of each chain comes down to the altitude of the widest footprint over its
    landmark (``a2g`` urban: ``visit_radius tan(42.44 deg)``), and the UAVs at home sit at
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
    """

    def __init__(self, env, spacing: float = RELAY_SPACING):
        super().__init__(env, [POSITION_KEY, VELOCITY_KEY, "landmark_position", "landmark_visited"])
        check_range(
            "spacing (a fraction of the chain range)", spacing, 0, 1, low_open=True, high_open=True
        )
        swarm = _swarm(env)
        self.altitudes = relay_altitudes(swarm) if swarm.dims == 3 else None
        chain_altitude = 0.0 if self.altitudes is None else self.altitudes.chain
        self.link_length = relay_link_length(
            swarm.link, swarm.n_uavs, spacing, "the relay", chain_altitude
        )
        self.accel, self.decay, self.dt = swarm.accel, swarm.velocity_decay, swarm.dt
        # Half of what one step of thrust moves the coasting point (without decay: the step).
        coast_gain = 1.0 / (1.0 - self.decay) if self.decay < 1.0 else 1.0
        self.deadband = 0.5 * self.accel * self.dt**2 * coast_gain

    def targets(self, tensordict: TensorDictBase) -> torch.Tensor:
        """Where each UAV should be now: ``[*B, n, D]`` (the BS is the origin)."""
        return relay_slots(
            tensordict.get("landmark_position"),
            tensordict.get("landmark_visited"),
            self.n_uavs,
            self.link_length,
            self.altitudes,
        )

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        pos = tensordict.get(POSITION_KEY)
        vel = tensordict.get(VELOCITY_KEY)
        if self.decay < 1.0:
            coast = vel * (self.dt * self.decay / (1.0 - self.decay))
        else:
            coast = vel * vel.abs() / (2 * self.accel)
        miss = self.targets(tensordict) - (pos + coast)  # [*B, n, D]
        axis = miss.abs().argmax(-1, keepdim=True)  # 0: x, 1: y (2: z in the air)
        along = miss.gather(-1, axis).squeeze(-1)
        # MPE order: 1 +x, 2 -x, 3 +y, 4 -y (then 5 +z, 6 -z).
        action = 1 + 2 * axis.squeeze(-1) + (along < 0).long()
        action = torch.where(along.abs() < self.deadband, 0, action)
        return self._write(tensordict, action)


__all__ = [
    "RandomPolicy",
    "RelayAltitudes",
    "RelayPolicy",
    "StayPolicy",
    "relay_altitudes",
    "relay_slots",
]


# The scripted policies by name (``uav-marl-eval policy=<name>``), and the two that set the
# score's scale: 0 is hovering at the BS (``stay``), 1 is the scripted relay (``relay``).
SCRIPTED_POLICIES = {"stay": StayPolicy, "random": RandomPolicy, "relay": RelayPolicy}
REFERENCES = ("stay", "relay")
