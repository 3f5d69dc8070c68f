# @package _global_
# The paper's mission as the reward's optimum (issue 38; docs/reward_design.md): the paper's
# swarm under the MPE actuation and paper_mpe's training settings, Table II's four terms, and
# the mission terms that planner sweeps chose (uav-marl-plan -m; the sweep, its heatmaps and
# the 64-episode check in docs/reward_design.md): R_v pays each landmark once, at its first
# visit (w_visit to every UAV: 6 x 3000 to the team). R_v alone moves the best-known plan's
# coverage to the relay's (from 300 on 8 episodes; at 300 the 64-episode check fell below the
# relay on 4 episodes, so 3000); R_d (w_delivery, per step each landmark heard at the BS) moved it
# little and kept more UAVs out, so it stays 0 here. Not the paper's reward: Table II's
# weights are kept, R_v is added.
defaults:
  - paper_mpe

experiment:
  name: mission
env:
  w_visit: 3000.0
  w_delivery: 0.0
