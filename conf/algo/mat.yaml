# MAT's PPO (algo=mat, uav_marl/algorithms/mat.py), the authors' MPE settings
# (notes/mat-reference.md). Only MAT's own keys are here: the update schedule every algorithm
# shares (gamma, lmbda, value_norm and its value_norm_beta, normalize_advantage, adam_eps,
# max_grad_norm, epochs, minibatches, chunk_frames, gradient_workers, the teacher term) has
# one home, AlgorithmConfig in uav_marl/algorithms/base.py, with what each value means and
# where it comes from; override any of them here or on the command line (algo.epochs=5).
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
value_clip_epsilon: null  # the value clip's own radius; null: clip_epsilon (the authors')
block_lr_scale: 1.0  # the blocks' (attention, MLP) learning rate as a multiple of lr
