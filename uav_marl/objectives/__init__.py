"""Training objectives built on the modules: MAT's PPO loss, TorchRL's MAPPO / IPPO losses on
the same update schedule, the chunked gradient, and a teacher's actions (and
allocation) as loss terms."""

from uav_marl.objectives.chunked_gradient import (
    ChunkedGradient,
    default_chunk_frames,
    default_workers,
)
from uav_marl.objectives.mat_ppo import MATPPOLoss
from uav_marl.objectives.multiagent_ppo import PerIterationIPPOLoss, PerIterationMAPPOLoss
from uav_marl.objectives.teacher import (
    TEACHER_ACTION_KEY,
    TEACHER_SLOT_CLASS_KEY,
    TEACHER_SLOT_KEY,
    TeacherRegularisedLoss,
    greedy_agreement,
    own_greedy_actions,
    slot_head_loss,
    teacher_log_likelihood,
)

__all__ = [
    "TEACHER_ACTION_KEY",
    "TEACHER_SLOT_CLASS_KEY",
    "TEACHER_SLOT_KEY",
    "TeacherRegularisedLoss",
    "ChunkedGradient",
    "MATPPOLoss",
    "PerIterationIPPOLoss",
    "PerIterationMAPPOLoss",
    "default_chunk_frames",
    "default_workers",
    "greedy_agreement",
    "own_greedy_actions",
    "slot_head_loss",
    "teacher_log_likelihood",
]
