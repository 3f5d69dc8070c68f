# @package _global_
# Seconds on a laptop CPU: tests and quick checks of the whole pipeline.
experiment:
  name: smoke
  iterations: 3
  checkpoint_every: 2
  eval_episodes: 2
  gif: true
collector:
  num_envs: 8
  steps_per_env: 20
env:
  max_steps: 20
algo:
  epochs: 2
  minibatches: 2
