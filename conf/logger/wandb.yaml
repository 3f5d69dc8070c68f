# W&B: offline by default (no account needed); wandb_mode=online to sync.
backend: wandb
project: uav-marl
wandb_mode: offline
