"""The normalised score and the scripted references of every evaluation."""

import math

import pytest
import torch

from uav_marl.config import Config, EnvConfig
from uav_marl.envs import RelayPolicy, StayPolicy
from uav_marl.evaluation import normalised_score, run_episodes, scored_metrics

CPU = torch.device("cpu")


def small(**env) -> Config:
    base = dict(n_uavs=3, n_landmarks=1, limit=6.0, max_steps=100, accel=5.0)
    return Config(env=EnvConfig(**{**base, **env}))


def test_the_score_is_0_for_hovering_and_1_for_the_relay_on_the_same_seeds():
    cfg = small()
    stay, _ = scored_metrics(StayPolicy, cfg, episodes=16, seed=3, device=CPU, sampled=False)
    relay, _ = scored_metrics(RelayPolicy, cfg, episodes=16, seed=3, device=CPU, sampled=False)
    assert stay["score"] == 0.0 and relay["score"] == 1.0
    assert stay["team_return_mean"] == stay["stay/team_return_mean"]
    assert relay["relay/coverage_final"] == relay["coverage_final"] == 1.0
    # A flying-pays task: the relay beats hovering by far more than noise.
    gain = relay["team_return_mean"] - stay["team_return_mean"]
    assert gain >= 0.2 * abs(stay["team_return_mean"])


def test_the_score_is_nan_with_a_warning_where_the_relay_does_not_beat_hovering():
    cfg = small(accel=0.5)  # the paper's actuation: no UAV gets near the landmark
    with pytest.warns(UserWarning, match="score is NaN: the scripted relay"):
        metrics, _ = scored_metrics(StayPolicy, cfg, episodes=8, seed=0, device=CPU, sampled=False)
    assert math.isnan(metrics["score"])
    assert metrics["relay/team_return_mean"] <= metrics["stay/team_return_mean"]


def test_normalised_score_is_the_fraction_of_the_gap_closed():
    assert normalised_score(-900.0, -1000.0, -800.0) == pytest.approx(0.5)
    assert normalised_score(-1100.0, -1000.0, -800.0) == pytest.approx(-0.5)
    assert normalised_score(-700.0, -1000.0, -800.0) == pytest.approx(1.5)


def test_team_return_is_the_same_with_shared_rewards():
    own, _ = run_episodes(RelayPolicy, small(), episodes=8, seed=1, device=CPU)
    shared, _ = run_episodes(RelayPolicy, small(shared_reward=True), episodes=8, seed=1, device=CPU)
    assert shared["team_return_mean"] == pytest.approx(own["team_return_mean"], rel=1e-5)
    assert len(set(shared["episode_reward_per_uav"])) == 1  # every UAV the team's mean
    assert len(set(own["episode_reward_per_uav"])) > 1


def test_sampled_evaluation_is_reported_beside_greedy():
    from functools import partial

    from uav_marl.envs import RandomPolicy

    metrics, _ = scored_metrics(
        partial(RandomPolicy, seed=0), small(), episodes=8, seed=2, device=CPU, sampled=True
    )
    for key in ("sampled/score", "sampled/coverage_final", "sampled/connected_rate"):
        assert key in metrics
    assert metrics["score"] < 0  # random flight costs more than hovering


def test_the_quick_preset_is_a_task_where_flying_pays():
    """The README's main command: the relay beats hovering by at least 20% of its return
    under the preset's own reward, and the UAVs share it."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from uav_marl.config import CONF_DIR

    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = OmegaConf.to_object(compose("config"))
    assert cfg.experiment.name == "quick" and cfg.env.shared_reward
    assert cfg.env.max_steps == cfg.collector.steps_per_env  # one episode per rollout
    stay, _ = run_episodes(StayPolicy, cfg, episodes=128, seed=11, device=CPU)
    relay, _ = run_episodes(RelayPolicy, cfg, episodes=128, seed=11, device=CPU)
    gain = relay["team_return_mean"] - stay["team_return_mean"]
    assert gain >= 0.2 * abs(stay["team_return_mean"]), (stay, relay)
    assert relay["coverage_final"] >= 0.95 and relay["connected_rate"] >= 0.95
