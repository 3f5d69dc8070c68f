"""An entity encoder: each UAV's observation read as a set of entities, so that no weight is
tied to the number of UAVs or landmarks (issue 49; the VMAS / VACL style of actor input).

The paper's observation ``[*B, n, O]`` is flat and ordered (own velocity and position, each
landmark relative to the UAV with its visited flag, each other UAV's relative position and
velocity, the one-hot id, then the env's extras). Here it becomes tokens:

- **self**: own velocity, own position (the BS relative to the UAV is its negative) and the
  extras after the id (the time feature, a slot head's slot): ``2 D + extra`` features;
- **landmarks**: ``m`` tokens of (relative position, visited flag), ``D + 1`` features;
- **other UAVs**: ``n - 1`` tokens of (relative position, relative velocity), ``2 D``;

each kind through its own small MLP to ``E`` features, then the self token's embedding
*attends* over the landmark tokens and, separately, over the other UAVs' (one attention
pooling each, the self token the query). The output is ``[self, landmarks pooled, others
pooled]``, ``[*B, n, 3 E]``: invariant to the order of the landmarks and of the other UAVs in
the observation, and the same weights read a swarm of any ``n`` and ``m`` (a new encoder of
another ``n``, ``m`` loads this one's state dict). The one-hot id is not read (its width is
``n``): a policy behind this encoder tells UAVs apart by where they are, not by index.
"""

from __future__ import annotations

import torch
from torch import nn


def _token_mlp(width: int, embed: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Linear(width, embed), nn.LayerNorm(embed), nn.Tanh(), nn.Linear(embed, embed)
    )


class AttentionPool(nn.Module):
    """One query ``[N, E]`` attending over tokens ``[N, T, E]`` (scaled dot product, one head):
    ``[N, E]``; with no tokens (``T = 0``) zeros."""

    def __init__(self, embed: int):
        super().__init__()
        self.query, self.key, self.value = (nn.Linear(embed, embed) for _ in range(3))
        self.scale = embed**-0.5

    def forward(self, query: torch.Tensor, tokens: torch.Tensor) -> torch.Tensor:
        if tokens.shape[-2] == 0:
            return torch.zeros_like(query)
        scores = (self.key(tokens) @ self.query(query).unsqueeze(-1)).squeeze(-1) * self.scale
        weights = scores.softmax(-1)  # [N, T]
        return (weights.unsqueeze(-1) * self.value(tokens)).sum(-2)


class EntityEncoder(nn.Module):
    """The observation as entities (see the module docstring).

    Args:
        n_agents, n_landmarks: n, m of the swarm whose observations it reads now (the layout;
            no weight depends on them).
        dims: D, 2 in the plane, 3 in the air.
        agent_id: whether the observation carries the one-hot id (skipped, its width n).
        extra: the features after the id (the time feature, a slot), read into the self token.
        embed: E, each token's embedding width; the output is ``3 E``.
        device: where the parameters live.
    """

    def __init__(
        self,
        n_agents: int,
        n_landmarks: int,
        dims: int = 2,
        *,
        agent_id: bool = True,
        extra: int = 0,
        embed: int = 64,
        device=None,
    ):
        super().__init__()
        if n_agents < 1 or n_landmarks < 1:
            raise ValueError(
                f"an entity encoder reads at least 1 UAV and 1 landmark, got n={n_agents}, "
                f"m={n_landmarks}"
            )
        if extra < 0:
            raise ValueError(f"extra (features after the id) must be >= 0, got {extra}")
        self.dims, self.extra, self.embed, self.agent_id = dims, extra, embed, agent_id
        self.set_swarm(n_agents, n_landmarks)
        d = dims
        self.own = _token_mlp(2 * d + extra, embed)
        self.landmark = _token_mlp(d + 1, embed)
        self.other = _token_mlp(2 * d, embed)
        self.pool_landmarks = AttentionPool(embed)
        self.pool_others = AttentionPool(embed)
        self.to(device)

    def set_swarm(self, n_agents: int, n_landmarks: int) -> None:
        """Read observations of a swarm of ``n_agents`` UAVs and ``n_landmarks`` landmarks."""
        d = self.dims
        self.n_agents, self.n_landmarks = n_agents, n_landmarks
        self.obs_dim = (
            2 * d + (d + 1) * n_landmarks + 2 * d * (n_agents - 1)
            + (n_agents if self.agent_id else 0) + self.extra
        )  # fmt: skip

    @property
    def out_dim(self) -> int:
        """The width behind it: 3 E."""
        return 3 * self.embed

    def tokens(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(self [*B, n, 2D + extra], landmarks [*B, n, m, D + 1], others [*B, n, n - 1,
        2D])`` read off ``obs [*B, n, O]``."""
        if obs.shape[-1] != self.obs_dim:
            raise ValueError(
                f"the entity encoder reads observations of {self.obs_dim} features (n="
                f"{self.n_agents}, m={self.n_landmarks}, D={self.dims}, extra={self.extra}), "
                f"got {obs.shape[-1]}"
            )
        d, m, k = self.dims, self.n_landmarks, self.n_agents - 1
        at = 2 * d
        rel = obs[..., at : at + d * m].unflatten(-1, (m, d))
        flags = obs[..., at + d * m : at + (d + 1) * m].unsqueeze(-1)
        at += (d + 1) * m
        rel_pos = obs[..., at : at + d * k].unflatten(-1, (k, d))
        rel_vel = obs[..., at + d * k : at + 2 * d * k].unflatten(-1, (k, d))
        rest = obs[..., self.obs_dim - self.extra :]
        own = torch.cat([obs[..., : 2 * d], rest], dim=-1)
        return own, torch.cat([rel, flags], -1), torch.cat([rel_pos, rel_vel], -1)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """``[*B, n, O]`` -> ``[*B, n, 3 E]``."""
        own, landmarks, others = self.tokens(obs)
        lead = own.shape[:-1]
        e_self = self.own(own).reshape(-1, self.embed)
        e_land = self.landmark(landmarks).reshape(e_self.shape[0], -1, self.embed)
        e_other = self.other(others).reshape(e_self.shape[0], -1, self.embed)
        pooled = [self.pool_landmarks(e_self, e_land), self.pool_others(e_self, e_other)]
        return torch.cat([e_self, *pooled], dim=-1).reshape(*lead, self.out_dim)


class InputChain(nn.Sequential):
    """Actor inputs one after the other (a slot head, then an entity encoder); ``out_dim``:
    the last one's."""

    @property
    def out_dim(self) -> int:
        return self[-1].out_dim


__all__ = ["AttentionPool", "EntityEncoder", "InputChain"]
