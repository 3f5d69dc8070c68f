# @package _global_
# The README's main command: learning you can watch on a laptop CPU in about two minutes.
# A small swarm (3 UAVs, 1 landmark within 6 units, 50-step episodes) with the MPE actuation,
# under which UAVs can actually fly to the landmark (README: kinematic reach);
# 64 envs x 50 steps per iteration, 50 iterations = 160,000 steps.
# On a 2-core CPU the episode reward climbs from about -415 to about -220.
defaults:
  - override /env: mpe

experiment:
  name: quick
  iterations: 50
  checkpoint_every: 10
collector:
  num_envs: 64
  steps_per_env: 50
env:
  n_uavs: 3
  n_landmarks: 1
  limit: 6.0
  max_steps: 50
