"""A slot head: each UAV works out, from its own observation, where in the swarm's chains it
belongs, and the policy acts on that place (an adaptation module in front of the actor).

The head reads the paper's observation ``[*B, n, O]`` alone and appends its prediction of the
UAV's *slot* relative to the UAV, ``[*B, n, D]`` (D = 2), so the actor behind it sees
``[*B, n, O + D]``. At training time a teacher's allocation supervises it (an auxiliary loss,
:meth:`SlotHead.loss`); at run time nothing but the observation is read. Two kinds:

- ``"choice"``: the slot posed as a choice of ``C = 1 + m F`` classes, 0 home (the BS) or
  ``1 + j F + f``: a place in landmark ``j``'s chain at the fraction ``fractions[f]`` of the
  way from the BS (the relay's allocation: one non-zero weight per UAV, the hop fraction
  ``(rank + 1) / chain``). Given the class the slot is exact arithmetic on the observation's
  own numbers, ``w . rel_landmarks - (1 - sum w) own_position``, so the head is as precise as
  the observation wherever its choice is right;
- ``"coordinate"``: a regression of the slot's coordinates (the baseline the choice beats).

The actor's input is the prediction with no gradient through it (the argmax of a choice has
none anyway): the head learns from its own loss, the actor from PPO and the teacher's
actions. The observation's layout is the env's (own velocity ``D``, own position ``D``,
landmarks relative to the UAV ``D m``, landmark-major, then the rest), given here by ``n``,
``m`` and ``D`` only: the module knows no env.
"""

from __future__ import annotations

import torch
from torch import nn

SLOT_KINDS = ("choice", "coordinate")
# What the head's MLP reads off the observation: all of it, or the allocation's own arguments
# (each landmark where it is, own position + its relative position; the visited flags; the
# UAV's one-hot id), exact arithmetic on the observation's numbers.
SLOT_INPUTS = ("observation", "geometry")


def slot_mlp(width: int, num_cells: int, depth: int, out: int) -> nn.Sequential:
    """A slot head's MLP: LayerNorm of the input, ``depth`` layers of ``num_cells`` (Linear,
    LayerNorm, tanh), then a Linear to ``out``."""
    layers: list[nn.Module] = [nn.LayerNorm(width)]
    for _ in range(depth):
        layers += [nn.Linear(width, num_cells), nn.LayerNorm(num_cells), nn.Tanh()]
        width = num_cells
    layers.append(nn.Linear(width, out))
    return nn.Sequential(*layers)


class AppendsSlot(nn.Module):
    """What every slot head shares: it appends its predicted slot ``[*B, n, D]``
    (:meth:`slot`, a subclass's) to the observation ``[*B, n, O]``, with no gradient through
    the slot (the head learns from its own ``loss``); ``out_dim`` is ``O + D``. Subclasses
    set ``obs_dim`` and ``dims``."""

    is_slot_head = True  # what find_slot_head looks for
    obs_dim: int
    dims: int

    @property
    def out_dim(self) -> int:
        """The actor's input width: O + D."""
        return self.obs_dim + self.dims

    def slot(self, obs: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """``[*B, n, O]`` -> ``[*B, n, O + D]``: the observation and its predicted slot (no
        gradient through the slot: the head learns from its ``loss``)."""
        with torch.no_grad():
            slot = self.slot(obs)
        return torch.cat([obs, slot], dim=-1)


class SlotHead(AppendsSlot):
    """The slot of each UAV from its own observation (see the module docstring).

    Args:
        obs_dim: O, the observation's width (the paper's observation).
        n_landmarks: m.
        fractions: ``[F]`` the chain fractions a choice can name (ascending; the env side's
            ``allocation_fractions(n)``); unused by ``"coordinate"`` but kept for its shape.
        kind: ``"choice"`` or ``"coordinate"``.
        num_cells, depth: the MLP's hidden width and layers (LayerNorm and tanh in each;
            shared across UAVs, which tell themselves apart by the observation's one-hot id).
        inputs: what the MLP reads (:data:`SLOT_INPUTS`): ``"observation"``, all ``O``
            features; ``"geometry"``, the allocation's own arguments read off it, ``[*B, n,
            D m + m + n]``: each landmark where it is (own position plus its relative
            position), the visited flags and the one-hot id (``n_agents`` needed: the id's
            place in the layout). Either way the policy's input is the observation alone.
        n_agents: n, for ``inputs="geometry"``.
        dims: D, 2 (the plane).
        device: where the parameters live.
    """

    def __init__(
        self,
        obs_dim: int,
        n_landmarks: int,
        fractions: torch.Tensor,
        *,
        kind: str = "choice",
        num_cells: int = 256,
        depth: int = 3,
        inputs: str = "observation",
        n_agents: int | None = None,
        dims: int = 2,
        device=None,
    ):
        super().__init__()
        if kind not in SLOT_KINDS:
            raise ValueError(f"model.slot_head must be 'none' or one of {SLOT_KINDS}, got {kind!r}")
        if inputs not in SLOT_INPUTS:
            raise ValueError(f"model.slot_inputs must be one of {SLOT_INPUTS}, got {inputs!r}")
        if dims != 2:
            raise ValueError(
                f"SlotHead rebuilds a slot in the plane: dims must be 2, got {dims} (in the air "
                "the policy's slot head is an AirSlotHead)"
            )
        need = 2 * dims + (dims + 1) * n_landmarks
        if obs_dim < need:
            raise ValueError(
                f"model.slot_head needs an observation of at least {need} features "
                f"(own velocity, position, {n_landmarks} landmarks and their flags), got {obs_dim}"
            )
        self.obs_dim, self.n_landmarks, self.dims, self.kind = obs_dim, n_landmarks, dims, kind
        self.inputs = inputs
        width = obs_dim
        if inputs == "geometry":
            if n_agents is None:
                raise ValueError("model.slot_inputs=geometry needs n_agents (the id's place)")
            # The one-hot id follows the others' positions and velocities (2 D (n - 1)).
            self.id_start = need + 2 * dims * (n_agents - 1)
            if obs_dim < self.id_start + n_agents:
                raise ValueError(
                    f"model.slot_inputs=geometry reads the one-hot id of {n_agents} UAVs at "
                    f"features {self.id_start}..{self.id_start + n_agents - 1}, but the "
                    f"observation has {obs_dim} (env.agent_id=true)"
                )
            self.n_agents = n_agents
            width = dims * n_landmarks + n_landmarks + n_agents
        self.register_buffer("fractions", torch.as_tensor(fractions, dtype=torch.float32))
        self.n_classes = 1 + n_landmarks * self.fractions.numel()
        self.net = slot_mlp(width, num_cells, depth, self.n_classes if kind == "choice" else dims)
        self.to(device)

    def _geometry(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(own_position [*B, n, D], rel_landmarks [*B, n, m, D])`` read off ``obs``."""
        d, m = self.dims, self.n_landmarks
        own = obs[..., d : 2 * d]
        rel = obs[..., 2 * d : 2 * d + d * m].unflatten(-1, (m, d))
        return own, rel

    def rebuild(self, obs: torch.Tensor, choice: torch.Tensor) -> torch.Tensor:
        """The slot relative to the UAV ``[*B, n, D]`` (observation units) of a choice
        ``[*B, n]`` (long) or of class probabilities ``[*B, n, C]`` (the expected slot):
        ``w . rel_landmarks - (1 - sum w) own_position``."""
        if choice.dtype in (torch.int64, torch.int32):
            choice = nn.functional.one_hot(choice.long(), self.n_classes).to(obs.dtype)
        weight = (choice[..., 1:].unflatten(-1, (self.n_landmarks, -1)) * self.fractions).sum(-1)
        own, rel = self._geometry(obs)
        return (weight.unsqueeze(-1) * rel).sum(-2) - (1 - weight.sum(-1, keepdim=True)) * own

    def features(self, obs: torch.Tensor) -> torch.Tensor:
        """What the MLP reads: ``obs`` itself, or (``inputs="geometry"``) ``[*B, n, D m + m +
        n]``: the landmarks where they are, their flags, the one-hot id."""
        if self.inputs == "observation":
            return obs
        d, m = self.dims, self.n_landmarks
        own, rel = self._geometry(obs)
        flags = obs[..., 2 * d + d * m : 2 * d + (d + 1) * m]
        ids = obs[..., self.id_start : self.id_start + self.n_agents]
        return torch.cat([(rel + own.unsqueeze(-2)).flatten(-2), flags, ids], dim=-1)

    def predict(self, obs: torch.Tensor) -> torch.Tensor:
        """The head's raw output: class logits ``[*B, n, C]`` (choice) or the slot
        ``[*B, n, D]`` (coordinate; with ``inputs="geometry"`` the MLP places the slot where
        it is, and the UAV's own position is taken off it)."""
        out = self.net(self.features(obs))
        if self.kind == "coordinate" and self.inputs == "geometry":
            out = out - self._geometry(obs)[0]
        return out

    def slot(self, obs: torch.Tensor) -> torch.Tensor:
        """The predicted slot relative to the UAV ``[*B, n, D]`` (observation units)."""
        out = self.predict(obs)
        return self.rebuild(obs, out.argmax(-1)) if self.kind == "choice" else out

    def loss(
        self, obs: torch.Tensor, target_class: torch.Tensor, target_slot: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(loss, hit, error)`` per UAV ``[*B, n]`` against a teacher's allocation:
        ``target_class [*B, n]`` (long) and ``target_slot [*B, n, D]`` (observation units).
        The loss is the cross-entropy of the choice (``"choice"``) or the squared error of the
        slot (``"coordinate"``); ``hit``: the choice is right (for ``"coordinate"``: the
        class-free test, the slot within 1e-3 observation units); ``error``: the distance of
        the predicted slot from the target (observation units), no gradient."""
        out = self.predict(obs)
        if self.kind == "choice":
            loss = nn.functional.cross_entropy(
                out.flatten(0, -2), target_class.flatten(), reduction="none"
            ).view(target_class.shape)
            choice = out.detach().argmax(-1)
            hit = choice == target_class
            slot = self.rebuild(obs, choice)
        else:
            loss = (out - target_slot).pow(2).sum(-1)
            slot = out.detach()
            hit = None
        error = (slot - target_slot).norm(dim=-1).detach()
        if hit is None:
            hit = error < 1e-3
        return loss, hit, error


def find_slot_head(module: nn.Module) -> nn.Module | None:
    """The slot head inside a policy (:class:`SlotHead` or
    :class:`~uav_marl.modules.AirSlotHead`; None without one)."""
    return next((m for m in module.modules() if getattr(m, "is_slot_head", False)), None)


__all__ = ["SLOT_INPUTS", "SLOT_KINDS", "AppendsSlot", "SlotHead", "find_slot_head", "slot_mlp"]
