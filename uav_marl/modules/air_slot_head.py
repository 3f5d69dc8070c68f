"""A slot head in the air: each UAV works out, from the paper's observation, its place in the
air relay's tree (one high hub shared by every chain, the chains low from it; issue 51), and
the policy acts on the slot that place puts it at.

The plane's :class:`~uav_marl.modules.SlotHead` names a landmark and a fraction of its
distance from the BS; in the air a chain hangs off the hub, whose place is a choice of its
own, so the head here makes two choices per UAV from its observation ``[*B, n, O]``:

- its **place** among ``P = 2 + m n (n - 1) / 2`` (the env side's
  ``air_place_count``): 0 home (the BS at the home altitude), 1 the hub, ``2 + j Q + p`` a member
  of landmark ``j``'s chain at step ``s`` of a chain of ``k`` UAVs (``p = k (k - 1) / 2 + s``,
  ``Q = n (n - 1) / 2``);
- the **hub**'s place among ``H = m + 26`` candidates (the env side's
  ``hub_candidate_count``): where UAV 0 is now (every UAV observes it: its own position, or its
  own plus UAV 0's relative position) pulled within the hub's reach of the BS, toward each
  landmark, toward 24 bearings, the BS.

Given both, the slot is exact arithmetic on the observation's numbers and the relay's
geometry (the env side's ``AirSlotGeometry``, in observation units here; the module imports
no env code):
a member of landmark ``j``'s chain at step ``s`` of ``k`` is ``scale (gap + s L)`` along the
line from its origin (the hub, or the BS for a landmark within ``direct``) to the landmark,
``scale = min(1, span / (gap + (k - 1) L))``, at the chains' altitude. The actor sees
``[*B, n, O + 3]``: the observation and the slot relative to the UAV, no gradient through
it. The teacher's label is one long per UAV, ``place H + hub``
(:class:`~uav_marl.training.teaching.TeacherLabels`).
"""

from __future__ import annotations

import torch
from torch import nn

from uav_marl.modules.slot_head import AppendsSlot, slot_mlp

DIMS = 3
# The numbers of the air relay's geometry, in this order (the env side's
# ``uav_marl.envs.heuristics.AirSlotGeometry``; the module knows no env).
GEOMETRY_FIELDS = ("reach", "gap", "direct", "hub_altitude", "link_length", "low", "home")


class AirSlotHead(AppendsSlot):
    """The air relay's place of each UAV from its own observation (module docstring).

    Args:
        obs_dim: O, the observation's width (the paper's observation in the air, one-hot id
            included).
        n_agents, n_landmarks: n, m.
        geometry: the air relay's numbers, env units, in :data:`GEOMETRY_FIELDS`' order
            (:func:`~uav_marl.envs.heuristics.air_slot_geometry` gives them).
        position_scale: what the observation divides positions by (1: world units).
        num_cells, depth: the MLP's hidden width and layers (as :class:`SlotHead`'s).
        n_directions: the hub's bearings (the relay's ``HUB_DIRECTIONS``, 24).
        device: where the parameters live.
    """

    kind = "choice"

    def __init__(
        self,
        obs_dim: int,
        n_agents: int,
        n_landmarks: int,
        geometry,
        position_scale: float = 1.0,
        *,
        num_cells: int = 256,
        depth: int = 3,
        n_directions: int = 24,
        device=None,
    ):
        super().__init__()
        n, m, d = n_agents, n_landmarks, DIMS
        if n < 2:
            raise ValueError(f"a slot head in the air needs env.n_uavs >= 2 (a hub), got {n}")
        self.others_start = 2 * d + (d + 1) * m
        self.id_start = self.others_start + 2 * d * (n - 1)
        if obs_dim < self.id_start + n:
            raise ValueError(
                f"a slot head in the air reads UAV 0's position and the one-hot id of {n} UAVs "
                f"(features up to {self.id_start + n}), but the observation has {obs_dim} "
                "(env.agent_id=true)"
            )
        self.obs_dim, self.n_agents, self.n_landmarks, self.dims = obs_dim, n, m, d
        if len(geometry) != len(GEOMETRY_FIELDS):
            raise ValueError(f"geometry needs {GEOMETRY_FIELDS}, got {len(geometry)} numbers")
        # Home, the hub, and m landmarks x (step, length) pairs; the hub's candidates: where
        # UAV 0 is, toward each landmark, n_directions bearings, the BS.
        self.n_places = 2 + m * (n * (n - 1) // 2)
        self.n_hubs = 1 + m + n_directions + 1
        self.n_classes = self.n_places * self.n_hubs  # the label: place H + hub
        numbers = torch.tensor(list(geometry), dtype=torch.float32) / position_scale
        self.register_buffer("geometry", numbers)  # AirSlotGeometry's order, obs units
        # Each member place's (step, chain length), [Q]: p = k (k - 1) / 2 + s.
        pairs = [(s, k) for k in range(1, n) for s in range(k)]
        self.register_buffer("steps", torch.tensor([s for s, _ in pairs], dtype=torch.float32))
        self.register_buffer("chains", torch.tensor([k for _, k in pairs], dtype=torch.float32))
        angle = torch.arange(n_directions, dtype=torch.float32) * (2 * torch.pi / n_directions)
        self.register_buffer("bearings", torch.stack([angle.cos(), angle.sin()], -1))
        self.net = slot_mlp(obs_dim, num_cells, depth, self.n_places + self.n_hubs)
        self.to(device)

    def _numbers(self):
        return self.geometry.unbind()  # reach, gap, direct, hub_altitude, link_length, low, home

    def hub_candidates(
        self, obs: torch.Tensor, landmarks: torch.Tensor | None = None
    ) -> torch.Tensor:
        """The hub's candidate places ``[*B, n, H, 2]`` (observation units, env order) each UAV
        reads off its observation (``landmarks``: :meth:`landmarks` of it, if known)."""
        d = self.dims
        reach = self._numbers()[0]
        own = obs[..., d : 2 * d]
        is_zero = obs[..., self.id_start : self.id_start + 1]  # the one-hot id's first entry
        uav0 = own + (1 - is_zero) * obs[..., self.others_start : self.others_start + d]
        now = uav0[..., :2]
        now = now * (reach / now.norm(dim=-1, keepdim=True).clamp(min=reach))
        if landmarks is None:
            landmarks = self.landmarks(obs)  # [*B, n, m, 2]
        dist = landmarks.norm(dim=-1, keepdim=True)
        toward = landmarks / dist.clamp(min=1e-9) * dist.clamp(max=reach)
        around = (reach * self.bearings).expand(*obs.shape[:-1], -1, -1)
        bs = torch.zeros_like(now).unsqueeze(-2)
        return torch.cat([now.unsqueeze(-2), toward, around, bs], dim=-2)

    def landmarks(self, obs: torch.Tensor) -> torch.Tensor:
        """Where the landmarks are, ``[*B, n, m, 2]`` (observation units, horizontal)."""
        d, m = self.dims, self.n_landmarks
        own = obs[..., d : 2 * d]
        rel = obs[..., 2 * d : 2 * d + d * m].unflatten(-1, (m, d))
        return (rel + own.unsqueeze(-2))[..., :2]

    def place_slots(self, landmarks: torch.Tensor, hub: torch.Tensor) -> torch.Tensor:
        """Every place's slot ``[*B, n, P, 3]`` (observation units, absolute) for the
        landmarks at ``landmarks [*B, n, m, 2]`` (:meth:`landmarks`) and the hub at ``hub
        [*B, n, 2]``."""
        reach, gap, direct, hub_z, length, low, home = self._numbers()
        is_direct = landmarks.norm(dim=-1, keepdim=True) <= direct  # [*B, n, m, 1]
        origin = torch.where(is_direct, 0.0, hub.unsqueeze(-2))  # [*B, n, m, 2]
        line = landmarks - origin
        span = line.norm(dim=-1, keepdim=True)  # [*B, n, m, 1]
        room = gap + (self.chains - 1) * length  # [Q]
        scale = (span / room).clamp(max=1.0)  # [*B, n, m, Q]
        along = torch.where(is_direct, span, scale * (gap + self.steps * length))
        fraction = torch.where(span > 1e-9, along / span.clamp(min=1e-9), 1.0)
        member = origin.unsqueeze(-2) + fraction.unsqueeze(-1) * line.unsqueeze(-2)
        member = member.flatten(-3, -2)  # [*B, n, m Q, 2]
        flat = torch.cat([torch.zeros_like(hub).unsqueeze(-2), hub.unsqueeze(-2), member], -2)
        z = torch.full_like(flat[..., :1], float(low))
        z[..., 0, :] = home
        z[..., 1, :] = hub_z
        return torch.cat([flat, z], dim=-1)

    def rebuild(self, obs: torch.Tensor, place: torch.Tensor, hub: torch.Tensor) -> torch.Tensor:
        """The slot relative to the UAV ``[*B, n, 3]`` (observation units) of its ``place``
        and the ``hub`` candidate, both ``[*B, n]`` long."""
        landmarks = self.landmarks(obs)
        candidates = self.hub_candidates(obs, landmarks)
        at = candidates.gather(-2, hub.view(*hub.shape, 1, 1).expand(*hub.shape, 1, 2))
        slots = self.place_slots(landmarks, at.squeeze(-2))
        slot = slots.gather(-2, place.view(*place.shape, 1, 1).expand(*place.shape, 1, 3))
        return slot.squeeze(-2) - obs[..., self.dims : 2 * self.dims]

    def split(self, label: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """A teacher's label ``place H + hub`` ``[*B, n]`` -> ``(place, hub)``."""
        return label // self.n_hubs, label % self.n_hubs

    def predict(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The logits of the place ``[*B, n, P]`` and of the hub ``[*B, n, H]``."""
        out = self.net(obs)
        return out[..., : self.n_places], out[..., self.n_places :]

    def slot(self, obs: torch.Tensor) -> torch.Tensor:
        """The predicted slot relative to the UAV ``[*B, n, 3]`` (observation units)."""
        place, hub = self.predict(obs)
        return self.rebuild(obs, place.argmax(-1), hub.argmax(-1))

    def loss(
        self, obs: torch.Tensor, target_class: torch.Tensor, target_slot: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(loss, hit, error)`` per UAV ``[*B, n]`` against the teacher's labels
        ``place H + hub`` ``[*B, n]`` and slots ``[*B, n, 3]`` (observation units, relative):
        the two choices' cross-entropies summed; ``hit``: the place is right and the rebuilt
        slot within 1e-3 observation units of the teacher's (a wrong hub that moves no slot,
        a UAV at home's or a direct chain's, still hits); ``error``: the rebuilt slot's
        distance from the teacher's, no gradient."""
        place_logits, hub_logits = self.predict(obs)
        place, hub = self.split(target_class)
        ce = nn.functional.cross_entropy
        loss = ce(place_logits.flatten(0, -2), place.flatten(), reduction="none") + ce(
            hub_logits.flatten(0, -2), hub.flatten(), reduction="none"
        )
        with torch.no_grad():
            chosen = place_logits.argmax(-1)
            slot = self.rebuild(obs, chosen, hub_logits.argmax(-1))
            error = (slot - target_slot).norm(dim=-1)
        hit = (chosen == place) & (error < 1e-3)
        return loss.view(place.shape), hit, error


__all__ = ["AirSlotHead"]
