# Path loss, noise and interference (uav_marl.envs.links.Sinr): linked iff the SINR of both
# directions reaches threshold_db; by default the threshold is derived so that with no
# interference the range is exactly env.l_wave (the paper's geometry is the limiting case).
# env/link=sinr env.link.activity=0.3 ...; sources of the defaults: uav_marl/envs/links.py.
defaults:
  - sinr_schema
  - _self_

tx_power_dbm: 20.0
frequency_hz: 2.4e9
bandwidth_hz: 2.0e7
noise_figure_db: 7.0
path_loss_exponent: 2.5
metres_per_unit: 100.0
reference_distance_m: 1.0
activity: 0.1               # the chance that a node transmits at a given time, [0, 1]
carrier_sense: 1.0          # nodes within carrier_sense * range of a transmitter defer (CSMA); 0: ALOHA
threshold_db: null          # null: derived (6.5 dB with these defaults)
