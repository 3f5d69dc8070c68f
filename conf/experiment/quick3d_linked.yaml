# @package _global_
# quick3d with the links priced (issue 51 item 4, docs/three_d.md): on quick3d a lone scout
# (one UAV to the landmark, the others at the BS) returns more than the air relay's chain
# (docs/three_d/scout: score 1.18 on the relay's scale, coverage 1.00, connected 0.95): its
# R_c of -85 an episode costs less than the 335 of R_b and R_u the chain pays, and pure-RL
# MAT learned that scout. At 8 times the paper's connectivity weight (limit (n + 1) / 2 = 12)
# the scout's cut-off steps cost 680 and it scores 0.75, the chain 1: the relay's mission is
# the better of the two. The other terms are quick3d's.
defaults:
  - quick3d

experiment:
  name: quick3d_linked
env:
  w_connectivity: 96.0
