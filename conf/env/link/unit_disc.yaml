# The paper's link rule (uav_marl.envs.links.UnitDisc): two nodes are linked iff closer than
# env.l_wave. The radio budget below only rates each link (SNR, Shannon capacity: the net/*
# routing metrics and the capacity term); it changes no link. Sources: uav_marl/envs/links.py.
defaults:
  - unit_disc_schema
  - _self_

tx_power_dbm: 20.0          # 100 mW, the 2.4 GHz ISM EIRP limit in Europe (ETSI EN 300 328)
frequency_hz: 2.4e9         # the 2.4 GHz ISM band
bandwidth_hz: 2.0e7         # one IEEE 802.11 channel
noise_figure_db: 7.0        # a typical receiver; thermal noise -174 dBm/Hz
path_loss_exponent: 2.5     # 2: free space; measured air-to-air / air-to-ground 2 to 3.5
metres_per_unit: 100.0      # l_wave = 5 is 500 m
reference_distance_m: 1.0   # d0 of the log-distance model
