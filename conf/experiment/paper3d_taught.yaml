# @package _global_
# The paper's swarm in the air (experiment=paper3d: Table II's terms, a2g urban) *taught* by
# the air relay (one high hub shared by every chain, the chains low from it; issue 51,
# docs/three_d.md), the student on the paper's own observation: the plane's method
# (experiment=mission_taught) in the air. A slot head in front of the actor
# (model.slot_head=choice; in the air an AirSlotHead) works out each UAV's place in the air
# relay's tree from the observation, as two choices: its place (home, the hub, or landmark
# j's chain at step s of k) and the hub's (where UAV 0 is now, toward a landmark, one of 24
# bearings, the BS); the slot is rebuilt exactly from them. The relay teaches its actions and
# its tree at training time only (a warm start of the head on fresh 3-D layouts, clone +
# DAgger + critic, then PPO with the relay's cross-entropy held, algo.teacher_decay=1, and
# the head's term, algo.slot_coeff, on fresh layouts too); the policy reads the paper's
# observation alone. Every result of it is taught, never pure RL. Measured (MAT model=mat_swarm
# warm_start=relay_short, 45 min, 64 held-out episodes): coverage 0.852 / 0.820, connected
# 0.943 / 0.934 (seeds 0 / 1); taught by the relay at spacing 0.85
# (+warm_start.teacher_kwargs.spacing=0.85, a margin for the student's slot errors) 0.828 /
# 0.950, pretrained/paper3d (docs/three_d.md, the slot head in the air).
defaults:
  - paper3d
  - override /warm_start: relay

experiment:
  name: paper3d_taught
  eval_every: 10
model:
  slot_head: choice
  slot_cells: 256  # the tree is a harder choice than the plane's: 256 x 3 flies 0.78 / 0.90
  slot_depth: 3  # closed loop where 128 x 2 flies 0.70 / 0.91 (docs/three_d/air_slot_head)
algo:
  teacher_coeff: 0.3
  teacher_decay: 1.0
  slot_coeff: 1.0
  slot_fresh: 256  # the head's PPO term also on 256 states of fresh layouts per minibatch
warm_start:
  slot_steps: 4000  # the head alone on 1,024,000 states of fresh layouts before the clone
  slot_fit_fresh: 256  # and 256 of them beside every fit step's own states (the head's term)
