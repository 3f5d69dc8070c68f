"""The metric registry: each entry computes what its docstring says from a rollout, and every
consumer (evaluation, training logs, report, sweep summary) reads its columns from it."""

import pytest
import torch
from tensordict import TensorDict

from uav_marl.analysis import report, sweep_summary
from uav_marl.builders import make_env
from uav_marl.config import Config, EnvConfig
from uav_marl.envs import REWARD_TERMS, RelayPolicy
from uav_marl.envs.links import Sinr, UnitDisc
from uav_marl.evaluation import scored_metrics
from uav_marl.metrics import (
    BY_NAME,
    COLUMNS,
    METRICS,
    SUMMARY,
    Metric,
    _running_min_per_episode,
    closest_approach,
    episode_metrics,
)
from uav_marl.training.run_log import periodic_evaluation


def rollout(done_at_end: bool = True) -> TensorDict:
    """Two envs, three steps, two UAVs; episodes end at the last step (or never)."""
    done = torch.zeros(2, 3, 1, dtype=torch.bool)
    done[:, -1] = done_at_end
    episode_reward = torch.arange(12, dtype=torch.float32).reshape(2, 3, 2, 1)
    nxt = TensorDict(
        {
            "done": done,
            ("agents", "episode_reward"): episode_reward,
            ("agents", "reward"): -torch.ones(2, 3, 2, 1),
            "coverage": torch.tensor([[0.0, 0.5, 0.5], [0.0, 0.0, 1.0]]),
            "connected": torch.tensor([[True, True, False], [True, True, True]]),
            "n_flying": torch.tensor([[0, 1, 2], [2, 2, 2]]),
            # env 0: UAV 0 closes in on the landmark at (4, 0) (3, 2, 1 away); env 1: the
            # nearest UAV is 4, 2, 3 away from the landmark at (0, 5).
            ("agents", "position"): torch.tensor(
                [
                    [
                        [[1.0, 0.0], [-1.0, 0.0]],
                        [[2.0, 0.0], [-1.0, 0.0]],
                        [[3.0, 0.0], [0.0, 0.0]],
                    ],
                    [[[0.0, 1], [9, 9]], [[0, 3], [9, 9]], [[0, 2], [9, 9]]],
                ]
            ),
            "landmark_position": torch.tensor([[[4.0, 0.0]], [[0.0, 5.0]]])
            .unsqueeze(1)
            .expand(2, 3, 1, 2),
            **{
                ("agents", "reward_terms", k): torch.full((2, 3, 2, 1), float(i))
                for i, k in enumerate(REWARD_TERMS)
            },
        },
        batch_size=[2, 3],
    )
    return TensorDict({"next": nxt}, batch_size=[2, 3])


def test_every_metric_is_what_it_says():
    metrics = episode_metrics(rollout())
    # Finished episodes: the last step of each env, returns [[4, 5], [10, 11]] per UAV.
    assert metrics["episodes"] == 2
    assert metrics["episode_reward_mean"] == pytest.approx((4 + 5 + 10 + 11) / 4)
    assert metrics["team_return_mean"] == pytest.approx((9 + 21) / 2)
    assert metrics["episode_reward_per_uav"] == pytest.approx([7.0, 8.0])
    assert metrics["coverage_final"] == pytest.approx(0.75)
    assert metrics["connected_rate"] == pytest.approx(5 / 6)
    assert metrics["n_flying_mean"] == pytest.approx(9 / 6)
    assert metrics["reward_per_step"] == pytest.approx(-1.0)
    assert metrics["landmark_approach"] == pytest.approx((1.0 + 2.0) / 2)
    for i, k in enumerate(REWARD_TERMS):
        assert metrics[f"term_per_step/{k}"] == pytest.approx(float(i))
    # The routing metrics need the link model, the capacity term w_capacity: left out here.
    assert set(metrics) == {m.name for m in METRICS if not m.network and not m.requires} | {
        "episodes"
    }
    data = rollout()
    data["next"]["agents", "reward_terms", "capacity"] = torch.full((2, 3, 2, 1), -0.25)
    assert episode_metrics(data)["term_per_step/capacity"] == pytest.approx(-0.25)


def test_routing_metrics_follow_the_link_model():
    """net/*: hop counts of connected UAVs, widest-path capacities and each landmark's rate
    (access link to its nearest UAV, then that UAV's route), from the rollout's positions."""
    data = rollout()
    # env 0: a chain BS - (3, 0) - (7, 0), the landmark at (8, 0); env 1: the second UAV cut
    # off at (20, 0), the landmark at (0, 9) (nearest UAV: the first, 9.5 away: no access).
    pos = torch.tensor([[[3.0, 0.0], [7.0, 0.0]], [[3.0, 0.0], [20.0, 0.0]]])
    data["next"]["agents", "position"] = pos.unsqueeze(1).expand(2, 3, 2, 2).clone()
    landmark = torch.tensor([[[8.0, 0.0]], [[0.0, 9.0]]])
    data["next"]["landmark_position"] = landmark.unsqueeze(1).expand(2, 3, 1, 2).clone()
    link = UnitDisc(5.0)
    metrics = episode_metrics(data, link)
    cap = lambda d: float(link.capacity_at(torch.tensor(d)))  # noqa: E731
    assert metrics["net/hops"] == pytest.approx((1 + 2 + 1) / 3)  # the cut-off UAV left out
    mbps = (cap(3.0) + cap(4.0) + cap(3.0) + 0.0) / 4 / 1e6
    assert metrics["net/bottleneck_mbps"] == pytest.approx(mbps, rel=1e-5)
    assert metrics["net/landmark_capacity_mbps"] == pytest.approx(cap(4.0) / 2 / 1e6, rel=1e-5)
    # The route alone (no access link): env 1's landmark is served by the first UAV.
    route = (cap(4.0) + cap(3.0)) / 2 / 1e6
    assert metrics["net/landmark_route_mbps"] == pytest.approx(route, rel=1e-5)
    assert set(metrics) == {m.name for m in METRICS if not m.requires} | {"episodes"}
    # Interference only removes links: under sinr no landmark gets more.
    loud = episode_metrics(data, Sinr(5.0, activity=1.0, carrier_sense=0.0))
    assert loud["net/landmark_capacity_mbps"] <= metrics["net/landmark_capacity_mbps"]


def test_the_closest_approach_restarts_with_every_episode():
    """The running minimum per episode, against a plain loop over rows and steps, on rollouts
    with several episodes per row and episodes cut at the rollout's edges."""
    torch.manual_seed(0)
    values = torch.rand(5, 40, 3) * 20
    done = torch.rand(5, 40) < 0.15
    got = _running_min_per_episode(values, done)
    for b in range(5):
        low = torch.full((3,), float("inf"))
        for t in range(40):
            low = torch.minimum(low, values[b, t])
            assert torch.equal(got[b, t], low)
            if done[b, t]:
                low = torch.full((3,), float("inf"))
    # A relay rollout of the paper swarm: every visited landmark was approached within the
    # visit radius, every other one not; hovering at the BS approaches by the landmarks'
    # distance only.
    env = make_env(EnvConfig(accel=5.0, link="unit_disc"), None, None, num_envs=32, device="cpu",
                   seed=0)  # fmt: skip
    data = env.rollout(100, RelayPolicy(env))
    nxt = data["next"]
    approach = closest_approach(nxt, nxt["done"].squeeze(-1))  # [32, m]
    visited = nxt["landmark_visited"][:, -1]
    assert visited.any() and (~visited).any()
    assert (approach[visited] <= env.base_env.visit_radius).all()
    assert (approach[~visited] > env.base_env.visit_radius).all()


def test_metrics_over_episodes_wait_for_an_episode_to_finish():
    metrics = episode_metrics(rollout(done_at_end=False))
    over_episodes = {m.name for m in METRICS if m.over == "episodes"}
    assert over_episodes and not over_episodes & set(metrics) and "episodes" not in metrics
    steps = {m.name for m in METRICS if m.over == "steps" and not (m.network or m.requires)}
    assert steps <= set(metrics)


def test_a_bad_entry_is_refused():
    with pytest.raises(ValueError, match="Metric.over must be 'episodes' or 'steps'"):
        Metric("x", "x", lambda nxt, done: nxt, over="iterations")


@pytest.mark.filterwarnings("ignore:score is NaN")  # the keys matter here, not the scale
def test_every_consumer_reads_its_columns_from_the_registry():
    names = [m.name for m in COLUMNS]
    assert [key for key, _ in sweep_summary.COLUMNS][2:] == names
    assert [header for _, header in sweep_summary.COLUMNS][2:] == [m.header for m in COLUMNS]
    assert {m.column for m in report.MEANS} <= set(report.ROW_FIELDS)
    assert {m.name for m in report.MEANS} == set(names) - {"team_return_mean"}
    cfg = Config()
    cfg.env.n_uavs, cfg.env.n_landmarks, cfg.env.accel, cfg.env.max_steps = 3, 1, 5.0, 30
    cfg.experiment.eval_episodes = 2
    curves = periodic_evaluation(
        RelayPolicy, cfg, torch.device("cpu"), {"stay": -100.0, "relay": -50.0}
    )
    sampled = {"eval/sampled/score", "eval/sampled/coverage_final"}
    assert set(curves) == {"eval/score"} | {f"eval/{n}" for n in names} | sampled
    metrics, _ = scored_metrics(
        RelayPolicy, cfg, episodes=2, seed=0, device=torch.device("cpu"), sampled=False
    )
    for ref in ("stay", "relay"):
        assert {f"{ref}/{name}" for name in SUMMARY} <= set(metrics)
    assert all(BY_NAME[name].summary for name in SUMMARY)


def test_excess_uavs_counts_the_uavs_away_beyond_the_spanning_trees_need():
    """Landmarks at (7, 0) and (0, 3), L_wave 5: the tree BS-(0, 3), BS-(7, 0) needs a UAV at
    each open landmark and one relay on the 7-long edge, 3 UAVs. Hovering visits none and
    flies none (-3); the scripted relay visits both and flies home, where nothing is left to
    reach (0)."""
    from uav_marl.envs import StayPolicy, UavSwarmEnv

    layout = torch.tensor([[7.0, 0.0], [0.0, 3.0]])
    for policy, excess in ((StayPolicy, -3.0), (RelayPolicy, 0.0)):
        env = UavSwarmEnv(num_envs=2, n_uavs=6, n_landmarks=2, accel=5.0, shared_reward=True)
        reset = env.reset_with_landmarks(layout)
        data = env.rollout(100, policy(env), tensordict=reset, auto_reset=False)
        rewards = data["next", "agents", "reward"]
        data["next", "agents", "episode_reward"] = rewards.cumsum(1)  # the RewardSum's key
        metrics = episode_metrics(data, env.link)
        assert metrics["excess_uavs"] == pytest.approx(excess), policy.__name__
        # The mission's bound holds a chain to both landmarks, visited or not: 3 UAVs.
        flying_at_end = data["next", "n_flying"][:, -1].float().mean().item()
        assert metrics["excess_uavs_mission"] == pytest.approx(flying_at_end - 3.0)
    # The relay visited both and flew home: nothing open is left (0), the mission's chains
    # are gone (-3).
    assert (metrics["excess_uavs"], metrics["excess_uavs_mission"]) == (0.0, -3.0)
    # Never more than the swarm: 2 UAVs cannot serve the 3 this layout needs.
    env = UavSwarmEnv(num_envs=1, n_uavs=2, n_landmarks=2, accel=5.0, max_steps=5)
    data = env.rollout(5, StayPolicy(env), tensordict=env.reset_with_landmarks(layout),
                       auto_reset=False)  # fmt: skip
    data["next", "agents", "episode_reward"] = data["next", "agents", "reward"].cumsum(1)
    small = episode_metrics(data, env.link)
    assert small["excess_uavs"] == small["excess_uavs_mission"] == pytest.approx(-2.0)
