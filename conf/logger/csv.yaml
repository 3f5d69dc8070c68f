backend: csv
project: uav-marl
wandb_mode: offline
