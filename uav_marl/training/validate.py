"""Checks of the training config for the keys no constructor sees (the others are checked
where they are used), and what ``uav-marl-train`` can return to a sweeper."""

from __future__ import annotations

import math

from uav_marl.analysis.time_to_score import OBJECTIVES as TIME_OBJECTIVES
from uav_marl.checks import check_range
from uav_marl.config import Config
from uav_marl.training.curriculum import Curriculum
from uav_marl.training.lr_schedule import check_lr_schedule
from uav_marl.training.teaching import check_warm_start

LOGGER_BACKENDS = ("csv", "tensorboard", "wandb")

# What uav-marl-train returns to a sweeper (experiment.objective): figures of the final
# greedy evaluation; table2/* are measured with the paper's reward weights whatever the run's;
# <seconds|frames>_to_score_<0.5|1.0>: the run's time-to-score (lower is better,
# uav_marl.time_to_score).
OBJECTIVES = (
    "table2/score",
    "table2/coverage_final",
    "table2/team_return_mean",
    "score",
    "coverage_final",
    "team_return_mean",
    "episode_reward_mean",
    *TIME_OBJECTIVES,
)


def validate(cfg: Config) -> None:
    """Range checks for the keys no constructor sees (the others are checked where used)."""
    for name, value, minimum in (
        ("collector.num_envs", cfg.collector.num_envs, 1),
        ("collector.steps_per_env", cfg.collector.steps_per_env, 1),
        ("experiment.iterations", cfg.experiment.iterations, 1),
        ("experiment.checkpoint_every", cfg.experiment.checkpoint_every, 1),
        ("experiment.eval_episodes", cfg.experiment.eval_episodes, 0),
        ("experiment.eval_every", cfg.experiment.eval_every, 0),
        ("experiment.torch_threads", cfg.experiment.torch_threads, 0),
        ("algo.epochs", cfg.algo.epochs, 1),
        ("algo.minibatches", cfg.algo.minibatches, 1),
        ("algo.gradient_workers", cfg.algo.gradient_workers, 0),
    ):
        check_range(name, value, minimum, integer=True)
    check_lr_schedule(cfg.algo)
    stop = cfg.experiment.stop_at_score
    if stop is not None and not cfg.experiment.eval_every:
        raise ValueError(
            f"experiment.stop_at_score={stop} needs experiment.eval_every >= 1 (the greedy "
            "evaluations that decide it), got eval_every=0"
        )
    if stop is not None and not math.isfinite(stop):
        raise ValueError(f"experiment.stop_at_score must be a finite score or null, got {stop}")
    budget = cfg.experiment.time_budget_s
    if budget is not None and not (math.isfinite(budget) and budget > 0):
        raise ValueError(
            f"experiment.time_budget_s must be a number of seconds > 0 or null, got {budget}"
        )
    if cfg.experiment.eval_every and not cfg.experiment.eval_episodes:
        raise ValueError(
            "experiment.eval_every needs experiment.eval_episodes >= 1 (the episodes of each "
            f"evaluation), got eval_episodes=0 with eval_every={cfg.experiment.eval_every}"
        )
    chunk = cfg.algo.chunk_frames
    if chunk is not None and (isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 0):
        raise ValueError(
            f"algo.chunk_frames must be null (the device's default) or an integer >= 0, "
            f"got {chunk!r}"
        )
    frames = cfg.collector.num_envs * cfg.collector.steps_per_env
    if frames % cfg.algo.minibatches:
        raise ValueError(
            f"algo.minibatches ({cfg.algo.minibatches}) must divide the frames per iteration "
            f"(collector.num_envs * collector.steps_per_env = {frames})"
        )
    for name in ("lr", "adam_eps", "max_grad_norm"):
        check_range(f"algo.{name}", getattr(cfg.algo, name), 0, low_open=True)
    if cfg.experiment.objective not in OBJECTIVES:
        raise ValueError(
            f"experiment.objective must be one of {OBJECTIVES}, got {cfg.experiment.objective!r}"
        )
    check_warm_start(cfg)
    Curriculum.check(cfg.curriculum)
    if cfg.curriculum.name == "greedy" and cfg.curriculum.seed == cfg.experiment.eval_seed:
        raise ValueError(
            f"curriculum.seed ({cfg.curriculum.seed}) must differ from experiment.eval_seed: "
            "the greedy stage evaluation steers training, the evaluation seeds stay held out"
        )
    if cfg.logger.backend not in LOGGER_BACKENDS:
        raise ValueError(
            f"logger.backend must be one of {LOGGER_BACKENDS}, got {cfg.logger.backend!r}"
        )
