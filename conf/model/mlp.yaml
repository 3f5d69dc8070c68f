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
# A slot head in front of the actor (a taught run: the teacher's allocation trains it):
# none | choice (home, or landmark j at a hop fraction: the slot rebuilt exactly from the
# observation) | coordinate (a regression); an MLP of slot_depth x slot_cells with LayerNorm
slot_head: none
slot_cells: 128
slot_depth: 2
# what the head reads: observation (all of it) | geometry (the landmarks where they are, their
# flags and the UAV's id, read off the observation)
slot_inputs: observation
# How the actor reads the observation (behind the slot head): flat (as it is) | entity (self,
# landmark and other-UAV tokens with attention pooling, entity_embed features per token: no
# weight tied to the number of UAVs or landmarks; the one-hot id is not read)
encoder: flat
entity_embed: 64
