"""TorchRL's ``MAPPOLoss`` and ``IPPOLoss`` on the update schedule every algorithm here shares.

The losses are TorchRL's own (clipped PPO with per-agent ratios; the critic decides between
MAPPO and IPPO). What this module adds is the seam the training loop calls for every
algorithm (:class:`~uav_marl.objectives.MATPPOLoss` has the same three members):

- :meth:`compute_advantage`: per-agent GAE (TorchRL's ``MultiAgentGAE``, which broadcasts
  the root done flags over the agents) on the whole rollout, the advantage standardised
  once over the whole batch (all envs, steps and agents), as MAT's loss does;
- :meth:`update_value_norm`: the value normaliser sees the iteration's returns *once*;
- :attr:`training_keys`: the rollout entries the loss reads.

How the value normaliser differs from TorchRL's default, and why: ``MAPPOLoss`` updates
its ``value_norm`` inside every loss call, i.e. once per minibatch and epoch (50 times an
iteration with 10 epochs of 5 minibatches), so the targets drift while the critic fits them
and the decay ``beta`` means something else for every schedule. Here the statistics stay
fixed during the update (MAPPO's original code and :class:`MATPPOLoss` update them once
per iteration, after GAE), so ``algo.value_norm_beta`` is the same per-iteration decay for
every algorithm. The critic is expected to predict normalised values and to return them in
reward units (:class:`~uav_marl.modules.DenormalisedValue`), so the loss compares the
network's raw output with the normalised target; and the value clip is centred on the raw
output recorded at collection (normalising a stored reward-unit value with the *updated*
statistics would move the centre).
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.modules import ValueNorm
from torchrl.objectives.multiagent import IPPOLoss, MAPPOLoss
from torchrl.objectives.utils import ValueEstimators

from uav_marl.objectives.ppo_schedule import (
    PerIterationValueNormUpdate,
    check_ppo_arguments,
    standardise,
)


class _PerIterationValueNorm(PerIterationValueNormUpdate):
    """Mixin over ``MAPPOLoss`` / ``IPPOLoss``; see the module docstring.

    Args:
        actor: a ``ProbabilisticActor`` writing ``("agents", "action")`` and its log-prob.
        critic: writes ``value_key`` ``[*B, n, 1]`` in reward units (it predicts normalised
            values and denormalises them with ``value_norm``).
        value_norm: the normaliser inside ``critic`` (or None).
        clip_epsilon, entropy_coeff, critic_coeff, loss_critic_type, clip_value: as in
            ``ClipPPOLoss`` (``clip_value=True``: the value clip radius is ``clip_epsilon``).
        gamma, lmbda: GAE discount and lambda (``MultiAgentGAE``).
        reward_key, value_key: per-agent reward and value keys.
    """

    value_norm: ValueNorm | None

    def __init__(
        self,
        actor,
        critic,
        *,
        value_norm: ValueNorm | None,
        clip_epsilon: float = 0.2,
        entropy_coeff: float = 0.01,
        critic_coeff: float = 1.0,
        loss_critic_type: str = "l2",
        clip_value: bool = True,
        gamma: float = 0.99,
        lmbda: float = 0.95,
        reward_key: NestedKey = ("agents", "reward"),
        value_key: NestedKey = ("agents", "state_value"),
    ):
        check_ppo_arguments(
            clip_epsilon=clip_epsilon,
            gamma=gamma,
            lmbda=lmbda,
            entropy_coeff=entropy_coeff,
            critic_coeff=critic_coeff,
        )
        super().__init__(
            actor,
            critic,
            value_norm=value_norm,
            clip_epsilon=clip_epsilon,
            entropy_coeff=entropy_coeff,
            critic_coeff=critic_coeff,
            loss_critic_type=loss_critic_type,
            clip_value=clip_value,
            normalize_advantage=False,  # done once per iteration over the whole batch
            functional=False,
        )
        self.set_keys(reward=reward_key, value=value_key)
        self.make_value_estimator(ValueEstimators.MAGAE, gamma=gamma, lmbda=lmbda)

    @torch.no_grad()
    def compute_advantage(self, data: TensorDictBase, normalize: bool = True) -> TensorDictBase:
        """GAE on a rollout ``[*B, T]``: writes ``advantage`` and ``value_target``
        ``[*B, T, n, 1]`` (reward units), and the critic's values of the rollout in the
        network's (normalised) space, the centre of the value clip. With ``normalize`` the
        advantage is standardised over the whole batch, once."""
        keys = self.tensor_keys
        self.value_estimator(data)
        if normalize:
            advantage = data.get(keys.advantage)
            data.set(keys.advantage, standardise(advantage))
        if self.value_norm is not None:  # the statistics of the collection: the raw output
            data.set(keys.value, self.value_norm.normalize(data.get(keys.value)))
        return data

    @property
    def training_keys(self) -> list[NestedKey]:
        """The entries of a rollout the loss reads (after :meth:`compute_advantage`)."""
        keys = self.tensor_keys
        inputs = [*self.actor_network.in_keys, *self.critic_network.in_keys]
        wanted = [*inputs, keys.action, keys.sample_log_prob, keys.advantage, keys.value_target]
        return list(dict.fromkeys([*wanted, keys.value]))

    def _critic_loss_inputs(self, target_return, state_value, old_state_value):
        # Fixed statistics: no update here. state_value comes back from the critic in reward
        # units; old_state_value is already the recorded raw output (compute_advantage).
        if self.value_norm is None:
            return target_return, state_value, old_state_value
        norm = self.value_norm
        return norm.normalize(target_return.detach()), norm.normalize(state_value), old_state_value


class PerIterationMAPPOLoss(_PerIterationValueNorm, MAPPOLoss):
    """``MAPPOLoss`` (its critic sees every agent's observation) with the value normaliser
    updated once per iteration; arguments in :class:`_PerIterationValueNorm`."""


class PerIterationIPPOLoss(_PerIterationValueNorm, IPPOLoss):
    """``IPPOLoss`` (each agent's critic sees its own observation only) with the value
    normaliser updated once per iteration; arguments in :class:`_PerIterationValueNorm`."""
