# @package _global_
# The paper's swarm (Table II: 6 UAVs, 2 landmarks within 13, L_wave 5, Table II's weights)
# under the MPE actuation, with the training settings docs/science.md chose for it:
# every UAV gets the team's mean reward, observations scaled to order 1, 64 envs x 100 steps
# (four times the updates per frame of the paper's 256 x 100), 5 PPO epochs of 4 minibatches.
# The shipped policy pretrained/paper_mpe was trained with it and model=mat_swarm, MAT's recipe
# for this task (its README: command, budget, held-out figures; docs/mat_paper_mpe/README.md).
defaults:
  - paper
  - override /env: mpe

experiment:
  name: paper_mpe
  iterations: 5000
  checkpoint_every: 25
  eval_episodes: 32
collector:
  num_envs: 64
  steps_per_env: 100
env:
  shared_reward: true
  normalize_observations: true
algo:
  epochs: 5
  minibatches: 4
