env:
  n_uavs: 6
  n_landmarks: 2
  l_wave: 5.0
  limit: 13.0
  accel: 5.0
  velocity_decay: 0.75
  dt: 0.1
  max_steps: 100
  bs_radius: 0.5
  visit_radius: 0.5
  w_landmark: 1.0
  w_separation: 1.0
  w_connectivity: null
  w_base: null
  shared_reward: true
  agent_id: true
  normalize_observations: true
  check_actions: true
algo:
  name: mappo
  clip_epsilon: 0.2
  entropy_coeff: 0.01
  critic_coeff: 0.5
  gamma: 0.99
  lmbda: 0.95
  value_norm: true
  value_norm_beta: 0.9
  normalize_advantage: true
  lr: 0.0007
  adam_eps: 1.0e-05
  max_grad_norm: 10.0
  epochs: 5
  minibatches: 4
  chunk_frames: null
  gradient_workers: 0
  teacher_coeff: 0.3
  teacher_decay: 0.995
  loss_critic_type: l2
  clip_value_loss: true
model:
  name: mlp
  num_cells: 128
  depth: 2
  activation: relu
  layer_norm: true
  orthogonal_init: true
collector:
  num_envs: 64
  steps_per_env: 100
logger:
  backend: csv
  project: uav-marl
  wandb_mode: offline
experiment:
  name: paper_mpe_taught
  iterations: 3000
  seed: 0
  device: auto
  torch_threads: 1
  checkpoint_every: 25
  eval_episodes: 32
  eval_seed: 12345
  eval_every: 10
  figures: true
  gif: true
  progress: false
  objective: table2/score
warm_start:
  teacher: relay
  teacher_frames: 102400
  rounds: 8
  round_frames: 12800
  critic_rounds: 2
  steps: 600
  minibatch: 2048
  lr: 0.0007
  critic_coeff: 1.0
  eval_episodes: 32
curriculum:
  name: null
  start: 0.3
  iterations: 500
  threshold: 0.8
  step: 0.1
resume: null
compile: false
