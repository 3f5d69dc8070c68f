# MultiAgentMLP actor and critic (model=mlp, what algo=mappo and algo=ippo build), shared
# across UAVs: the MAPPO paper's MPE sizes.
defaults:
  - mlp_schema
  - _self_

name: mlp
num_cells: 64
depth: 2
activation: relu
