"""The metric registry: one entry per metric of a rollout, read by everything that shows one.

A :class:`Metric` says how the metric is computed from a rollout (batched tensor code on the
``next`` TensorDict ``[B, T]``), how it aggregates (over finished episodes or over steps;
one figure, or one per UAV), and how it is labelled. :func:`episode_metrics` computes every
entry of :data:`METRICS`; the evaluation, the training logs (``train/*`` and the ``eval/*``
curves), ``uav-marl-report``, ``uav-marl-sweep-summary`` and the training-metrics figure
read the entries and their flags, so adding a metric is one entry here (and its test).

The routing metrics (``net/*``, :mod:`uav_marl.envs.network`) need the env's link model:
:func:`episode_metrics` computes them when it is given one, over every step of the rollout
at once, and adds them to the ``next`` TensorDict under ``("network", key)`` for their
entries to read.

The score (0 hovering at the BS, 1 the scripted relay) is not a rollout metric: it is
derived from ``team_return_mean`` and the references' (:mod:`uav_marl.evaluation.score`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch
from tensordict import TensorDictBase

from uav_marl.envs import REWARD_TERMS
from uav_marl.envs.dynamics import on_ground
from uav_marl.envs.links import LinkModel
from uav_marl.envs.network import network_state
from uav_marl.envs.rewards import OPTIONAL_TERMS
from uav_marl.planning.relay_bound import AirSpacing, minimum_uavs, spacing_range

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
        network: computed from the routing metrics (``("network", key)`` of ``next``), so
            only where the link model is known (:func:`episode_metrics`'s ``link``).
        requires: a key of ``next`` without which the metric is left out (e.g. the
            ``capacity`` reward term, there when ``w_capacity`` is on); None: always there.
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
    network: bool = False
    requires: tuple[str, ...] | None = None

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


def _network(key: str, scale: float = 1.0, reachable: bool = False):
    """``("network", key)`` of every step (times ``scale``); with ``reachable``, of the UAVs
    that reach the BS only (hop count >= 0)."""

    def compute(nxt: TensorDictBase, done: torch.Tensor) -> torch.Tensor:
        values = nxt.get(("network", key)).to(torch.float32) * scale
        return values[nxt.get(("network", "hops")) >= 0] if reachable else values

    return compute


MBIT = 1e-6  # bit/s -> Mbit/s


def _running_min_per_episode(values: torch.Tensor, done: torch.Tensor) -> torch.Tensor:
    """The running minimum along ``T`` of ``values`` ``[B, T, *F]``, restarted after every
    step where ``done`` ``[B, T]`` is set (a new episode), in one ``cummin``: each episode's
    values are shifted down by more than their whole range per episode before it, so the
    earlier episodes never win."""
    wide = values.to(torch.float64)
    episode = (done.cumsum(1) - done.long()).to(torch.float64)  # [B, T]: index of the episode
    episode = episode.view(*episode.shape, *([1] * (values.dim() - 2)))
    span = float(wide.max() - wide.min()) + 1.0 if wide.numel() else 1.0
    shifted = wide - span * episode
    return (shifted.cummin(1).values + span * episode).to(values.dtype)


def closest_approach(nxt: TensorDictBase, done: torch.Tensor) -> torch.Tensor:
    """``[episodes, m]``: per landmark, the smallest distance of any UAV to it after any step
    of the episode (0.5 or less when it was visited under the default ``visit_radius``)."""
    pos = nxt.get(("agents", "position"))  # [B, T, n, D]
    landmarks = on_ground(nxt.get("landmark_position"), pos.shape[-1])  # [B, T, m, D]
    nearest = (pos.unsqueeze(-2) - landmarks.unsqueeze(-3)).norm(dim=-1).amin(-2)  # [B, T, m]
    return _running_min_per_episode(nearest, done)[done]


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
    *(
        Metric(
            f"term_per_step/{term}",
            f"{term} term (unweighted, per UAV and step; with w_{term})",
            _term(term),
            requires=("agents", "reward_terms", term),
        )
        for term in OPTIONAL_TERMS
    ),
    Metric(
        "reward_per_step",
        "reward per UAV and step",
        lambda nxt, done: nxt.get(("agents", "reward")),
    ),
    Metric(
        "landmark_approach",
        "closest approach of a UAV to a landmark in an episode (mean over landmarks)",
        closest_approach,
        over="episodes",
        summary=True,
        column="approach",
        short="closest approach",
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
        "net/hops",
        "hops to the BS (connected UAVs, shortest path)",
        _network("hops", reachable=True),
        network=True,
        summary=True,
        column="hops",
        short="hops",
        panel=True,
    ),
    Metric(
        "net/bottleneck_mbps",
        "widest path of a UAV to the BS, Mbit/s (0: cut off)",
        _network("bottleneck", MBIT),
        network=True,
        summary=True,
    ),
    Metric(
        "net/landmark_capacity_mbps",
        "landmark rate to the BS, Mbit/s",
        _network("landmark_capacity", MBIT),
        network=True,
        summary=True,
        column="landmark_mbps",
        short="landmark Mbit/s",
        panel=True,
    ),
    Metric(
        "net/landmark_heard",
        "share of landmark-steps heard at the BS (the landmark's nearest UAV within reach of it "
        "and routed to the BS: what R_d pays)",
        lambda nxt, done: (nxt.get(("network", "landmark_capacity")) > 0).float(),
        network=True,
        summary=True,
    ),
    Metric(
        "net/landmark_route_mbps",
        "route of each landmark's nearest UAV to the BS, Mbit/s",
        _network("landmark_route", MBIT),
        network=True,
    ),
    Metric(
        "excess_uavs",
        "UAVs away at the end of an episode beyond what reaching the open landmarks needs (a "
        "UAV at each, relays on the spanning tree over them and the BS, spaced at the chain range "
        "in the air; at most the swarm)",
        lambda nxt, done: (nxt.get("n_flying") - nxt.get(("network", "min_uavs")))[done].float(),
        over="episodes",
        network=True,
        summary=True,
        column="excess",
        short="excess UAVs",
    ),
    Metric(
        "excess_uavs_mission",
        "UAVs away at the end beyond what holding a chain to every landmark needs (a UAV at "
        "each, relays on the spanning tree over all of them and the BS; at most the swarm): "
        "the whole mission's relay-placement bound, where excess_uavs counts the open landmarks",
        lambda nxt, done: (nxt.get("n_flying") - nxt.get(("network", "mission_uavs")))[
            done
        ].float(),
        over="episodes",
        network=True,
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


def episode_metrics(
    data: TensorDictBase,
    link: LinkModel | None = None,
    tree_spacing: float | AirSpacing | None = None,
) -> dict[str, float | list[float]]:
    """Every metric of :data:`METRICS` over a rollout ``[B, T]`` (those over episodes only
    when an episode finished in it, with ``episodes``: how many did; the routing metrics
    ``net/*`` only with the env's ``link`` model).

    ``episode_reward_mean``: the return of finished episodes averaged over episodes and UAVs
    (the paper's Fig. 4); ``team_return_mean``: its sum over UAVs, averaged over episodes (the
    same with or without ``shared_reward``); ``episode_reward_per_uav`` (Fig. 5);
    ``term_per_step/<k>``: the mean unweighted reward term per UAV and step;
    ``connected_rate``, ``n_flying_mean``: per-step means; ``coverage_final``: the landmarks
    visited at the end of finished episodes. ``tree_spacing``: the relay spacing of the
    ``excess_uavs`` bounds (:func:`~uav_marl.planning.relay_bound.tree_spacing` of the env,
    an :class:`~uav_marl.planning.relay_bound.AirSpacing` under the air relay's tree; None:
    ``link.range``, the plane's).
    """
    nxt = data.get("next")
    done = nxt.get("done").squeeze(-1)
    finished = bool(done.any())
    if link is not None:
        nxt = nxt.copy()  # shallow: the rollout keeps its keys
        net = network_state(nxt.get(("agents", "position")), nxt.get("landmark_position"), link)
        for key, value in net.items():
            nxt.set(("network", key), value)
        landmarks = nxt.get("landmark_position")  # [B, T, m, 2]
        n = nxt.get(("agents", "position")).shape[-2]
        visited = nxt.get("landmark_visited", None)  # [B, T, m]
        open_ = None if visited is None else ~visited.flatten(0, 1)
        spacing = link.range if tree_spacing is None else tree_spacing
        flat = landmarks.flatten(0, 1)
        if spacing_range(spacing) > 0:
            need = minimum_uavs(flat, spacing, open_=open_).clamp(max=n)
            mission = minimum_uavs(flat, spacing).clamp(max=n)
        else:  # no chain keeps its links at any spacing: the bound is the whole swarm
            need = mission = flat.new_full(flat.shape[:1], n, dtype=torch.long)
        nxt.set(("network", "min_uavs"), need.view(landmarks.shape[:2]))
        nxt.set(("network", "mission_uavs"), mission.view(landmarks.shape[:2]))
    metrics: dict[str, float | list[float]] = {}
    for metric in METRICS:
        if (metric.over == "episodes" and not finished) or (metric.network and link is None):
            continue
        if metric.requires is not None and metric.requires not in nxt.keys(True):
            continue
        metrics[metric.name] = metric.aggregate(nxt, done)
    if finished:
        metrics["episodes"] = int(done.sum())
    return metrics
