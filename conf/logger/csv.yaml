# CSV only (offline, no account). The CSV logger always runs: the figures read it.
backend: csv
project: uav-marl
wandb_mode: offline
