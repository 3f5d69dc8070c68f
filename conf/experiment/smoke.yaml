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
warm_start:  # scaled down with the rest: experiment=smoke warm_start=relay takes seconds too
  teacher_frames: 1600
  rounds: 2
  round_frames: 160
  critic_rounds: 1
  steps: 10
  minibatch: 160
  eval_episodes: 2
  round_iterations: 2  # warm_start=planner
planner:  # warm_start=planner: a few small CEM iterations
  population: 16
  elites: 4
  iterations: 3
