"""Schemas of the networks the algorithms build (the ``model`` config group).

An algorithm's YAML names the model it builds by default (``conf/algo/mat.yaml``:
``/model: mat``), so ``algo=mappo`` alone picks the MLP; ``model.<key>=...`` changes its
sizes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional


@dataclass
class SlotHeadConfig:
    """The slot head in front of the actor (:class:`~uav_marl.modules.SlotHead`), a key of
    every model: ``slot_head`` ``"none"`` (the default: the actor reads the observation),
    ``"choice"`` (the UAV's place in the relay's chains as a class: home, or landmark j at a
    hop fraction) or ``"coordinate"`` (a regression of the slot); an MLP of ``slot_depth`` x
    ``slot_cells``, reading ``slot_inputs``: ``"observation"`` (all of it) or ``"geometry"``
    (the landmarks where they are, their flags and the UAV's id, read off the observation). It
    reads the paper's observation only; the teacher's allocation trains it
    (``algo.slot_coeff``), so a run with it is a taught run."""

    slot_head: str = "none"
    slot_cells: int = 128
    slot_depth: int = 2
    slot_inputs: str = "observation"
    # The longest relay chain a choice can name (its fractions (rank + 1) / chain for chains of
    # up to this many UAVs); null: n. A pointer head ("pointer": the choice scored on landmark
    # tokens, no weight tied to n or m; slot_cells its token width, slot_depth its attention
    # layers) keeps its classes at any n only with this set.
    slot_max_chain: Optional[int] = None
    # How the actor reads the observation (behind the slot head, if any): "flat" (the
    # observation as it is) or "entity" (uav_marl.modules.EntityEncoder: self, landmark and
    # other-UAV tokens, attention pooling; no weight tied to n or m, the one-hot id unread)
    # with entity_embed features per token.
    encoder: str = "flat"
    entity_embed: int = 64


SLOT_NETWORK_KEYS = (
    "model.slot_head", "model.slot_cells", "model.slot_depth", "model.slot_inputs",
    "model.slot_max_chain",
    "model.encoder", "model.entity_embed",
)  # fmt: skip
ENCODERS = ("flat", "entity")


@dataclass
class MATModelConfig(SlotHeadConfig):
    """``MultiAgentTransformer`` sizes and the decoding order (``model=mat``)."""

    name: str = "mat"
    n_embd: int = 64
    n_head: int = 1
    n_block: int = 1
    random_order: bool = False  # a fresh random decoding order per episode
    # False: every agent's decoder input is the start token, so its action does not depend
    # on the actions of the agents decoded before it (an ablation of the autoregression).
    autoregressive: bool = True
    # The critic: "encoder" (the authors': a value head on the shared encoder, per agent) or
    # "mlp" (a network of its own, MAPPO's centralised MLP critic of 2 x critic_cells: the
    # value loss no longer shapes the policy's encoder).
    critic: str = "encoder"
    critic_cells: int = 128
    # False: each UAV's encoding reads its own observation only (no attention across UAVs).
    encoder_attention: bool = True
    # The orthogonal gain of the layers inside the transformer's blocks that the authors start
    # at 0.01 (attention projections, each MLP's second layer): each block starts as the
    # identity. An ablation; the heads' output layers stay at 0.01.
    block_gain: float = 0.01
    # Pre-LayerNorm blocks (x + f(LN(x))) instead of the authors' post-LN (an ablation).
    pre_norm: bool = False
    # The LayerNorm inside the value and logit heads (the authors'); False drops it.
    head_norm: bool = True
    # The heads' hidden layer (the authors'); False: each head is one Linear (an ablation).
    head_hidden: bool = True
    # Each block's MLP sublayer (the authors'); False: attention-only blocks (an ablation).
    block_mlp: bool = True
    # The actor's network: "transformer" (MAT's) or "mlp" (MAPPO's decentralised MLP of 2 x
    # actor_cells in the transformer's place, with model.critic=mlp: an ablation that keeps
    # MAT's objective and sampling and swaps only the network).
    actor: str = "transformer"
    actor_cells: int = 64
    actor_activation: str = "relu"  # that MLP's activation: relu (MAPPO's) | tanh | gelu (MAT's)
    # Where that MLP's hidden LayerNorms sit: "before" the activation (TorchRL's MLP, as
    # algo=mappo's) or "after" it (MAPPO's authors' order and MAT's heads').
    actor_norm: str = "before"


@dataclass
class MLPModelConfig(SlotHeadConfig):
    """``uav_marl.modules.multi_agent_mlp`` (TorchRL's ``MultiAgentMLP``) for the actor and the
    critic (``model=mlp``); parameters are shared across UAVs (they are alike; each sees its
    index in its observation with ``env.agent_id``)."""

    name: str = "mlp"
    num_cells: int = 64
    depth: int = 2
    activation: str = "relu"  # relu | tanh
    layer_norm: bool = True  # on the input features and in every hidden layer (MAPPO's)
    orthogonal_init: bool = True  # MAPPO's: gain 0.01 on the logits, 1 on the value


MODELS = {"mat": MATModelConfig, "mlp": MLPModelConfig}
