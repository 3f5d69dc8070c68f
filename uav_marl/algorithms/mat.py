"""MAT: the Multi-Agent Transformer (Wen et al., 2022) trained with PPO, the paper's method.

One transformer encodes every UAV's observation (its values are the critic) and decodes the
actions agent after agent; :class:`~uav_marl.objectives.MATPPOLoss` is TorchRL's clipped PPO
with per-agent ratios, a clipped Huber value loss and value normalisation. Defaults: the
authors' MPE settings (``notes/mat-reference.md``; ``conf/algo/mat.yaml``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Optional

from uav_marl.algorithms.agent_order import RandomAgentOrder
from uav_marl.algorithms.base import AlgorithmConfig, make_value_norm
from uav_marl.algorithms.models import SLOT_NETWORK_KEYS, MATModelConfig
from uav_marl.checks import check_range
from uav_marl.modules import (
    DecentralisedMLPCore,
    MATActor,
    MATCritic,
    MultiAgentTransformer,
    SeparateCritic,
    multi_agent_mlp,
)
from uav_marl.modules.mlp import ACTIVATIONS
from uav_marl.objectives import MATPPOLoss

ORDER_KEY = "agent_order"  # the env's per-episode decoding order (model.random_order)
ENCODER_VALUE_KEY = ("agents", "encoder_value")  # the encoder's values recorded while acting
CRITICS = ("encoder", "mlp")  # model.critic
ACTORS = ("transformer", "mlp")  # model.actor
ACTOR_NORMS = ("before", "after")  # model.actor_norm


@dataclass
class MATConfig(AlgorithmConfig):
    """``MATPPOLoss`` arguments plus the shared update schedule (``algo=mat``)."""

    name: str = "mat"
    clip_epsilon: float = 0.05
    entropy_coeff: float = 0.01
    lr: float = 7e-4
    critic_coeff: float = 1.0  # the authors' value_loss_coef
    huber_delta: float = 10.0
    clip_value_loss: bool = True
    # The value clip's radius in normalised value space; None: clip_epsilon (the authors
    # clip the value with the ratio's 0.05).
    value_clip_epsilon: Optional[float] = None
    # The learning rate of the transformer's blocks (every parameter of its encoder and
    # decoder blocks: attention and MLP) as a multiple of lr; embeddings, heads and a
    # separate critic keep lr. 1: one learning rate (the authors').
    block_lr_scale: float = 1.0

    model_type: ClassVar[type] = MATModelConfig
    network_keys: ClassVar[tuple[str, ...]] = (
        "value_norm",
        "model.n_embd",
        "model.n_head",
        "model.n_block",
        "model.random_order",
        "model.autoregressive",
        "model.critic",
        "model.critic_cells",
        "model.encoder_attention",
        "model.block_gain",
        "model.pre_norm",
        "model.head_norm",
        "model.head_hidden",
        "model.block_mlp",
        "model.actor",
        "model.actor_cells",
        "model.actor_activation",
        "model.actor_norm",
        *SLOT_NETWORK_KEYS,
    )

    def param_groups(self, loss):
        """One group at ``lr``; with ``block_lr_scale != 1`` a second group, the parameters
        of the transformer's blocks (names holding ``encoder_blocks.`` or
        ``decoder_blocks.``), at ``lr * block_lr_scale``."""
        check_range("algo.block_lr_scale", self.block_lr_scale, 0, low_open=True)
        if self.block_lr_scale == 1.0:
            return super().param_groups(loss)
        blocks, rest = [], []
        for name, param in loss.named_parameters():  # shared modules are listed once
            in_block = "encoder_blocks." in name or "decoder_blocks." in name
            (blocks if in_block else rest).append(param)
        if not blocks:
            raise ValueError(
                "algo.block_lr_scale needs the transformer's blocks: model.actor=mlp has none"
            )
        return [{"params": rest}, {"params": blocks, "lr": self.lr * self.block_lr_scale}]

    def env_transforms(self, model, *, n_agents, seed):
        """With ``model.random_order``: a fresh random decoding order per episode, written
        under :data:`ORDER_KEY` (its own generator, seeded ``seed + 1``)."""
        if not getattr(model, "random_order", False):
            return []
        return [RandomAgentOrder(n_agents, order_key=ORDER_KEY, seed=seed + 1)]

    def make_loss(
        self, model, *, obs_dim, n_agents, n_actions, device, compile=False, actor_input=None
    ):
        """MAT actor and critic sharing one transformer (and the value normaliser) in a
        :class:`MATPPOLoss`. ``compile`` compiles the transformer's ``forward``, the
        teacher-forced pass of every PPO step (sampling and the critic stay eager).
        ``actor_input``: the transformer reads the observation through it (and so does the
        encoder's critic, which shares the transformer; an MLP critic reads the observation)."""
        critic_dim = obs_dim
        if actor_input is not None:
            obs_dim = actor_input.out_dim
        self.check_model(model)
        if model.critic not in CRITICS:
            raise ValueError(f"model.critic must be one of {CRITICS}, got {model.critic!r}")
        check_range("model.critic_cells", model.critic_cells, 1, integer=True)
        check_range("model.block_gain", model.block_gain, 0, low_open=True)
        if model.actor not in ACTORS:
            raise ValueError(f"model.actor must be one of {ACTORS}, got {model.actor!r}")
        shared_critic = model.critic == "encoder"
        if model.actor == "mlp":
            if shared_critic:
                raise ValueError(
                    "model.actor=mlp has no encoder to read values from: set model.critic=mlp"
                )
            check_range("model.actor_cells", model.actor_cells, 1, integer=True)
            if model.actor_activation not in ACTIVATIONS:
                raise ValueError(
                    f"model.actor_activation must be one of {tuple(ACTIVATIONS)}, "
                    f"got {model.actor_activation!r}"
                )
            if model.actor_norm not in ACTOR_NORMS:
                raise ValueError(
                    f"model.actor_norm must be one of {ACTOR_NORMS}, got {model.actor_norm!r}"
                )
            transformer = DecentralisedMLPCore(
                obs_dim,
                n_actions,
                n_agents,
                num_cells=model.actor_cells,
                activation=model.actor_activation,
                norm_after_activation=model.actor_norm == "after",
                device=device,
            )
        else:
            transformer = MultiAgentTransformer(
                obs_dim,
                n_actions,
                n_agents,
                n_embd=model.n_embd,
                n_head=model.n_head,
                n_block=model.n_block,
                autoregressive=model.autoregressive,
                value_head=shared_critic,
                encoder_attention=model.encoder_attention,
                block_gain=model.block_gain,
                pre_norm=model.pre_norm,
                head_norm=model.head_norm,
                head_hidden=model.head_hidden,
                block_mlp=model.block_mlp,
            ).to(device)
        if compile:
            transformer.compile()  # parameters and state_dict keys stay those of the module
        norm = make_value_norm(self, device)
        actor = MATActor(
            transformer,
            order_key=ORDER_KEY if model.random_order else None,
            encoder_value_key=ENCODER_VALUE_KEY if shared_critic else None,
            observation_module=actor_input,
        )
        if shared_critic:
            critic = MATCritic(transformer, value_norm=norm, observation_module=actor_input)
        else:  # MAPPO's centralised critic: every UAV's value reads every observation
            network = multi_agent_mlp(
                critic_dim, 1, n_agents, centralised=True, num_cells=model.critic_cells,
                device=device,
            )  # fmt: skip
            critic = SeparateCritic(network, value_norm=norm)
        return MATPPOLoss(
            actor,
            critic,
            clip_epsilon=self.clip_epsilon,
            entropy_coeff=self.entropy_coeff,
            critic_coeff=self.critic_coeff,
            huber_delta=self.huber_delta,
            clip_value_loss=self.clip_value_loss,
            value_clip_epsilon=self.value_clip_epsilon,
            gamma=self.gamma,
            lmbda=self.lmbda,
        )
