"""The metric registry: one entry per metric of a rollout, read by everything that shows one.

A :class:`Metric` says how the metric is computed from a rollout (batched tensor code on the
``next`` TensorDict ``[B, T]``), how it aggregates (over finished episodes or over steps;
one figure, or one per UAV), and how it is labelled. :func:`episode_metrics` computes every
entry of :data:`METRICS`; the evaluation, the training logs (``train/*`` and the ``eval/*``
curves), ``uav-marl-report``, ``uav-marl-sweep-summary`` and the training-metrics figure
read the entries and their flags, so adding a metric is one entry here (and its test).

The score (0 hovering at the BS, 1 the scripted relay) is not a rollout metric: it is
derived from ``team_return_mean`` and the references' (:mod:`uav_marl.evaluation.score`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch
from tensordict import TensorDictBase

from uav_marl.envs import REWARD_TERMS

EPISODE_REWARD_KEY = ("agents", "episode_reward")  # written by the env's RewardSum transform


@dataclass(frozen=True)
class Metric:
    """One metric of a rollout.

    Args:
        name: its key in the logs (``train/<name>``, ``eval/<name>``) and in
            ``eval_metrics.json``.
        label: what a table column or a plot says.
        compute: ``(next, done) -> values``: ``next`` is the rollout's ``next`` TensorDict
            ``[B, T]``, ``done`` its episode-end mask ``[B, T]``; the values to aggregate
            (``[episodes, ...]`` for ``over="episodes"``, any shape for ``"steps"``).
        over: ``"episodes"`` (finished episodes only: absent when none finished) or
            ``"steps"`` (every step of the rollout).
        per_uav: aggregate to one figure per UAV (a list: values ``[episodes, n, 1]``)
            instead of one.
        summary: also measured for the scripted references and for sampled actions in every
            evaluation (``<stay|relay|sampled>/<name>``).
        column: a column of the report, the sweep summary and the ``eval/*`` curves during
            training, by its field name in ``report.csv`` (None: not a column).
        short: its table header (the report's Markdown, the sweep summary); default: the
            label.
        panel: a panel of the training-metrics figure (the ``train/*`` curve).
    """

    name: str
    label: str
    compute: Callable[[TensorDictBase, torch.Tensor], torch.Tensor]
    over: str = "steps"
    per_uav: bool = False
    summary: bool = False
    column: str | None = None
    short: str | None = None
    panel: bool = False

    def __post_init__(self):
        if self.over not in ("episodes", "steps"):
            raise ValueError(f"Metric.over must be 'episodes' or 'steps', got {self.over!r}")

    @property
    def header(self) -> str:
        """What a table column of it says."""
        return self.short or self.label

    def aggregate(self, nxt: TensorDictBase, done: torch.Tensor) -> float | list[float]:
        """The metric of one rollout: the mean of :attr:`compute`'s values (per UAV with
        :attr:`per_uav`)."""
        values = self.compute(nxt, done)
        if self.per_uav:
            return values.mean(0).squeeze(-1).tolist()
        return float(values.mean())


def _episode_rewards(nxt: TensorDictBase, done: torch.Tensor) -> torch.Tensor:
    return nxt.get(EPISODE_REWARD_KEY)[done]  # [episodes, n, 1]


def _term(name: str) -> Callable[[TensorDictBase, torch.Tensor], torch.Tensor]:
    return lambda nxt, done: nxt.get(("agents", "reward_terms", name))


METRICS: tuple[Metric, ...] = (
    Metric(
        "episode_reward_mean",
        "episode reward per UAV (Fig. 4)",
        _episode_rewards,
        over="episodes",
        summary=True,
    ),
    Metric(
        "episode_reward_per_uav",
        "episode reward of each UAV (Fig. 5)",
        _episode_rewards,
        over="episodes",
        per_uav=True,
    ),
    Metric(
        "coverage_final",
        "landmarks visited by the end of an episode",
        lambda nxt, done: nxt.get("coverage")[done],
        over="episodes",
        summary=True,
        column="coverage",
        short="coverage",
        panel=True,
    ),
    *(
        Metric(f"term_per_step/{term}", f"{term} term (unweighted, per UAV and step)", _term(term))
        for term in REWARD_TERMS
    ),
    Metric(
        "reward_per_step",
        "reward per UAV and step",
        lambda nxt, done: nxt.get(("agents", "reward")),
    ),
    Metric(
        "connected_rate",
        "steps with every UAV connected to the BS",
        lambda nxt, done: nxt.get("connected").float(),
        summary=True,
        column="connected",
        short="connected",
        panel=True,
    ),
    Metric(
        "n_flying_mean",
        "UAVs away from the BS (mean over steps)",
        lambda nxt, done: nxt.get("n_flying").float(),
        summary=True,
        column="flying",
        short="UAVs away",
        panel=True,
    ),
    Metric(
        "team_return_mean",
        "team return",
        lambda nxt, done: _episode_rewards(nxt, done).sum((-2, -1)),
        over="episodes",
        summary=True,
        column="return",
        short="team return",
    ),
)
BY_NAME = {metric.name: metric for metric in METRICS}
# What every evaluation also measures for the references and for sampled actions.
SUMMARY = tuple(m.name for m in METRICS if m.summary)
# The columns of the report and the sweep summary, and the eval/* curves of a training run.
COLUMNS = tuple(m for m in METRICS if m.column is not None)


def episode_metrics(data: TensorDictBase) -> dict[str, float | list[float]]:
    """Every metric of :data:`METRICS` over a rollout ``[B, T]`` (those over episodes only
    when an episode finished in it, with ``episodes``: how many did).

    ``episode_reward_mean``: the return of finished episodes averaged over episodes and UAVs
    (the paper's Fig. 4); ``team_return_mean``: its sum over UAVs, averaged over episodes (the
    same with or without ``shared_reward``); ``episode_reward_per_uav`` (Fig. 5);
    ``term_per_step/<k>``: the mean unweighted reward term per UAV and step;
    ``connected_rate``, ``n_flying_mean``: per-step means; ``coverage_final``: the landmarks
    visited at the end of finished episodes.
    """
    nxt = data.get("next")
    done = nxt.get("done").squeeze(-1)
    finished = bool(done.any())
    metrics: dict[str, float | list[float]] = {}
    for metric in METRICS:
        if metric.over == "episodes" and not finished:
            continue
        metrics[metric.name] = metric.aggregate(nxt, done)
    if finished:
        metrics["episodes"] = int(done.sum())
    return metrics
