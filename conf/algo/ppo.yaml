# MAT's PPO, the authors' MPE settings.
name: ppo
clip_epsilon: 0.05
entropy_coeff: 0.01
critic_coeff: 1.0
huber_delta: 10.0
clip_value_loss: true
gamma: 0.99
lmbda: 0.95
value_norm: true
normalize_advantage: true
lr: 7.0e-4
adam_eps: 1.0e-5
max_grad_norm: 10.0
epochs: 10
minibatches: 1
# Speed only, same update: each minibatch's gradient is accumulated over chunks of at most
# chunk_frames frames (0 = one pass): on a 2-core CPU 3200 frames per chunk runs an epoch
# of 25,600 frames ~1.6x faster than one pass, at 0.7 GB instead of 2 GB peak.
chunk_frames: 3200
