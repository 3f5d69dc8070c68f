"""MAPPO's networks: TorchRL's ``MultiAgentMLP`` with MAPPO's normalisation and initialisation.

The MAPPO authors' MLP (Yu et al. 2022, their MPE settings) normalises its input features with
a LayerNorm, puts a LayerNorm in every hidden layer and initialises every Linear orthogonally
with bias 0: gain sqrt(2) (ReLU) or 5/3 (tanh) in the hidden layers, 0.01 on the policy's
logits (a near-uniform first policy, as MAT's logit head) and 1 on the value output.
TorchRL's ``MLP`` orders a hidden layer as Linear -> LayerNorm -> activation (the authors':
Linear -> activation -> LayerNorm).
"""

from __future__ import annotations

import math

import torch
from torch import nn
from torchrl.modules import MultiAgentMLP

from uav_marl.checks import check_range

ACTIVATIONS = {"relu": nn.ReLU, "tanh": nn.Tanh, "gelu": nn.GELU}
# gelu: sqrt(2) as for ReLU, the gain MAT's authors give a Linear followed by GELU.
HIDDEN_GAINS = {"relu": math.sqrt(2.0), "tanh": 5.0 / 3.0, "gelu": math.sqrt(2.0)}


def multi_agent_mlp(
    n_inputs: int,
    n_outputs: int,
    n_agents: int,
    *,
    centralised: bool,
    depth: int = 2,
    num_cells: int = 64,
    activation: str = "relu",
    layer_norm: bool = True,
    orthogonal_init: bool = True,
    output_gain: float = 1.0,
    device: torch.device | str | None = None,
) -> nn.Module:
    """A network ``[*B, n_agents, n_inputs] -> [*B, n_agents, n_outputs]`` with parameters
    shared across agents; ``centralised``: each agent's output reads every agent's input.

    Args:
        depth, num_cells: hidden layers and their width.
        activation: ``relu``, ``tanh`` or ``gelu`` (MAT's).
        layer_norm: a LayerNorm on each agent's input features and in every hidden layer.
        orthogonal_init: orthogonal weights (the hidden layers' gain for ``activation``,
            ``output_gain`` on the last layer) and zero biases; False keeps PyTorch's default.
        output_gain: the last layer's gain (0.01 for policy logits, 1 for values).
    """
    check_range("model.num_cells", num_cells, 1, integer=True)
    check_range("model.depth", depth, 0, integer=True)
    if activation not in ACTIVATIONS:
        raise ValueError(
            f"model.activation must be one of {tuple(ACTIVATIONS)}, got {activation!r}"
        )
    norm = {"norm_class": nn.LayerNorm, "norm_kwargs": {"normalized_shape": num_cells}}
    mlp = MultiAgentMLP(
        n_agent_inputs=n_inputs,
        n_agent_outputs=n_outputs,
        n_agents=n_agents,
        centralized=centralised,
        share_params=True,
        device=device,
        depth=depth,
        num_cells=num_cells,
        activation_class=ACTIVATIONS[activation],
        **(norm if layer_norm and depth > 0 else {}),
    )
    if orthogonal_init:
        _orthogonal_(mlp, hidden_gain=HIDDEN_GAINS[activation], output_gain=output_gain)
    if not layer_norm:
        return mlp
    return nn.Sequential(nn.LayerNorm(n_inputs, device=device), mlp)


@torch.no_grad()
def _orthogonal_(mlp: MultiAgentMLP, *, hidden_gain: float, output_gain: float) -> None:
    """Orthogonal Linear weights and zero Linear biases in ``mlp``'s (shared) parameters."""
    layers = sorted(
        {key[0] for key, value in mlp.params.items(True, True) if value.ndim >= 2}, key=int
    )
    for layer in layers:
        gain = output_gain if layer == layers[-1] else hidden_gain
        weight = mlp.params[layer, "weight"]
        for matrix in weight.reshape(-1, *weight.shape[-2:]):  # one per agent if not shared
            nn.init.orthogonal_(matrix, gain=gain)
        if (layer, "bias") in mlp.params.keys(True, True):
            mlp.params[layer, "bias"].zero_()
