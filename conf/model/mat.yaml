# Multi-Agent Transformer (model=mat, what algo=mat builds), the authors' sizes.
defaults:
  - mat_schema
  - _self_

name: mat
n_embd: 64
n_head: 1
n_block: 1
random_order: false
