# @package _global_
# The paper's mission as the reward's optimum (issue 38; docs/reward_design.md): the paper's
# swarm under the MPE actuation and paper_mpe's training settings, Table II's four terms, and
# the mission terms that planner sweeps chose (uav-marl-plan -m; the sweep, its heatmaps and
# the 64-episode check in docs/reward_design.md): R_v pays each landmark once, at its first
# visit (w_visit to every UAV), R_d pays per step each landmark heard at the BS through its
# nearest UAV's route (w_delivery). Not the paper's reward: Table II's weights are kept, the
# two terms are added.
defaults:
  - paper_mpe

experiment:
  name: mission
env:
  w_visit: 300.0
  w_delivery: 10.0
