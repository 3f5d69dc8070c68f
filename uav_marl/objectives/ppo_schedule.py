"""What every PPO loss here shares besides TorchRL's ``ClipPPOLoss``: the range checks of its
coefficients, the advantage standardised once over the whole batch, and the value normaliser
fed once per iteration (``MATPPOLoss`` and the MAPPO / IPPO losses inherit from it)."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase

from uav_marl.checks import check_range


def check_ppo_arguments(
    *, clip_epsilon: float, gamma: float, lmbda: float, entropy_coeff: float, critic_coeff: float
) -> None:
    """``clip_epsilon``, ``gamma`` and ``lmbda`` in (0, 1]; ``entropy_coeff`` and
    ``critic_coeff`` >= 0; else a ``ValueError`` naming the argument."""
    for name, value in (("clip_epsilon", clip_epsilon), ("gamma", gamma), ("lmbda", lmbda)):
        check_range(name, value, 0, 1, low_open=True)
    check_range("entropy_coeff", entropy_coeff, 0)
    check_range("critic_coeff", critic_coeff, 0)


def standardise(advantage: torch.Tensor) -> torch.Tensor:
    """``advantage`` with mean 0 and unit standard deviation over all its entries (all envs,
    steps and agents of an iteration), once, before the epochs."""
    return (advantage - advantage.mean()) / (advantage.std() + 1e-5)


class PerIterationValueNormUpdate:
    """``update_value_norm``: the value normaliser sees each iteration's returns once (not once
    per minibatch and epoch), so the targets stay fixed across the epochs. Needs the loss's
    ``value_norm`` (or None) and ``tensor_keys.value_target``."""

    @torch.no_grad()
    def update_value_norm(self, data: TensorDictBase) -> None:
        """Feed this iteration's returns (``value_target``) to the value normaliser."""
        if self.value_norm is not None:
            self.value_norm.update(data.get(self.tensor_keys.value_target))
