"""The MAT PPO objective: TorchRL's ``ClipPPOLoss`` with per-agent ratios and MAT's critic loss.

What differs from ``ClipPPOLoss`` is only the critic loss: values live in a normalised
space (``PopArtValueNorm``, the MAPPO/MAT value normaliser), the clipped value loss takes
the max of the clipped and unclipped terms, and the distance is a *correct* Huber with
``huber_delta`` (the authors' version is 0 for errors below ``-delta``). Ratios, advantages,
entropies and values are all per agent: the actor's ``get_dist`` returns a categorical with
batch shape ``[*B, n]``, the advantage is ``[*B, n, 1]``.

Defaults follow the authors' MPE settings (``notes/mat-reference.md``): clip 0.05, entropy
0.01, value coefficient 1, Huber delta 10, GAE gamma 0.99 / lambda 0.95.

Deliberate departures from the authors' code:

- the value clip is centred on the network's raw output recorded at collection
  (``old_value_key``, normalised space): the prediction it is compared with lives in the same
  space, so an update of the normaliser's statistics does not move the centre (converting a
  stored reward-unit value back with the *updated* statistics clipped nearly every value in
  the first epoch and left the value head without gradient);
- the value normaliser is updated once per iteration with the whole batch of returns
  (``update_value_norm``), not once per minibatch, so the targets stay fixed across epochs;
- episodes end by truncation, so GAE bootstraps from the value of the last next-state
  instead of zeroing the last step's advantage.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.modules import PopArtValueNorm
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value.functional import vec_generalized_advantage_estimate

from uav_marl.checks import check_range
from uav_marl.modules.mat_actor import MATActor, MATCritic
from uav_marl.modules.value_head import SeparateCritic
from uav_marl.objectives.ppo_schedule import (
    PerIterationValueNormUpdate,
    check_ppo_arguments,
    standardise,
)

_ENCODER_VALUE = "_mat_encoder_value"
OLD_VALUE_KEY = ("agents", "state_value_normalised")


def _as_tuple(key: NestedKey) -> tuple[str, ...]:
    return (key,) if isinstance(key, str) else tuple(key)


class MATPPOLoss(PerIterationValueNormUpdate, ClipPPOLoss):
    """Clipped PPO for MAT with value normalisation and a clipped Huber value loss.

    Args:
        actor: the :class:`MATActor` (its ``get_dist`` gives the teacher-forced policy).
        critic: the :class:`MATCritic` (the encoder's values), or a critic of its own with the
            same keys and ``value_norm`` (:class:`~uav_marl.modules.SeparateCritic`); its
            ``value_norm`` (if any) is the one used here.
        clip_epsilon: PPO ratio clip (also the value clip radius unless ``value_clip_epsilon``
            is given, as in the authors' MAT).
        entropy_coeff: entropy bonus weight.
        critic_coeff: value loss weight.
        huber_delta: Huber threshold on normalised value errors.
        clip_value_loss: clip the value prediction around the stored one.
        value_clip_epsilon: the value clip's own radius (normalised space); None: the ratio
            clip's ``clip_epsilon``, the authors' coupling. Ignored without ``clip_value_loss``.
        gamma, lmbda: GAE discount and lambda.
        reward_key, done_key, terminated_key: keys in the collected data (the reward is per
            agent ``[*B, T, n, 1]``; done flags at the root ``[*B, T, 1]`` are broadcast over
            agents, as TorchRL's ``MultiAgentGAE`` does).
        old_value_key: where :meth:`compute_advantage` stores the network's raw value output
            of the rollout ``[*B, T, n, 1]`` (normalised space, the statistics at collection),
            the centre of the value clip.
    """

    def __init__(
        self,
        actor: MATActor,
        critic: MATCritic | SeparateCritic,
        *,
        clip_epsilon: float = 0.05,
        entropy_coeff: float = 0.01,
        critic_coeff: float = 1.0,
        huber_delta: float = 10.0,
        clip_value_loss: bool = True,
        value_clip_epsilon: float | None = None,
        gamma: float = 0.99,
        lmbda: float = 0.95,
        reward_key: NestedKey = ("agents", "reward"),
        done_key: NestedKey = "done",
        terminated_key: NestedKey = "terminated",
        old_value_key: NestedKey = OLD_VALUE_KEY,
    ):
        check_ppo_arguments(
            clip_epsilon=clip_epsilon,
            gamma=gamma,
            lmbda=lmbda,
            entropy_coeff=entropy_coeff,
            critic_coeff=critic_coeff,
        )
        check_range("huber_delta", huber_delta, 0, low_open=True)
        if value_clip_epsilon is not None:
            check_range("value_clip_epsilon", value_clip_epsilon, 0, low_open=True)
        value_radius = clip_epsilon if value_clip_epsilon is None else value_clip_epsilon
        super().__init__(
            actor,
            critic,
            clip_epsilon=clip_epsilon,
            entropy_coeff=entropy_coeff,
            critic_coeff=critic_coeff,
            normalize_advantage=False,  # done once per iteration over the whole batch
            clip_value=value_radius if clip_value_loss else None,
            functional=False,
        )
        self.huber_delta = huber_delta
        self.old_value_key = old_value_key
        self.set_keys(
            reward=reward_key,
            value=critic.value_key,
            done=done_key,
            terminated=terminated_key,
        )
        self.gamma, self.lmbda = gamma, lmbda

    @property
    def value_norm(self) -> PopArtValueNorm | None:
        return self.critic_network.value_norm

    def _to_normalised(self, value: torch.Tensor | None) -> torch.Tensor | None:
        if value is None or self.value_norm is None:
            return value
        return self.value_norm.normalize(value)

    @torch.no_grad()
    def compute_advantage(
        self, data: TensorDictBase, normalize: bool = True, recorded_values: bool = True
    ) -> TensorDictBase:
        """Per-agent GAE on a rollout ``[*B, T]`` (time last); writes the stored values,
        ``advantage`` and ``value_target``.

        The values of the observations are the ones the actor recorded while sampling them
        (its ``encoder_value_key``; the same encoder pass and the same parameters, as long as
        nothing was updated since the collection); without them, or with
        ``recorded_values=False``, the critic runs once on the observations (a plain batched
        call; TorchRL's ``MultiAgentGAE`` would vmap the transformer). The critic also runs
        on the few next observations that are not the following step's observations (see
        :meth:`_next_values`). Values, advantage and target are ``[*B, T, n, 1]`` in reward
        units. With ``normalize`` the advantage is standardised over the whole batch (all
        envs, steps and agents), once. The network's raw values (normalised space, the
        normaliser's statistics now, i.e. before :meth:`update_value_norm`) go to
        ``old_value_key``: the centre of the value clip.
        """
        keys = self.tensor_keys
        critic = self.critic_network
        recorded = getattr(self.actor_network, "encoder_value_key", None)
        if recorded_values and recorded is not None and recorded in data.keys(True):
            raw_value = data.get(recorded)
            value = critic.from_encoder(raw_value)
        elif isinstance(critic, MATCritic):  # the critic's own encoder pass, before it denormalises
            raw_value, _ = critic.transformer.encode(data.get(critic.observation_key))
            value = critic.from_encoder(raw_value)
        else:  # a critic of its own (model.critic=mlp): reward units, normalised back
            value = critic(data.select(*critic.in_keys)).get(keys.value)
            raw_value = self._to_normalised(value)
        next_value = self._next_values(data, value)
        reward = data.get(("next", *_as_tuple(keys.reward)))

        def per_agent(flag: torch.Tensor) -> torch.Tensor:
            return flag.unsqueeze(-2).expand_as(value) if flag.ndim < value.ndim else flag

        advantage, value_target = vec_generalized_advantage_estimate(
            self.gamma,
            self.lmbda,
            value,
            next_value,
            reward,
            per_agent(data.get(("next", *_as_tuple(keys.done)))),
            per_agent(data.get(("next", *_as_tuple(keys.terminated)))),
            time_dim=data.ndim - 1,
        )
        data.set(keys.value, value)
        data.set(self.old_value_key, raw_value)
        data.set(keys.value_target, value_target)
        if normalize:
            advantage = standardise(advantage)
        data.set(keys.advantage, advantage)
        return data

    def _next_values(self, data: TensorDictBase, value: torch.Tensor) -> torch.Tensor:
        """Values ``[*B, T, n, 1]`` of the next states of a rollout ``[*B, T]``.

        Within an episode the next state of step ``t`` *is* the state of step ``t + 1``, whose
        value is already in ``value``: the critic runs only where the critic's inputs differ
        (the last step of the rollout, and steps whose episode ended and was reset), about
        ``1 / T`` of the frames. The comparison is exact, so any rollout layout is handled.
        """
        critic = self.critic_network
        nxt = data.get("next")
        time_dim = data.ndim - 1
        length = data.batch_size[time_dim] - 1  # steps that have a following step
        follows = torch.ones(
            data.batch_size[:time_dim] + (length,), dtype=torch.bool, device=value.device
        )
        for key in critic.in_keys:
            later = data.get(key).narrow(time_dim, 1, length)
            same = nxt.get(key).narrow(time_dim, 0, length) == later
            follows &= same.flatten(data.ndim).all(-1) if same.ndim > data.ndim else same
        recompute = torch.ones(data.batch_size, dtype=torch.bool, device=value.device)
        recompute.narrow(time_dim, 0, length).copy_(~follows)
        next_value = torch.empty_like(value)
        next_value.narrow(time_dim, 0, length).copy_(value.narrow(time_dim, 1, length))
        next_value[recompute] = critic(nxt.select(*critic.in_keys)[recompute]).get(
            self.tensor_keys.value
        )
        return next_value

    def _log_weight(self, tensordict: TensorDictBase, adv_shape: torch.Size):
        # The actor's teacher-forced pass already ran the shared encoder: keep its values for
        # loss_critic (ClipPPOLoss.forward hands both the same shallow copy of the batch).
        out = super()._log_weight(tensordict, adv_shape)
        value = getattr(out[1], "encoder_value", None)
        shared = getattr(self.critic_network, "transformer", None) is self.actor_network.transformer
        if value is not None and shared:
            tensordict.set(_ENCODER_VALUE, value)
        return out

    @property
    def training_keys(self) -> list[NestedKey]:
        """The entries of a rollout that the loss reads (after :meth:`compute_advantage`):
        keep only these in the minibatch buffer."""
        keys = self.tensor_keys
        inputs = [*self.actor_network.in_keys, *self.critic_network.in_keys]
        wanted = [
            *inputs,
            keys.action,
            keys.sample_log_prob,
            keys.advantage,
            keys.value_target,
            self.old_value_key,
        ]
        return list(dict.fromkeys(wanted))

    def loss_critic(self, tensordict: TensorDictBase):
        """Clipped Huber value loss in normalised space, ``[*B, n, 1]`` before reduction.

        The target is normalised with the normaliser's current statistics; the clip is centred
        on the raw output recorded at collection (``old_value_key``), the space the prediction
        lives in.

        Returns ``(critic_coeff * loss, clip_fraction | None, explained_variance | None)``
        as ``ClipPPOLoss.loss_critic`` does.
        """
        target = self._to_normalised(tensordict.get(self.tensor_keys.value_target))
        old_value = tensordict.get(self.old_value_key, None)
        value = tensordict.get(_ENCODER_VALUE, None)  # raw head output = normalised space
        if value is None:
            value = self._to_normalised(
                self.critic_network(tensordict.select(*self.critic_network.in_keys)).get(
                    self.tensor_keys.value
                )
            )
        loss = F.huber_loss(value, target, delta=self.huber_delta, reduction="none")
        clip_fraction = None
        if self.clip_value:
            if old_value is None:
                raise KeyError(
                    f"clip_value_loss needs the recorded raw value {self.old_value_key!r} in the "
                    "data; run compute_advantage on the rollout first"
                )
            delta = (value - old_value).clamp(-self.clip_value, self.clip_value)
            clipped = F.huber_loss(
                old_value + delta, target, delta=self.huber_delta, reduction="none"
            )
            with torch.no_grad():
                clip_fraction = ((value - old_value).abs() > self.clip_value).float().mean()
            loss = torch.maximum(loss, clipped)
        with torch.no_grad():
            residual = (target - value).var(correction=0)
            explained_variance = 1.0 - residual / (target.var(correction=0) + 1e-8)
        return self.critic_coeff * loss, clip_fraction, explained_variance
