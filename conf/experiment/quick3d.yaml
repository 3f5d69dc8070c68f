# @package _global_
# The quick task in the air (issue 43, docs/three_d.md): experiment=quick's 3 UAVs and one
# landmark, flying in 3-D (altitude in [z_min, z_max], 7 actions) under Al-Hourani's urban
# air-to-ground channel: a landmark is visited within a footprint that is widest (visit_radius)
# at 0.91 units of altitude, the BS hears a UAV better the steeper it sees it, and UAVs hear
# each other in free space up to l_wave. Altitude is a decision: low enough to see the
# landmark, high enough to reach the BS. R_v is added (w_visit, as experiment=mission adds it
# to the paper's swarm): under quick's terms alone the relay's chain, spaced by the BS link's
# slant range (2.7 units) where R_u asks for l_wave (5), beats hovering by 46 of ~1,300 on 64
# episodes, too thin a scale to score against (docs/three_d.md).
defaults:
  - quick
  - override /env/link: a2g

experiment:
  name: quick3d
env:
  dims: 3
  z_min: 0.0
  z_max: 3.0
  w_visit: 300.0
