"""A value network that predicts normalised values, read in reward units."""

from __future__ import annotations

import torch
from torch import nn


class DenormalisedValue(nn.Module):
    """``value_norm.denormalize(network(x))``, or ``network(x)`` without a normaliser.

    The network learns values in the normaliser's space (mean 0, unit variance of the returns
    seen so far); callers (GAE, the collector) read reward units. The PPO objective
    normalises again before its loss, so the loss sees the network's raw output. This is what
    :class:`~uav_marl.modules.MATCritic` does for MAT, here for any network.

    Args:
        network: maps inputs to values ``[*B, n, 1]``.
        value_norm: a ``torchrl.modules.ValueNorm`` (e.g. ``PopArtValueNorm``) or None.
    """

    def __init__(self, network: nn.Module, value_norm: nn.Module | None = None):
        super().__init__()
        self.network = network
        self.value_norm = value_norm

    def forward(self, *inputs: torch.Tensor) -> torch.Tensor:
        value = self.network(*inputs)
        return value if self.value_norm is None else self.value_norm.denormalize(value)
