# @package _global_
# The paper's swarm (paper_mpe: Table II swarm and weights, MPE actuation) *taught* by the
# scripted relay: a warm start (clone + DAgger rounds + critic, uav_marl/training/teaching/dagger.py), then
# PPO with the relay's cross-entropy on every batch, its weight decaying so that PPO can
# pass the teacher. Every result of it is a taught result, never pure RL (README, "Teachers").
defaults:
  - paper_mpe
  - override /warm_start: relay

experiment:
  name: paper_mpe_taught
  iterations: 700
  eval_every: 10
algo:
  teacher_coeff: 0.3
  teacher_decay: 0.995
