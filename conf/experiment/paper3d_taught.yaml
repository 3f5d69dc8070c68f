# @package _global_
# The paper's swarm in the air (experiment=paper3d: Table II's terms, a2g urban) *taught* by
# the air relay (one high hub shared by every chain, the chains low from it; issue 51,
# docs/three_d.md): a warm start of clone + DAgger + critic on the relay's actions, then PPO
# with the relay's cross-entropy held (algo.teacher_decay=1, as the mission's taught floor
# runs hold it). The policy reads the paper's observation alone. The plane's slot head
# (experiment=mission_taught) does not fly here: the air relay's slots hang off a hub whose
# place is a choice of its own, not a fraction of a landmark's distance. Every result of it
# is taught, never pure RL.
defaults:
  - paper3d
  - override /warm_start: relay

experiment:
  name: paper3d_taught
  eval_every: 10
algo:
  teacher_coeff: 0.3
  teacher_decay: 1.0
