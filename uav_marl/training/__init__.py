"""Training: the loop (:mod:`~uav_marl.training.loop`), the PPO update and its contract with a
loss (:mod:`~uav_marl.training.update`), checkpoints (:mod:`~uav_marl.training.checkpoint`),
resume (:mod:`~uav_marl.training.resume`), stopping on signals
(:mod:`~uav_marl.training.signals`), the logs (:mod:`~uav_marl.training.run_log`), the
config checks (:mod:`~uav_marl.training.validate`), the warm start from a scripted teacher
(:mod:`~uav_marl.training.teaching`) and the curriculum
(:mod:`~uav_marl.training.curriculum`)."""

from uav_marl.training.checkpoint import TrainingState, load_checkpoint, load_policy
from uav_marl.training.loop import Learner, iterations, train
from uav_marl.training.update import PPOLoss, ppo_update

__all__ = [
    "Learner",
    "PPOLoss",
    "TrainingState",
    "iterations",
    "load_checkpoint",
    "load_policy",
    "ppo_update",
    "train",
]
