# Air-to-ground links for env.dims=3 (uav_marl.envs.links.AirToGround): free-space path loss
# between UAVs, Al-Hourani et al. (2014)'s mean air-to-ground loss (free space plus the
# environment's excess at the elevation angle) between a UAV and the ground (the BS, the
# landmarks). One budget, derived so that the UAV-UAV range is exactly env.l_wave; a landmark
# is visited within a footprint whose radius at the optimal altitude is env.visit_radius.
# Sources of the constants: uav_marl/envs/air_to_ground.py; docs/three_d.md.
defaults:
  - a2g_schema
  - _self_

environment: urban          # suburban | urban | dense_urban | highrise (Al-Hourani's four)
tx_power_dbm: 20.0
frequency_hz: 2.4e9         # the budget's figures; the optimal elevation does not depend on it
bandwidth_hz: 2.0e7
noise_figure_db: 7.0
path_loss_exponent: 2.0     # free space between UAVs (the only value a2g takes)
metres_per_unit: 100.0
reference_distance_m: 1.0
activity: 0.0               # > 0: interference as env/link=sinr computes it (0: none)
carrier_sense: 1.0
threshold_db: null          # null: derived, the UAV-UAV range in free space is env.l_wave
