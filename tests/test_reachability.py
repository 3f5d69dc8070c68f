"""Which landmarks a policy reaches: per-episode landmark flags from the evaluation, their
classes for the reachability map, and the map itself."""

import numpy as np
import pytest
import torch

from tests.helpers import assert_image
from uav_marl.analysis.plotting import REACH_CLASSES, plot_reachability, reach_classes
from uav_marl.config import Config
from uav_marl.envs import RelayPolicy
from uav_marl.evaluation.rollout import run_episodes
from uav_marl.planning.yardstick import evaluation_layouts


def test_an_evaluation_says_which_landmark_of_which_episode_was_visited():
    cfg = Config()
    cfg.env.n_uavs, cfg.env.n_landmarks, cfg.env.accel, cfg.env.max_steps = 3, 2, 5.0, 30
    cfg.env.limit = 6.0
    metrics, _ = run_episodes(RelayPolicy, cfg, episodes=6, seed=3, device=torch.device("cpu"))
    visited = np.array(metrics["per_episode/landmark_visited"])
    assert visited.shape == (6, 2) and set(np.unique(visited)) <= {0, 1}
    # coverage_final is the share of each episode's landmarks visited at the end
    assert visited.mean(1) == pytest.approx(metrics["per_episode/coverage_final"])
    assert 0 < visited.mean() < 1  # 30 steps: some landmarks reached, not all
    layouts = evaluation_layouts(cfg.env, episodes=6, seed=3)
    assert torch.allclose(torch.tensor(metrics["per_episode/landmark_position"]), layouts)


def test_a_landmark_is_classed_by_the_first_policy_then_by_any_other():
    planner = np.array([[1, 0], [0, 0]])
    relay = np.array([[0, 1], [0, 0]])
    stay = np.array([[0, 0], [0, 0]])
    classes = reach_classes({"planner": planner, "relay": relay, "stay": stay})
    assert classes.tolist() == [[0, 1], [2, 2]]
    assert [REACH_CLASSES[k] for k in classes[0]] == list(REACH_CLASSES[:2])
    with pytest.raises(ValueError, match="visited_by must name at least one policy"):
        reach_classes({})


def test_the_reachability_map_is_drawn(tmp_path):
    landmarks = np.array([[[3.0, 4.0], [-10.0, 2.0]], [[12.0, -12.0], [0.5, 0.5]]])
    visited = {"planner": np.array([[1, 0], [0, 1]]), "relay": np.array([[1, 1], [0, 1]])}
    out = plot_reachability(landmarks, visited, tmp_path / "reach.png", l_wave=5.0, limit=13.0)
    assert_image(out, "PNG")
