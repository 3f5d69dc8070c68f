"""The best-known returns of evaluation episodes and score_best (uav_marl.planning.yardstick)."""

import json
from functools import partial

import pytest
import torch

from tests.helpers import compose_config
from uav_marl.builders import env_keywords
from uav_marl.envs import RelayPolicy
from uav_marl.evaluation import write_evaluation
from uav_marl.planning import PlannerConfig, PlannerPolicy
from uav_marl.planning.yardstick import best_returns

PLANNER = PlannerConfig(population=32, elites=4, iterations=4)


def small_config():
    return compose_config("experiment=quick")  # 3 UAVs, 1 landmark, 100 steps


@pytest.mark.slow
def test_best_returns_are_the_best_of_hovering_the_relay_and_the_planner_and_cached(tmp_path):
    cfg = small_config()
    first = best_returns(cfg.env, episodes=4, seed=3, config=PLANNER, cache=tmp_path)
    assert not first["cached"] and len(first["best"]) == 4
    for name in ("stay", "relay", "planner"):
        assert all(b >= v for b, v in zip(first["best"], first[name], strict=True)), name
    assert all(p >= r for p, r in zip(first["planner"], first["relay"], strict=True))
    again = best_returns(cfg.env, episodes=4, seed=3, config=PLANNER, cache=tmp_path)
    assert again["cached"] and again["file"] == first["file"] and again["best"] == first["best"]
    # Any change of an env key, the planner, the seed or the episodes is another entry.
    other_env = compose_config("experiment=quick", "env.w_base=2").env
    files = {
        best_returns(other_env, episodes=4, seed=3, config=PLANNER, cache=tmp_path)["file"],
        best_returns(cfg.env, episodes=4, seed=4, config=PLANNER, cache=tmp_path)["file"],
        best_returns(cfg.env, episodes=3, seed=3, config=PLANNER, cache=tmp_path)["file"],
        best_returns(
            cfg.env, episodes=4, seed=3, config=PlannerConfig(**{**PLANNER.__dict__, "seed": 1}),
            cache=tmp_path,
        )["file"],
    }  # fmt: skip
    assert len(files | {first["file"]}) == 5 and len(list(tmp_path.glob("*.json"))) == 5


def test_score_best_is_one_for_the_best_known_plan_and_never_above_for_the_planner(tmp_path):
    cfg = small_config()
    yardstick = best_returns(cfg.env, episodes=3, seed=5, config=PLANNER, cache=tmp_path)
    kwargs = dict(episodes=3, seed=5, device=torch.device("cpu"), figures=False, gif=False)
    planner = partial(PlannerPolicy, env_kwargs=env_keywords(cfg.env), config=PLANNER)
    metrics = write_evaluation(
        planner, cfg, tmp_path / "planner", sampled=False, yardstick=yardstick, **kwargs
    )
    assert metrics["score_best"] <= 1 + 1e-6
    beats_hovering = all(
        p >= s for p, s in zip(yardstick["planner"], yardstick["stay"], strict=True)
    )
    if beats_hovering:  # then the planner's plans are the best known: exactly 1
        assert metrics["score_best"] == pytest.approx(1.0, abs=1e-5)
    relay = write_evaluation(
        RelayPolicy, cfg, tmp_path / "relay", sampled=False, yardstick=yardstick, **kwargs
    )
    assert relay["score"] == pytest.approx(1.0) and relay["score_best"] <= metrics["score_best"]
    saved = json.loads((tmp_path / "relay" / "eval_metrics.json").read_text())
    assert saved["score_best"] == pytest.approx(relay["score_best"])
    assert saved["best/team_return_mean"] == pytest.approx(sum(yardstick["best"]) / 3)
