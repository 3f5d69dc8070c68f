"""What an evaluation writes (the end of a training run, ``uav-marl-eval``):
``eval_metrics.json`` (the score, the references, Table II, how the policy was taught) and
the Fig. 6 snapshots and GIF of the first greedy episode."""

from __future__ import annotations

import json
from pathlib import Path

import torch

from uav_marl.analysis import plotting
from uav_marl.config import Config
from uav_marl.evaluation.score import normalised_score, scored_metrics, table_two_metrics


def teacher_name(cfg: Config) -> str | None:
    """The name a run's teacher goes by (None: pure RL): ``warm_start.teacher``, and the
    relay's assignment where it is not the index order (``relay (matching)``: a teacher of
    its own, named so in logs and reports)."""
    teacher = cfg.warm_start.teacher
    assignment = cfg.warm_start.teacher_kwargs.get("assignment", "index")
    return teacher if teacher is None or assignment == "index" else f"{teacher} ({assignment})"


def teaching_record(cfg: Config, warm_start: dict | None = None) -> dict:
    """What ``eval_metrics.json`` says of how a trained policy was taught: ``teacher`` (the
    scripted policy of ``warm_start.teacher``, or None: pure RL), ``teacher_coeff`` (its term
    in the PPO loss; ``teacher_iterations`` too where the term ended after that iteration)
    and, for a warm-started run, ``warm_start`` (its summary without the
    per-round rows); ``relay_slot_feature`` true where the observation carried the relay's
    slots (a scripted input: the policy was told the relay's plan). A relay that matched
    its slots to the UAVs (``warm_start.teacher_kwargs.assignment=matching``) is the teacher
    ``relay (matching)``."""
    record = {"teacher": teacher_name(cfg), "teacher_coeff": cfg.algo.teacher_coeff}
    if cfg.algo.teacher_iterations is not None:
        record["teacher_iterations"] = cfg.algo.teacher_iterations
    if cfg.env.relay_slot_feature:
        record["relay_slot_feature"] = True
    if warm_start is not None:
        record["warm_start"] = {k: v for k, v in warm_start.items() if k != "rounds"}
    return record


def write_evaluation(
    policy,
    cfg: Config,
    out_dir: Path,
    *,
    episodes: int,
    seed: int,
    device: torch.device,
    figures: bool,
    gif: bool,
    sampled: bool = True,
    label: str = "checkpoint",
    record: dict | None = None,
    yardstick: dict | None = None,
) -> dict:
    """Run :func:`scored_metrics` (plus :func:`table_two_metrics`) and write
    ``eval_metrics.json`` and the Fig. 6 snapshots / GIF of the first greedy episode. ``label``
    names the policy in the JSON; ``record`` adds entries to it (:func:`teaching_record`).
    ``yardstick``: the best-known returns of these episodes
    (:func:`uav_marl.planning.yardstick.best_returns`), which add ``score_best`` (and
    ``sampled/score_best``), ``best/team_return_mean`` and ``planner/team_return_mean``."""
    metrics, episode = scored_metrics(
        policy, cfg, episodes=episodes, seed=seed, device=device, sampled=sampled
    )
    metrics.update(
        table_two_metrics(policy, cfg, metrics, episodes=episodes, seed=seed, device=device)
    )
    if yardstick is not None:
        best = sum(yardstick["best"]) / len(yardstick["best"])
        stay = metrics["stay/team_return_mean"]
        metrics["best/team_return_mean"] = best
        metrics["planner/team_return_mean"] = sum(yardstick["planner"]) / episodes
        metrics["score_best"] = normalised_score(metrics["team_return_mean"], stay, best)
        if "sampled/team_return_mean" in metrics:
            sampled_return = metrics["sampled/team_return_mean"]
            metrics["sampled/score_best"] = normalised_score(sampled_return, stay, best)
    swarm = {"n_uavs": cfg.env.n_uavs, "n_landmarks": cfg.env.n_landmarks}  # which it flew
    metrics = {
        "policy": label, "episodes": episodes, "seed": seed, "swarm": swarm, **(record or {}),
        **metrics,
    }  # fmt: skip
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "eval_metrics.json").write_text(json.dumps(metrics, indent=2))
    if figures:
        plotting.plot_snapshots(episode, out_dir / plotting.FIGURES["snapshots"])
        if gif:
            plotting.animate_episode(episode, out_dir / plotting.FIGURES["gif"])
    return metrics
