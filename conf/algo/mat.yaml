# MAT's PPO (algo=mat, uav_marl/algorithms/mat.py), the authors' MPE settings
# (notes/mat-reference.md). The keys from gamma to gradient_workers are the update schedule
# every algorithm shares (uav_marl/algorithms/base.py); clip_epsilon, entropy_coeff and lr
# are MAT's own.
defaults:
  - mat_schema
  - /model@_global_.model: mat  # the transformer; its sizes: model.n_embd=...
  - _self_

name: mat
clip_epsilon: 0.05
entropy_coeff: 0.01
lr: 7.0e-4
critic_coeff: 1.0
huber_delta: 10.0
clip_value_loss: true
gamma: 0.99
lmbda: 0.95
value_norm: true
# Decay of the value normaliser's running statistics per iteration (it is updated once per
# iteration with the whole batch of returns): time constant 1 / (1 - beta) = 10 iterations,
# so it tracks a return that changes as the policy learns. The authors' 0.99999 per minibatch
# averages over the whole run.
value_norm_beta: 0.9
normalize_advantage: true
adam_eps: 1.0e-5
max_grad_norm: 10.0
epochs: 10
minibatches: 1
# Speed only, same update: each minibatch's gradient is the sum of the gradients of chunks of
# at most chunk_frames frames (0 = one pass; null = the device's default: chunks on a CPU,
# one pass on a GPU), differentiated concurrently by gradient_workers threads with one torch
# thread each (0 = one per torch CPU thread; 1 on a GPU). Timings: benchmarks/README.md.
chunk_frames: null
gradient_workers: 0
