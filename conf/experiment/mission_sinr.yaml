# @package _global_
# The mission preset (experiment=mission) under interference: env/link=sinr with every node
# transmitting half the time (activity 0.5). Its weights are the unit disc's (R_v at 3000 per
# UAV, R_d 0), as planner sweeps under this link model chose (docs/reward_design.md, "Under
# interference"): w_visit 3000 or 30000, with or without w_delivery 10, gave the same plans
# (coverage 0.56, connected 0.69-0.70 on 8 episodes), and a larger w_connectivity made the
# plans stay home. Not the paper's reward.
defaults:
  - mission
  - override /env/link: sinr

experiment:
  name: mission_sinr
env:
  link:
    activity: 0.5
