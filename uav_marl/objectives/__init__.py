"""Training objectives built on the modules: the MAT PPO loss."""

from uav_marl.objectives.mat_ppo import MATPPOLoss

__all__ = ["MATPPOLoss"]
