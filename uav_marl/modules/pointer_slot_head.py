"""A slot head with no weight tied to the swarm's size: the relay's choice (home, or landmark
``j``'s chain at a hop fraction) made by pointing at landmark tokens (issue 49, item 5).

:class:`~uav_marl.modules.SlotHead`'s choice reads the flat observation through an MLP whose
first layer has the width of ``n`` and ``m`` and whose last has ``1 + m F`` outputs, so it
runs on the swarm it was trained on only. Here the same classes (``0`` home, ``1 + j F + f``
landmark ``j`` at ``fractions[f]``; the same labels, the same exact rebuild of the slot) come
from tokens read off the paper's observation ``[*B, n, O]``:

- **self**: own velocity and position, and the UAV's place in the swarm's order read off its
  one-hot id, ``(i + 1/2) / n`` and ``1 / n`` (the relay allocates by index: consecutive
  indices a chain); ``2 D + 2`` features;
- **landmark j**: its position relative to the UAV, its visited flag, where it is (own
  position plus that) and its distance from the BS (the relay serves the nearest first);
  ``2 D + 2`` features;

each through a small MLP to ``E`` features; every landmark token gets the self token's
embedding added, then ``depth`` pre-norm Transformer layers attend among the landmark
tokens (which landmark is nearer, which are open: what decides whose chain a UAV joins), and
each token scores its own ``F`` fractions; home is scored from the self token and the
tokens' mean. The logits are laid out as ``SlotHead``'s (landmark-major), so the loss, the
hit and the slot's rebuild are its. The fractions are a buffer of the head
(``allocation_fractions(max_chain)``), the same at any ``n`` for a given longest chain, so
one state dict loads into a head of another ``n`` and ``m`` (:meth:`PointerSlotHead.set_swarm`).
The other UAVs are not read (the relay's allocation does not look at them); nor is anything
after the id (the time feature).
"""

from __future__ import annotations

import torch
from torch import nn

from uav_marl.modules.slot_head import SLOT_KINDS, SlotHead

POINTER = "pointer"
SLOT_HEADS = (*SLOT_KINDS, POINTER)  # every model.slot_head but "none"


def _token_mlp(width: int, embed: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Linear(width, embed), nn.LayerNorm(embed), nn.Tanh(), nn.Linear(embed, embed)
    )


class PointerSlotHead(SlotHead):
    """The relay's choice for each UAV from landmark tokens (see the module docstring).

    Args:
        n_agents, n_landmarks: n, m of the swarm whose observations it reads now (the layout;
            no weight depends on them).
        fractions: ``[F]`` the chain fractions a choice can name (ascending;
            ``allocation_fractions(max_chain)``).
        embed: E, each token's width.
        depth: Transformer layers among the landmark tokens (>= 0).
        heads: attention heads of each layer (E divisible by it).
        extra: features after the one-hot id (the time feature), skipped.
        dims: D, 2 (the plane).
        device: where the parameters live.
    """

    def __init__(
        self,
        n_agents: int,
        n_landmarks: int,
        fractions: torch.Tensor,
        *,
        embed: int = 128,
        depth: int = 2,
        heads: int = 4,
        extra: int = 0,
        dims: int = 2,
        device=None,
    ):
        nn.Module.__init__(self)
        if dims != 2:
            raise ValueError(
                f"model.slot_head=pointer rebuilds a slot in the plane: dims must be 2, got {dims}"
            )
        if embed % heads:
            raise ValueError(
                f"model.slot_cells ({embed}) must be divisible by the pointer head's {heads} "
                "attention heads"
            )
        if extra < 0:
            raise ValueError(f"extra (features after the id) must be >= 0, got {extra}")
        self.kind, self.inputs, self.dims, self.extra = "choice", POINTER, dims, extra
        self.register_buffer("fractions", torch.as_tensor(fractions, dtype=torch.float32))
        self.set_swarm(n_agents, n_landmarks)
        width = 2 * dims + 2
        self.own = _token_mlp(width, embed)
        self.landmark = _token_mlp(width, embed)
        self.mix = nn.TransformerEncoder(
            nn.TransformerEncoderLayer(
                embed, heads, 2 * embed, dropout=0.0, batch_first=True, norm_first=True
            ),
            depth,
            enable_nested_tensor=False,
        ) if depth else nn.Identity()  # fmt: skip
        self.norm = nn.LayerNorm(embed)
        self.score = nn.Linear(embed, self.fractions.numel())
        self.home = nn.Linear(embed, 1)
        self.to(device)

    def set_swarm(self, n_agents: int, n_landmarks: int) -> None:
        """Read observations of a swarm of ``n_agents`` UAVs and ``n_landmarks`` landmarks."""
        if n_agents < 1 or n_landmarks < 1:
            raise ValueError(
                f"a pointer slot head reads at least 1 UAV and 1 landmark, got n={n_agents}, "
                f"m={n_landmarks}"
            )
        d = self.dims
        self.n_agents, self.n_landmarks = n_agents, n_landmarks
        self.id_start = 2 * d + (d + 1) * n_landmarks + 2 * d * (n_agents - 1)
        self.obs_dim = self.id_start + n_agents + self.extra
        self.n_classes = 1 + n_landmarks * self.fractions.numel()

    def tokens(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(self [*B, n, 2D + 2], landmarks [*B, n, m, 2D + 2])`` read off ``obs``."""
        if obs.shape[-1] != self.obs_dim:
            raise ValueError(
                f"the pointer slot head reads observations of {self.obs_dim} features (n="
                f"{self.n_agents}, m={self.n_landmarks}, extra={self.extra}, one-hot id), got "
                f"{obs.shape[-1]}"
            )
        d, m, n = self.dims, self.n_landmarks, self.n_agents
        own, rel = self._geometry(obs)
        flags = obs[..., 2 * d + d * m : 2 * d + (d + 1) * m].unsqueeze(-1)
        index = obs[..., self.id_start : self.id_start + n].argmax(-1, keepdim=True)
        place = (index.to(obs.dtype) + 0.5) / n
        own_token = torch.cat([obs[..., : 2 * d], place, torch.full_like(place, 1 / n)], -1)
        where = rel + own.unsqueeze(-2)
        landmarks = torch.cat([rel, flags, where, where.norm(dim=-1, keepdim=True)], -1)
        return own_token, landmarks

    def predict(self, obs: torch.Tensor) -> torch.Tensor:
        """Class logits ``[*B, n, 1 + m F]`` (home, then landmark-major)."""
        own, landmarks = self.tokens(obs)
        lead = own.shape[:-1]
        e_self = self.own(own).reshape(-1, 1, self.score.in_features)
        e_land = self.landmark(landmarks).reshape(e_self.shape[0], self.n_landmarks, -1)
        x = self.norm(self.mix(e_land + e_self))  # [N, m, E]
        scores = self.score(x).flatten(-2)  # [N, m F], landmark-major
        home = self.home(self.norm(e_self.squeeze(-2) + x.mean(-2)))  # [N, 1]
        return torch.cat([home, scores], -1).reshape(*lead, self.n_classes)


__all__ = ["POINTER", "SLOT_HEADS", "PointerSlotHead"]
