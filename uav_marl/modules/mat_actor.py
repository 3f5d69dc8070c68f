"""TensorDict wrappers of the Multi-Agent Transformer: the policy and the critic.

``MATActor`` is a collector policy (agent-after-agent sampling) and exposes ``get_dist`` so
that TorchRL's ``ClipPPOLoss`` recomputes every agent's log-prob in one teacher-forced pass.
``MATCritic`` writes the per-agent values of the same encoder. Both know tensor keys only.

Decoding order: by default agents decode in index order ``0..n-1``. When ``order_key`` is
given and present in the input, it holds a permutation ``[*B, n]`` (position ``k`` decodes
agent ``order[k]``); observations are permuted into that order and every output (actions,
log-probs, logits, values) is permuted back, so actions always land on the right agent.
``uav_marl.algorithms.agent_order.RandomAgentOrder`` draws such a permutation per episode.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from tensordict.utils import NestedKey
from torch.distributions import Categorical
from torchrl.envs.utils import ExplorationType, exploration_type

from uav_marl.modules.transformer import MultiAgentTransformer

_DETERMINISTIC = (ExplorationType.DETERMINISTIC, ExplorationType.MODE)


def _permute(x: torch.Tensor, order: torch.Tensor) -> torch.Tensor:
    """``x [*B, n, ...]`` in agent order -> decoding order, ``order [*B, n]``."""
    index = order.reshape(*order.shape, *([1] * (x.ndim - order.ndim))).expand_as(x)
    return torch.gather(x, order.ndim - 1, index)


def _unpermute(x: torch.Tensor, order: torch.Tensor) -> torch.Tensor:
    """Inverse of :func:`_permute`: decoding order -> agent order."""
    return _permute(x, torch.argsort(order, dim=-1))


class _MATModule(TensorDictModuleBase):
    def __init__(
        self,
        transformer: MultiAgentTransformer,
        observation_key: NestedKey,
        order_key: NestedKey | None,
        out_keys: Sequence[NestedKey],
        observation_module: torch.nn.Module | None = None,
    ):
        super().__init__()
        self.transformer = transformer
        self.observation_module = observation_module
        self.observation_key = observation_key
        self.order_key = order_key
        self.in_keys = [observation_key] + ([order_key] if order_key is not None else [])
        self.out_keys = list(out_keys)

    def _observation(self, tensordict: TensorDictBase) -> torch.Tensor:
        """The observation ``[*B, n, O]``, through ``observation_module`` when there is one."""
        obs = tensordict.get(self.observation_key)
        return obs if self.observation_module is None else self.observation_module(obs)

    def _order(self, tensordict: TensorDictBase) -> torch.Tensor | None:
        if self.order_key is None:
            return None
        return tensordict.get(self.order_key, None)


class MATActor(_MATModule):
    """Autoregressive MAT policy.

    Reads ``observation_key`` ``[*B, n, O]`` (and ``order_key`` when set), writes
    ``action_key`` ``[*B, n]`` (long), ``log_prob_key`` ``[*B, n]`` and
    ``encoder_value_key`` ``[*B, n, 1]`` (when the transformer has a value head). Samples
    under TorchRL's default (random) exploration and decodes by argmax under
    ``set_exploration_type(ExplorationType.DETERMINISTIC)`` (or ``MODE``).

    Args:
        transformer: the shared :class:`MultiAgentTransformer`.
        observation_key, action_key, log_prob_key: TensorDict keys.
        order_key: optional key of a per-sample decoding permutation ``[*B, n]``.
        encoder_value_key: where to record the value head's output of the encoder pass
            that sampling runs anyway, in the network's (normalised) space; ``MATPPOLoss``
            turns it into the rollout's values without a critic pass over the batch
            (:meth:`MATCritic.from_encoder`). None records nothing.
        observation_module: a module ``[*B, n, O] -> [*B, n, O']`` the transformer reads the
            observation through (a :class:`~uav_marl.modules.SlotHead`), None: as it is.
    """

    def __init__(
        self,
        transformer: MultiAgentTransformer,
        *,
        observation_key: NestedKey = ("agents", "observation"),
        action_key: NestedKey = ("agents", "action"),
        log_prob_key: NestedKey = ("agents", "action_log_prob"),
        order_key: NestedKey | None = None,
        encoder_value_key: NestedKey | None = ("agents", "encoder_value"),
        observation_module: torch.nn.Module | None = None,
    ):
        out_keys = [action_key, log_prob_key]
        if encoder_value_key is not None:
            out_keys.append(encoder_value_key)
        super().__init__(transformer, observation_key, order_key, out_keys, observation_module)
        self.action_key = action_key
        self.log_prob_key = log_prob_key
        self.encoder_value_key = encoder_value_key

    # ClipPPOLoss reads these to find the stored action and log-prob.
    @property
    def log_prob_keys(self) -> list[NestedKey]:
        return [self.log_prob_key]

    @property
    def dist_sample_keys(self) -> list[NestedKey]:
        return [self.action_key]

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        obs = self._observation(tensordict)
        order = self._order(tensordict)
        if order is not None:
            obs = _permute(obs, order)
        value, rep = self.transformer.encode(obs)
        action, log_prob = self.transformer.sample(
            rep, deterministic=exploration_type() in _DETERMINISTIC
        )
        if order is not None:
            action, log_prob = _unpermute(action, order), _unpermute(log_prob, order)
            value = None if value is None else _unpermute(value, order)
        tensordict.set(self.action_key, action)
        tensordict.set(self.log_prob_key, log_prob)
        if self.encoder_value_key is not None and value is not None:
            tensordict.set(self.encoder_value_key, value)
        return tensordict

    def get_dist(self, tensordict: TensorDictBase) -> Categorical:
        """Teacher-forced distribution of every agent from the actions stored in ``tensordict``.

        Returns:
            ``Categorical`` with ``logits [*B, n, A]`` in agent order. The same pass runs the
            encoder, so the distribution carries the raw (normalised-space) values
            ``[*B, n, 1]`` as ``dist.encoder_value`` (None without a value head):
            ``MATPPOLoss`` reuses them for the critic loss instead of running the encoder a
            second time.
        """
        obs = self._observation(tensordict)
        action = tensordict.get(self.action_key)
        order = self._order(tensordict)
        if order is not None:
            obs, action = _permute(obs, order), _permute(action, order)
        logits, value = self.transformer(obs, action)
        if order is not None:
            logits = _unpermute(logits, order)
            value = None if value is None else _unpermute(value, order)
        dist = Categorical(logits=logits)
        dist.encoder_value = value
        return dist


class MATCritic(_MATModule):
    """Per-agent values from the MAT encoder.

    Reads ``observation_key`` ``[*B, n, O]``, writes ``value_key`` ``[*B, n, 1]``. With a
    ``value_norm`` (a ``torchrl.modules.ValueNorm``) the network predicts normalised values
    and this module returns them *denormalised*, i.e. in reward units; the PPO objective
    normalises again before its loss.

    Args:
        transformer: the shared :class:`MultiAgentTransformer`.
        value_norm: optional value normaliser.
        observation_key, value_key: TensorDict keys.
        observation_module: as :class:`MATActor`'s (the same one when they share the
            transformer).

    The encoder has no positional embedding and unmasked attention, so values do not depend
    on the decoding order: the critic needs no ``order_key``.
    """

    def __init__(
        self,
        transformer: MultiAgentTransformer,
        *,
        value_norm: torch.nn.Module | None = None,
        observation_key: NestedKey = ("agents", "observation"),
        value_key: NestedKey = ("agents", "state_value"),
        observation_module: torch.nn.Module | None = None,
    ):
        super().__init__(transformer, observation_key, None, [value_key], observation_module)
        self.value_key = value_key
        self.value_norm = value_norm

    def from_encoder(self, value: torch.Tensor) -> torch.Tensor:
        """The encoder's value output ``[*B, n, 1]`` (normalised space) in reward units."""
        return value if self.value_norm is None else self.value_norm.denormalize(value)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        value, _ = self.transformer.encode(self._observation(tensordict))
        tensordict.set(self.value_key, self.from_encoder(value))
        return tensordict
