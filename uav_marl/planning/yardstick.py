"""The best-known return of each evaluation episode, and the score against it.

``score_best = (R - R_stay) / (R_best - R_stay)``: R a policy's mean team return on the
evaluation episodes, R_stay hovering's, R_best the mean over the episodes of the best of
hovering, the scripted relay and the planner on each (:func:`best_returns`). 1 is the best
plan found, so a policy's ``score_best`` says how much of what the reward allows (as far as
it is known) it gets; the relay's score, beside it, stays the project's scale. It is the relay's
:func:`~uav_marl.evaluation.score.normalised_score` with R_best in place of R_relay.

Planning the episodes of an evaluation takes minutes, so the per-episode returns are cached
in a JSON file per env setting, evaluation seed, episode count and planner setting (the key
hashes every env and planner key: a change of any recomputes it), under
``$UAV_MARL_CACHE`` or ``~/.cache/uav_marl``, ``yardstick/<key>.json``; the plans themselves
go to the plan cache (:mod:`~uav_marl.planning.plan_cache`), which ``policy=planner`` reads, so
evaluating the planner and scoring against it plan the episodes once.
"""

from __future__ import annotations

import json
import logging
from dataclasses import asdict
from pathlib import Path

import torch

from uav_marl.builders import env_keywords, make_env
from uav_marl.planning.cem import PlannerConfig, relay_sequences, sequence_returns
from uav_marl.planning.plan_cache import (
    cache_root,
    cached_plan,
    env_key_fields,
    progress_log,
    relay_revision,
    spec_digest,
    write_atomically,
)

CACHE_VERSION = 1
log = logging.getLogger("uav_marl.planning")


def cache_dir() -> Path:
    return cache_root() / "yardstick"


def evaluation_layouts(env_cfg, *, episodes: int, seed: int) -> torch.Tensor:
    """The landmarks ``[episodes, m, 2]`` an evaluation of ``episodes`` episodes on ``seed``
    meets (the first reset of its env: :func:`~uav_marl.evaluation.run_episodes`)."""
    env = make_env(env_cfg, num_envs=episodes, device=torch.device("cpu"), seed=seed)
    return env.reset()["landmark_position"]


def cache_key(env_kwargs: dict, config: PlannerConfig, episodes: int, seed: int) -> str:
    spec = {
        "version": CACHE_VERSION,
        "env": env_key_fields(env_kwargs),
        "planner": config.key_fields(),
        "episodes": episodes,
        "seed": seed,
        **relay_revision(env_kwargs),
    }
    return spec_digest(spec, 20)


def best_returns(
    env_cfg,
    *,
    episodes: int,
    seed: int,
    config: PlannerConfig | None = None,
    cache: Path | None = None,
) -> dict:
    """Per-episode team returns of hovering, the relay, the planner and the best of them,
    ``[episodes]`` lists, on the evaluation episodes of ``seed`` (cached; see the module docstring).

    Returns ``{"stay", "relay", "planner", "best": [...], "cached": bool, "file": str,
    "planner_config": {...}}``."""
    config = config or PlannerConfig()
    config.check()
    kwargs = env_keywords(env_cfg)
    key = cache_key(kwargs, config, episodes, seed)
    file = (cache or cache_dir()) / f"{key}.json"
    found = read_json(file)
    if found is not None:
        return {**found, "cached": True, "file": str(file)}
    landmarks = evaluation_layouts(env_cfg, episodes=episodes, seed=seed)
    plans = None if cache is None else Path(cache) / "plans"
    progress = progress_log(f"yardstick: planning {episodes} episodes,", config.iterations)
    # The plan cache is shared with policy=planner: one planning for both.
    result, _ = cached_plan(kwargs, landmarks, config, cache=plans, progress=progress)
    steps = kwargs["max_steps"]
    if config.init == "relay":
        relay = result.init_returns
    else:
        relay = relay_sequences(kwargs, landmarks, steps)[1]
    hover = torch.zeros(episodes, steps, kwargs["n_uavs"], dtype=torch.long)
    stay = sequence_returns(kwargs, landmarks, hover)
    out = {
        "stay": stay.tolist(),
        "relay": relay.tolist(),
        "planner": result.returns.tolist(),
        "best": torch.maximum(torch.maximum(relay, result.returns), stay).tolist(),
        "planner_config": asdict(config),
    }
    write_atomically(file, lambda tmp: tmp.write_text(json.dumps(out)))
    return {**out, "cached": False, "file": str(file)}


def read_json(file: Path) -> dict | None:
    """The yardstick stored in ``file``, or None (none, or unreadable: computed again, with a
    warning naming it)."""
    if not file.is_file():
        return None
    try:
        found = json.loads(file.read_text())
        if not all(k in found for k in ("stay", "relay", "planner", "best")):
            raise ValueError("missing entries")
        return found
    except ValueError as err:  # json.JSONDecodeError is one
        log.warning("yardstick cache: %s is unreadable (%s); computing it again", file, err)
        return None
