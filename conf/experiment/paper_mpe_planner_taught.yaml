# @package _global_
# The paper's swarm (paper_mpe: Table II swarm and weights, MPE actuation) *taught by the
# planner*: expert iteration before PPO (warm_start=planner: plans of training layouts, then
# rounds that improve the student's own episodes; uav_marl/training/teaching/expert_iteration.py), then
# PPO with the plans kept in play (the cross-entropy to the plans' actions on the plans' own
# states, its weight decaying as the relay-taught preset's does). The planner knows the
# layouts and the dynamics: every result of it is taught by the planner, never pure RL.
defaults:
  - paper_mpe
  - override /warm_start: planner

experiment:
  name: paper_mpe_planner_taught
  iterations: 4000
  eval_every: 10
algo:
  teacher_coeff: 0.3
  teacher_decay: 0.995
