# IPPO (algo=ippo, uav_marl/algorithms/ippo.py): TorchRL's IPPOLoss, MAPPO's MLP policy and
# a decentralised critic (each UAV values its own observation only). Its own settings
# (clip_epsilon, entropy_coeff, lr) are MAPPO's for MPE (Yu et al. 2022: clip 0.2, entropy
# 0.01, lr 7e-4, 2 hidden layers of 64 with ReLU); the update schedule is the one every
# algorithm shares (AlgorithmConfig, uav_marl/algorithms/base.py).
defaults:
  - ippo_schema
  - /model@_global_.model: mlp
  - _self_

name: ippo
clip_epsilon: 0.2
entropy_coeff: 0.01
lr: 7.0e-4
# MAPPO's Huber loss (delta 10) on normalised values is quadratic below 10: the same as a
# squared error with half the weight.
critic_coeff: 0.5
loss_critic_type: l2
clip_value_loss: true
