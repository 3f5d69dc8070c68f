backend: tensorboard
project: uav-marl
wandb_mode: offline
