"""Evaluation: batched episodes on fixed seeds, the score against the scripted references,
Table II's figures, and what an evaluation writes (``eval_metrics.json``, Fig. 6, the GIF).
The metrics themselves are those of the registry, :mod:`uav_marl.metrics`."""

from uav_marl.evaluation.record import teaching_record, write_evaluation
from uav_marl.evaluation.rollout import run_episodes
from uav_marl.evaluation.score import (
    TABLE_II_KEYS,
    TABLE_II_WEIGHTS,
    normalised_score,
    reference_metrics,
    scored_metrics,
    table_two_metrics,
)
from uav_marl.metrics import episode_metrics

__all__ = [
    "TABLE_II_KEYS",
    "TABLE_II_WEIGHTS",
    "episode_metrics",
    "normalised_score",
    "reference_metrics",
    "run_episodes",
    "scored_metrics",
    "table_two_metrics",
    "teaching_record",
    "write_evaluation",
]
