checkpoint: /work/qexp/runs/quick_unit_disc_s0
policy: null
env:
  n_uavs: 6
  n_landmarks: 2
  l_wave: 5.0
  link:
    name: unit_disc
    tx_power_dbm: 20.0
    frequency_hz: 2400000000.0
    bandwidth_hz: 20000000.0
    noise_figure_db: 7.0
    path_loss_exponent: 2.5
    metres_per_unit: 100.0
    reference_distance_m: 1.0
  limit: 13.0
  accel: 0.5
  velocity_decay: 0.75
  dt: 0.1
  max_steps: 100
  bs_radius: 0.5
  visit_radius: 0.5
  w_landmark: 1.0
  w_separation: 1.0
  w_connectivity: null
  w_base: null
  w_capacity: 0.0
  capacity_rate: 100000000.0
  shared_reward: false
  agent_id: true
  normalize_observations: false
  check_actions: true
sampled: true
episodes: 64
seed: 12345
device: auto
figures: true
gif: false
overrides:
  link:
    name: sinr
    activity: 0.1
