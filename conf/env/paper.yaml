# Table II of the paper: n = 6, m = 2, L_wave = 5, a = 0.5, limit = 13, 100 steps,
# velocity decay 0.75, dt = 0.1. Terminal speed a*dt/(1-decay) = 0.2 units/s, i.e.
# 0.02 units per step: about 2 units in a 100-step episode.
defaults:
  - link: unit_disc
  - _self_

n_uavs: 6
n_landmarks: 2
l_wave: 5.0
# link: the link model, a group of its own (env/link=unit_disc, the paper, or env/link=sinr)
limit: 13.0
accel: 0.5
velocity_decay: 0.75
dt: 0.1
max_steps: 100
bs_radius: 0.5
visit_radius: 0.5
w_landmark: 1.0
w_separation: 1.0
w_connectivity: null  # paper: limit * (n + 1) / 2
w_base: null          # paper: L_wave
# Not in the paper: R_cap, each landmark's rate to the BS short of capacity_rate (bit/s)
w_capacity: 0.0
capacity_rate: 1.0e8
# Not in the paper: R_v, each landmark once, at its first visit (w_visit paid to every UAV);
# R_d, per step the landmarks heard at the BS (served by their nearest UAV, within range of
# it, routed to the BS): 1 each with delivery_rate 0, else min(rate, delivery_rate) /
# delivery_rate (bit/s)
w_visit: 0.0
w_delivery: 0.0
delivery_rate: 0.0
# false: each UAV its own reward (the paper's text); true: every UAV the team's mean reward
# (MPE's cooperative scenarios). Team returns and the score are the same either way.
shared_reward: false
agent_id: true
# true: t / max_steps appended to each observation (how long the episode has left)
time_feature: false
relay_slot_feature: false  # opt-in: the relay's slot as an observation (a scripted feature)
# 3: in the air (altitude z in [z_min, z_max], two more actions: up, down), with
# env/link=a2g the air-to-ground channel (docs/three_d.md); 2: the paper's plane.
dims: 2
z_min: 0.0
z_max: 3.0
# true: positions / limit and velocities / terminal speed in the observation (order 1, like
# the flags and ids); false: world units.
normalize_observations: false
check_actions: true
