# Multi-Agent Transformer, the authors' sizes.
name: mat
n_embd: 64
n_head: 1
n_block: 1
random_order: false
