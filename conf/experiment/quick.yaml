# @package _global_
# The README's main command: the paper's env and model on a CPU in a few minutes
# (64 envs x 100 steps per iteration, 60 iterations = 384,000 steps).
experiment:
  name: quick
  iterations: 60
  checkpoint_every: 10
collector:
  num_envs: 64
  steps_per_env: 100
