# @package _global_
# The README's main command: a swarm that learns to fly out in minutes on a laptop CPU
# (README, Quick start). A small task where flying pays (docs/science.md): 3 UAVs, 1 landmark within 6 units,
# the MPE actuation (under which a UAV can reach it: README, kinematic reach), 100-step
# episodes (with 50 the scripted relay scores below hovering: staying home is optimal), a
# landmark counts as visited within 1.0 of a UAV (with 0.5 the learned policy stops short of
# it within this budget), and every UAV gets the team's mean reward (with its own reward a
# relay pays w_b alone while every UAV gains R_l). 64 envs x 100 steps per iteration, 5 PPO
# epochs (more iterations of fresh data beat 10 epochs in the same time) of 4 minibatches
# (4x the gradient steps of one at about the same cost: all 3 seeds beat the scripted relay,
# docs/science.md), 180 iterations = 1,152,000 steps.
defaults:
  - override /env: mpe

experiment:
  name: quick
  iterations: 180
  checkpoint_every: 20
  eval_episodes: 32
collector:
  num_envs: 64
  steps_per_env: 100
env:
  n_uavs: 3
  n_landmarks: 1
  limit: 6.0
  max_steps: 100
  visit_radius: 1.0
  shared_reward: true
algo:
  epochs: 5
  minibatches: 4
