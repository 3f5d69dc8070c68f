"""A value network that predicts normalised values, read in reward units."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from tensordict.utils import NestedKey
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


class SeparateCritic(TensorDictModuleBase):
    """A critic network of its own beside MAT's transformer (``model.critic=mlp``), with the
    interface of :class:`~uav_marl.modules.MATCritic`: reads ``observation_key``
    ``[*B, n, O]``, writes ``value_key`` ``[*B, n, 1]`` in reward units; ``value_norm`` is
    the normaliser whose space ``network`` predicts in.

    Args:
        network: ``[*B, n, O] -> [*B, n, 1]`` (e.g. a centralised ``multi_agent_mlp``).
        value_norm: optional value normaliser.
        observation_key, value_key: TensorDict keys.
    """

    def __init__(
        self,
        network: nn.Module,
        *,
        value_norm: nn.Module | None = None,
        observation_key: NestedKey = ("agents", "observation"),
        value_key: NestedKey = ("agents", "state_value"),
    ):
        super().__init__()
        self.value = DenormalisedValue(network, value_norm)
        self.observation_key, self.value_key = observation_key, value_key
        self.in_keys, self.out_keys = [observation_key], [value_key]

    @property
    def value_norm(self) -> nn.Module | None:
        return self.value.value_norm

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        tensordict.set(self.value_key, self.value(tensordict.get(self.observation_key)))
        return tensordict
