"""Training objectives built on the modules: MAT's PPO loss, TorchRL's MAPPO / IPPO losses on
the same update schedule, and the chunked gradient."""

from uav_marl.objectives.chunked_gradient import (
    ChunkedGradient,
    default_chunk_frames,
    default_workers,
)
from uav_marl.objectives.mat_ppo import MATPPOLoss
from uav_marl.objectives.multiagent_ppo import PerIterationIPPOLoss, PerIterationMAPPOLoss

__all__ = [
    "ChunkedGradient",
    "MATPPOLoss",
    "PerIterationIPPOLoss",
    "PerIterationMAPPOLoss",
    "default_chunk_frames",
    "default_workers",
]
