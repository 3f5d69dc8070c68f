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
