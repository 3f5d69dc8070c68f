# @package _global_
# The paper's swarm in the air (issue 43, docs/three_d.md): paper_mpe (Table II's swarm and
# weights, MPE actuation) flying in 3-D under Al-Hourani's urban air-to-ground channel (the
# UAV-UAV range in free space is l_wave; a landmark's footprint is widest, visit_radius, at
# 0.46 units of altitude; the BS link shortens with its elevation angle).
defaults:
  - paper_mpe
  - override /env/link: a2g

experiment:
  name: paper3d
env:
  dims: 3
  z_min: 0.0
  z_max: 3.0
