# Packet-level replay config: `uav-marl-netsim` (uav_marl/cli/netsim.py). A policy flies the
# held-out episodes (policy=hovering... as uav-marl-eval: policy=stay|relay|planner with
# preset=<experiment> or env=..., or checkpoint=<run dir>), then each episode is replayed in
# ns-3 (802.11g ad hoc, routing=aodv|olsr|dsdv, constant-rate UDP from every landmark to the
# BS): netsim.json, netsim.md and netsim.png in the run dir. Needs the ns3 extra:
# pip install -e ".[ns3]".
defaults:
  - base_netsim_config
  - env: paper
  - planner: cem
  - _self_

hydra:
  run:
    dir: outputs/netsim/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: outputs/multirun/netsim/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
  job:
    chdir: false
