# @package _global_
# The mission (experiment=mission: the paper's swarm under the MPE actuation, Table II's terms
# and R_v) *taught* by the scripted relay, the student on the paper's own observation (issue 49,
# docs/mission_imitation/slot_head.md): a slot head in front of the actor works out each UAV's place
# in the relay's chains as a choice (home, or landmark j at a hop fraction: model.slot_head=choice,
# the slot rebuilt exactly from the observation), and the actor acts on the observation and that
# slot. The relay teaches its actions and its allocation at training time only (a warm start of
# clone + DAgger + critic, then PPO with the relay's cross-entropy decaying and the head's
# cross-entropy to the allocation, algo.slot_coeff); the policy reads the paper's observation
# alone. Every result of it is taught, never pure RL. The slot-input variant (the relay's slots
# in the observation, a scripted input) is experiment=mission_slots. Measured (64 held-out
# episodes, seed 0): the warm start alone flies the mission (MAPPO 2 x 64: coverage 0.875,
# connected 0.980 in 456 s; MAT model=mat_swarm warm_start=relay_short: 0.852 / 0.974); after
# 45 min of PPO MAT 0.828 / 0.933, MAPPO lost the chain once the relay's term had decayed
# (0.633 / 0.455); with the term held (algo.teacher_decay=1) both keep it: MAPPO IQM 0.85 /
# 0.96 over 3 seeds, MAT 0.88 / 0.95 over 2 (seed 1: pretrained/mission, 0.898 / 0.943).
# Without the head's fresh layouts (the three slot_* keys below) the head fits the rollouts'
# few layouts and forgets the rest.
defaults:
  - mission
  - override /warm_start: relay

experiment:
  name: mission_taught
  eval_every: 10
model:
  slot_head: choice
algo:
  teacher_coeff: 0.3
  teacher_decay: 0.995
  slot_coeff: 1.0
  slot_fresh: 256  # the head's PPO term also on 256 states of fresh layouts per minibatch
warm_start:
  slot_steps: 4000  # the head alone on 1,024,000 states of fresh layouts before the clone
  slot_fit_fresh: 256  # and 256 of them beside every fit step's own states (the head's term)
