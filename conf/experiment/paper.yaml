# @package _global_
# Table II: 256 environments x 100 steps per iteration, 5,000 iterations = 128,000,000 steps.
experiment:
  name: paper
  iterations: 5000
  checkpoint_every: 50
collector:
  num_envs: 256
  steps_per_env: 100
