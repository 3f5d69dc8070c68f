# MultiAgentMLP actor and critic (model=mlp, what algo=mappo and algo=ippo build), shared
# across UAVs: the MAPPO paper's MPE sizes, normalisation and initialisation.
defaults:
  - mlp_schema
  - _self_

name: mlp
num_cells: 64
depth: 2
activation: relu  # relu | tanh | gelu (MAT's)
layer_norm: true  # on the input features and in every hidden layer
orthogonal_init: true  # gain 0.01 on the policy's logits, 1 on the value, sqrt(2) hidden
