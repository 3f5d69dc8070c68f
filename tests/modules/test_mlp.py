"""MAPPO's MLP: orthogonal init with MAPPO's gains, zero biases, LayerNorms, shared params."""

import math

import pytest
import torch

from uav_marl.modules import multi_agent_mlp


def linear_layers(net):
    mlp = net[1] if isinstance(net, torch.nn.Sequential) else net
    params = mlp.params
    keys = sorted({k[0] for k, v in params.items(True, True) if v.ndim >= 2}, key=int)
    return [(params[k, "weight"], params[k, "bias"]) for k in keys]


def test_weights_are_orthogonal_with_mappos_gains_and_biases_are_zero():
    net = multi_agent_mlp(7, 5, 3, centralised=False, depth=2, num_cells=64, output_gain=0.01)
    layers = linear_layers(net)
    assert len(layers) == 3
    for i, (weight, bias) in enumerate(layers):
        gain = 0.01 if i == 2 else math.sqrt(2)
        rows = weight.shape[0] <= weight.shape[1]  # orthonormal rows, or columns
        gram = weight @ weight.T if rows else weight.T @ weight
        assert torch.allclose(gram, gain**2 * torch.eye(gram.shape[0]), atol=1e-5)
        assert torch.equal(bias, torch.zeros_like(bias))
    # Logits of gain 0.01: a near-uniform first policy over the 5 actions.
    logits = net(torch.randn(256, 3, 7))
    entropy = torch.distributions.Categorical(logits=logits).entropy()
    assert entropy.min() > math.log(5) - 1e-3


def test_layer_norm_normalises_each_agents_features_and_can_be_switched_off():
    net = multi_agent_mlp(7, 1, 3, centralised=True)
    assert isinstance(net[0], torch.nn.LayerNorm)
    x = torch.randn(10, 3, 7)
    assert torch.allclose(net(x), net(100 * x + 5), atol=1e-4)  # per-agent feature norm
    plain = multi_agent_mlp(7, 1, 3, centralised=True, layer_norm=False, orthogonal_init=False)
    assert not isinstance(plain, torch.nn.Sequential)
    assert any(b.abs().sum() > 0 for _, b in linear_layers(plain))  # PyTorch's default init


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"num_cells": 0}, "model.num_cells must be an integer >= 1"),
        ({"depth": -1}, "model.depth must be an integer >= 0"),
        ({"activation": "swish"}, "model.activation must be one of"),
    ],
)
def test_bad_sizes_are_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        multi_agent_mlp(7, 5, 3, centralised=False, **kwargs)
