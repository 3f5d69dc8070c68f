"""MAPPO's actor network behind the interface that :class:`~uav_marl.modules.MATActor` drives.

An ablation (``model.actor=mlp``, issue 28): MAT's objective, sampling and plumbing
(``MATActor``, ``MATPPOLoss``) with MAPPO's decentralised actor network in the transformer's
place, so that a run tells the network's share of a difference from the rest of the learner's.
Each UAV's logits ``[*B, n, A]`` come from its own observation through a shared MLP
(:func:`~uav_marl.modules.multi_agent_mlp`, LayerNorms and orthogonal init as MAPPO's,
0.01 on the logits); no UAV sees another's observation or action.
"""

from __future__ import annotations

import torch
from torch import nn

from uav_marl.modules.mlp import ACTIVATIONS, HIDDEN_GAINS, multi_agent_mlp
from uav_marl.modules.transformer import draw_actions, orthogonal_linear


class DecentralisedMLPCore(nn.Module):
    """``encode`` / ``decode`` / ``sample`` of :class:`~uav_marl.modules.MultiAgentTransformer`
    over a decentralised MLP policy.

    Args:
        obs_dim, n_actions, n_agents: O, A and n.
        num_cells, depth: the MLP's hidden width and layers (MAPPO's 2 x 64 by default; the
            project's paper_mpe runs use 128).
        activation: ``relu`` (MAPPO's), ``tanh`` or ``gelu`` (MAT's).
        norm_after_activation: each hidden layer as Linear -> activation -> LayerNorm (MAPPO's
            authors' order, and MAT's heads') instead of TorchRL's Linear -> LayerNorm ->
            activation.
        device: where the parameters live.
    """

    autoregressive = False
    value_head = None

    def __init__(
        self,
        obs_dim: int,
        n_actions: int,
        n_agents: int,
        *,
        num_cells: int = 64,
        depth: int = 2,
        activation: str = "relu",
        norm_after_activation: bool = False,
        device: torch.device | str | None = None,
    ):
        super().__init__()
        self.obs_dim, self.n_actions, self.n_agents = obs_dim, n_actions, n_agents
        if norm_after_activation:
            self.logit_head = _post_activation_norm_mlp(
                obs_dim, n_actions, depth, num_cells, activation
            ).to(device)
            return
        self.logit_head = multi_agent_mlp(
            obs_dim,
            n_actions,
            n_agents,
            centralised=False,
            depth=depth,
            num_cells=num_cells,
            activation=activation,
            output_gain=0.01,
            device=device,
        )

    def encode(self, obs: torch.Tensor) -> tuple[None, torch.Tensor]:
        """``obs [*B, n, O]`` -> ``(None, obs)``: no value head, the observation is the
        representation the logits are read from."""
        if obs.ndim < 2 or obs.shape[-2:] != (self.n_agents, self.obs_dim):
            raise ValueError(
                f"observation must have shape [*B, {self.n_agents}, {self.obs_dim}], "
                f"got {tuple(obs.shape)}"
            )
        return None, obs

    def decode(self, obs_rep: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """``[*B, n, O]`` -> logits ``[*B, n, A]`` (``action`` is not read: decentralised)."""
        return self.logit_head(obs_rep)

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> tuple[torch.Tensor, None]:
        return self.decode(self.encode(obs)[1], action), None

    @torch.no_grad()
    def sample(
        self,
        obs_rep: torch.Tensor,
        *,
        deterministic: bool = False,
        generator: torch.Generator | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Every UAV's action at once: ``(action [*B, n] long, log_prob [*B, n])``."""
        logp = torch.log_softmax(self.logit_head(obs_rep), dim=-1)
        return draw_actions(logp, deterministic=deterministic, generator=generator)


def _post_activation_norm_mlp(
    n_inputs: int, n_outputs: int, depth: int, num_cells: int, activation: str
) -> nn.Sequential:
    """LN(n_inputs), then ``depth`` x (Linear -> activation -> LN), then Linear: one network on
    the last dimension, so shared by every agent and decentralised (``[*B, n, O] -> [*B, n,
    A]``). Orthogonal weights (the activation's gain; 0.01 on the logits), zero biases."""
    layers: list[nn.Module] = [nn.LayerNorm(n_inputs)]
    width = n_inputs
    for _ in range(depth):
        linear = orthogonal_linear(width, num_cells, HIDDEN_GAINS[activation])
        layers += [linear, ACTIVATIONS[activation](), nn.LayerNorm(num_cells)]
        width = num_cells
    return nn.Sequential(*layers, orthogonal_linear(width, n_outputs, 0.01))
