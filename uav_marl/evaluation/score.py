"""The normalised score against the scripted references, and Table II's figures.

``score = (R - R_stay) / (R_relay - R_stay)`` (R: the team return per episode): 0 is
hovering at the BS, 1 is the scripted relay (:data:`~uav_marl.envs.REFERENCES`), both run on
the same seeds as the policy.
"""

from __future__ import annotations

import warnings
from dataclasses import replace

import torch

from uav_marl.config import Config
from uav_marl.envs import REFERENCES, SCRIPTED_POLICIES
from uav_marl.evaluation.rollout import run_episodes
from uav_marl.metrics import SUMMARY


def normalised_score(team_return: float, stay_return: float, relay_return: float) -> float:
    """``(R - R_stay) / (R_relay - R_stay)``: 0 is no better than hovering at the BS, 1 is as
    good as the scripted relay. NaN, with a warning saying why, where the relay does not beat
    hovering (e.g. the paper's actuation, under which no UAV reaches a landmark): the scale
    is then meaningless."""
    if not relay_return > stay_return:
        warnings.warn(
            f"score is NaN: the scripted relay (team return {relay_return:.1f}) does not beat "
            f"hovering at the BS ({stay_return:.1f}) on these episodes, so there is no scale "
            "from 'staying home' to 'relaying': flying does not pay on this task (e.g. under the "
            "paper's actuation no UAV reaches a landmark: env=mpe is the one that flies; "
            "under an interference link model such as env/link=sinr the relay's chain loses "
            "links and pays w_c; landmarks near the BS are not worth w_b per step in the air)",
            stacklevel=2,
        )
        return float("nan")
    return (team_return - stay_return) / (relay_return - stay_return)


# The paper's weights (None: derived from the swarm, as Table II does) and none of the terms
# it does not have (capacity, visit, delivery).
TABLE_II_WEIGHTS = {
    "w_landmark": 1.0,
    "w_separation": 1.0,
    "w_connectivity": None,
    "w_base": None,
    "w_capacity": 0.0,
    "w_visit": 0.0,
    "w_delivery": 0.0,
}

TABLE_II_KEYS = ("score", "team_return_mean", "coverage_final", "connected_rate")


def table_two_metrics(
    policy, cfg: Config, metrics: dict, *, episodes: int, seed: int, device: torch.device
) -> dict[str, float]:
    """``table2/<score|team_return_mean|coverage_final|connected_rate>``: the greedy evaluation
    of ``policy`` on the same seeds with the paper's reward weights, whatever weights it was
    trained with: a sweep over weights ranks its runs by this (a run's own return would favour
    small penalties). With Table II's weights already, these are ``metrics``' own figures."""
    if all(getattr(cfg.env, k) == v for k, v in TABLE_II_WEIGHTS.items()):
        return {f"table2/{k}": metrics[k] for k in TABLE_II_KEYS}
    paper = replace(cfg, env=replace(cfg.env, **TABLE_II_WEIGHTS))
    ours, _ = scored_metrics(
        policy, paper, episodes=episodes, seed=seed, device=device, sampled=False
    )
    return {f"table2/{k}": ours[k] for k in TABLE_II_KEYS}


def reference_metrics(
    cfg: Config,
    *,
    episodes: int,
    seed: int,
    device: torch.device,
    landmark_range: float | None = None,
) -> dict[str, dict]:
    """:func:`episode_metrics` of the scripted references (``stay``: the score's 0, ``relay``:
    its 1) on the episodes of ``seed`` (landmarks within ``landmark_range``: as
    :func:`~uav_marl.evaluation.rollout.run_episodes`)."""
    kwargs = dict(episodes=episodes, seed=seed, device=device, landmark_range=landmark_range)
    return {name: run_episodes(SCRIPTED_POLICIES[name], cfg, **kwargs)[0] for name in REFERENCES}


def scored_metrics(
    policy, cfg: Config, *, episodes: int, seed: int, device: torch.device, sampled: bool
) -> tuple[dict, dict]:
    """Greedy metrics of ``policy`` with the references and the score on the same seeds.

    Returns ``(metrics, episode)``: the greedy :func:`episode_metrics`, plus
    ``<stay|relay>/<summary>`` of the scripted references, ``score``, and, with ``sampled``,
    ``sampled/<summary>`` and ``sampled/score`` of sampled actions; the first greedy episode.
    """
    kwargs = dict(cfg=cfg, episodes=episodes, seed=seed, device=device)
    metrics, episode = run_episodes(policy, **kwargs)
    refs = reference_metrics(**kwargs)
    for name, ref in refs.items():
        metrics.update({f"{name}/{k}": ref[k] for k in SUMMARY})
    stay, relay = refs["stay"]["team_return_mean"], refs["relay"]["team_return_mean"]
    metrics["score"] = normalised_score(metrics["team_return_mean"], stay, relay)
    if sampled:
        with warnings.catch_warnings():  # said once above
            warnings.simplefilter("ignore")
            sample, _ = run_episodes(policy, **kwargs, greedy=False)
            metrics.update({f"sampled/{k}": sample[k] for k in SUMMARY})
            metrics["sampled/score"] = normalised_score(sample["team_return_mean"], stay, relay)
    return metrics, episode
