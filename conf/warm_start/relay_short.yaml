# The relay's warm start (warm_start=relay) in fewer gradient steps: 3 DAgger rounds and 1 critic
# round of 200 steps each, 1,000 in all (issue 42 item 1, docs/mission_imitation/README.md): on
# experiment=mission_slots (the slot input), MAT model=mat_swarm reached the relay's coverage (0.906) and
# connectivity (1.00) on the 64 held-out episodes in 428 s on one CPU thread, where relay's 10
# rounds of 300 steps took 1,467-2,255 s. Every run with it is a *taught* run, never pure RL.
defaults:
  - relay
  - _self_

rounds: 3
critic_rounds: 1
steps: 200
