# @package _global_
# The mission preset (experiment=mission) under interference: env/link=sinr with every node
# transmitting half the time (activity 0.5), and mission weights of its own chosen by planner
# sweeps under this link model (docs/reward_design.md). Not the paper's reward.
defaults:
  - mission
  - override /env/link: sinr

experiment:
  name: mission_sinr
env:
  link:
    activity: 0.5
  w_visit: 1000.0
  w_delivery: 10.0
