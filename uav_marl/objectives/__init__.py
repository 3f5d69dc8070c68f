"""Training objectives built on the modules: the MAT PPO loss and its chunked gradient."""

from uav_marl.objectives.chunked_gradient import (
    ChunkedGradient,
    default_chunk_frames,
    default_workers,
)
from uav_marl.objectives.mat_ppo import MATPPOLoss

__all__ = ["ChunkedGradient", "MATPPOLoss", "default_chunk_frames", "default_workers"]
