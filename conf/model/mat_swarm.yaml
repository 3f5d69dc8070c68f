# MAT for the paper's swarm (`experiment=paper_mpe model=mat_swarm`): the
# authors' transformer made shallower, with a critic of its own (issue 28,
# docs/mat_paper_mpe/README.md). Attention-only blocks (no MLP sublayer) and one-Linear heads:
# on paper_mpe every extra layer between the observation and the logits slowed PPO at MAT's
# clip 0.05 (a 4-layer MLP as well), and the encoder's shared value head pulled the policy's
# embedding with the value loss. Attention across UAVs and the autoregressive decoder stay.
defaults:
  - mat
  - _self_

block_mlp: false
head_hidden: false
critic: mlp
