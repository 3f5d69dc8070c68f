# @package _global_
# The mission (experiment=mission: the paper's swarm under the MPE actuation, Table II's terms
# and R_v) *taught* by the scripted relay through a student that observes the relay's slots
# (issue 42; experiment=mission_taught before issue 49, docs/mission_imitation/README.md): the paper's observation plus, per UAV, where the
# relay's allocation puts it (env.relay_slot_feature, a scripted input), a warm start from the
# relay (clone + DAgger + critic), then PPO with the relay's cross-entropy decaying. Every
# result of it is taught and observes the relay's slots: never pure RL on the paper's
# observation.
defaults:
  - mission
  - override /warm_start: relay

experiment:
  name: mission_slots
  eval_every: 10
env:
  relay_slot_feature: true
algo:
  teacher_coeff: 0.3
  teacher_decay: 0.995
