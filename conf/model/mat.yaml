# Multi-Agent Transformer (model=mat, what algo=mat builds), the authors' sizes.
defaults:
  - mat_schema
  - _self_

name: mat
n_embd: 64
n_head: 1
n_block: 1
random_order: false
autoregressive: true  # false: no agent sees the actions decoded before its own
critic: encoder  # encoder: the encoder's per-agent values (the authors'); mlp: a centralised MLP
critic_cells: 128  # the mlp critic's width (2 hidden layers)
encoder_attention: true  # false: each UAV's encoding reads its own observation only
block_gain: 0.01  # gain of the blocks' inner layers (attention, MLP out); 1: full scale
pre_norm: false  # true: pre-LayerNorm blocks x + f(LN(x)) (the authors': post-LN)
head_norm: true  # false: no LayerNorm before the heads' output layers (an ablation)
head_hidden: true  # false: each head one Linear, no hidden layer (an ablation)
block_mlp: true  # false: attention-only blocks, no MLP sublayer (an ablation)
actor: transformer  # mlp: MAPPO's decentralised MLP in the transformer's place (an ablation)
actor_cells: 64  # that MLP's width (2 hidden layers)
actor_activation: relu  # that MLP's activation: relu (MAPPO's), tanh, gelu (MAT's)
actor_norm: before  # that MLP's LayerNorms: before (TorchRL's) or after the activation (MAT's)
# A slot head in front of the actor (a taught run: the teacher's allocation trains it):
# none | choice (home, or landmark j at a hop fraction: the slot rebuilt exactly from the
# observation) | coordinate (a regression); an MLP of slot_depth x slot_cells with LayerNorm
slot_head: none
slot_cells: 128
slot_depth: 2
# what the head reads: observation (all of it) | geometry (the landmarks where they are, their
# flags and the UAV's id, read off the observation)
slot_inputs: observation
# How the actor reads the observation (behind the slot head): flat (as it is) | entity (self,
# landmark and other-UAV tokens with attention pooling, entity_embed features per token: no
# weight tied to the number of UAVs or landmarks; the one-hot id is not read)
encoder: flat
entity_embed: 64
