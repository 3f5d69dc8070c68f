"""The mission terms (issue 38): R_v pays each landmark once, at its first visit; R_d counts the
landmarks heard at the BS through their nearest UAV, under the unit disc and under ``sinr``;
both off by default, so the paper's reward is unchanged bit for bit."""

import pytest
import torch

from uav_marl.envs import RelayPolicy, UavSwarmEnv
from uav_marl.envs.links import Sinr, UnitDisc
from uav_marl.envs.network import network_state
from uav_marl.envs.rewards import REWARD_TERMS, reward_terms

MISSION = {"w_visit": 3.0, "w_delivery": 0.5}


def relay_episode(**kwargs):
    env = UavSwarmEnv(num_envs=16, accel=5.0, seed=4, **kwargs)
    torch.manual_seed(0)
    return env, env.rollout(100, RelayPolicy(env))


def test_the_mission_terms_off_leave_the_papers_reward_bit_for_bit():
    _, paper = relay_episode()
    env, off = relay_episode(w_visit=0.0, w_delivery=0.0, delivery_rate=5e7)
    assert env.reward_term_names == REWARD_TERMS
    assert torch.equal(paper["next", "agents", "reward"], off["next", "agents", "reward"])
    assert set(off["next", "agents", "reward_terms"].keys()) == set(env.reward_term_names)


def test_the_mission_terms_add_their_weighted_values_to_the_papers_reward():
    _, paper = relay_episode()
    env, on = relay_episode(**MISSION)
    assert env.reward_term_names[-2:] == ("visit", "delivery")
    assert env.reward_weights["visit"] == 3.0 and env.reward_weights["delivery"] == 0.5
    terms = on["next", "agents", "reward_terms"]
    for name in REWARD_TERMS:  # the paper's terms untouched
        assert torch.equal(terms[name], paper["next", "agents", "reward_terms", name])
    extra = 3.0 * terms["visit"] + 0.5 * terms["delivery"]
    torch.testing.assert_close(
        on["next", "agents", "reward"], paper["next", "agents", "reward"] + extra
    )


def test_the_visit_term_pays_each_landmark_once_at_its_first_visit():
    env, data = relay_episode(w_visit=1.0)
    visit = data["next", "agents", "reward_terms", "visit"][..., 0, 0]  # [E, T], shared
    assert torch.equal(visit, data["next", "agents", "reward_terms", "visit"][..., -1, 0])
    visited = torch.cat([data["landmark_visited"][:, :1], data["next", "landmark_visited"]], 1)
    first_visits = (visited[:, 1:] & ~visited[:, :-1]).sum(-1).float()  # [E, T]
    assert torch.equal(visit, first_visits)
    # Over the episode: every landmark visited by a step, paid once (the relay reaches most).
    start, end = data["landmark_visited"][:, 0], data["next", "landmark_visited"][:, -1]
    reached = end.sum(-1) - start.sum(-1)
    assert torch.equal(visit.sum(1), reached.float()) and reached.sum() > 16
    # A second episode pays again: the flags reset with the env.
    again = env.rollout(100, RelayPolicy(env))
    assert again["next", "agents", "reward_terms", "visit"].sum() > 0


def test_the_visit_term_at_a_reset_is_zero():
    env = UavSwarmEnv(num_envs=3, w_visit=2.0, seed=0)
    assert torch.equal(env.reset()["agents", "reward_terms", "visit"], torch.zeros(3, 6, 1))


# Two UAVs on the x axis: u1 linked to the BS (distance 4 < l_wave 5), u2 cut off (at 20).
UAVS = [[4.0, 0.0], [20.0, 0.0]]


def delivery(uav, landmarks, link, rate=0.0):
    uav, landmarks = torch.tensor([uav]), torch.tensor([landmarks])
    visited = torch.zeros(landmarks.shape[:-1], dtype=torch.bool)
    terms = reward_terms(uav, landmarks, visited, bs_radius=0.5, link=link, delivery_rate=rate)
    return terms["delivery"][0, 0].item()


def test_a_landmark_is_heard_only_through_a_routed_nearest_uav_under_the_unit_disc():
    link = UnitDisc(5.0)
    assert delivery(UAVS, [[6.0, 1.0]], link) == 1.0  # near u1, routed
    assert delivery(UAVS, [[19.0, 0.0]], link) == 0.0  # near u2: no route to the BS
    assert delivery(UAVS, [[12.0, 0.0]], link) == 0.0  # u1 nearest but 8 away: out of range
    # Nearest is u2 (cut off) although u1, routed, is within range of it: not heard.
    assert delivery([[4.0, 0.0], [10.0, 0.0]], [[8.0, 0.0]], link) == 0.0
    assert delivery(UAVS, [[6.0, 1.0], [19.0, 0.0]], link) == 1.0  # one of two heard
    # Under the unit disc every link carries the full range's rate or more: a rate below it
    # counts the same as "heard at all".
    full = float(link.capacity_at(torch.tensor(5.0 - 1e-4)))
    assert delivery(UAVS, [[6.0, 1.0]], link, rate=0.99 * full) == 1.0


def test_the_delivery_term_is_each_landmarks_share_of_the_rate_under_sinr():
    quiet, busy = Sinr(5.0, activity=0.0), Sinr(5.0, activity=1.0)
    swarm = [[4.0, 0.0], [1.0, 3.0], [-3.0, 2.0]]  # all near the BS: busy interferes
    landmarks = [[6.0, 1.0], [1.0, 5.0]]
    rates = []
    for link in (quiet, busy):
        capacity = network_state(torch.tensor([swarm]), torch.tensor([landmarks]), link)[
            "landmark_capacity"
        ][0]
        rate = 2 * float(capacity.max())
        expected = float((capacity.clamp(max=rate) / rate).sum())
        assert delivery(swarm, landmarks, link, rate=rate) == pytest.approx(expected, rel=1e-5)
        rates.append(capacity)
    # Interference lowers the rates the term counts, and the unit disc is sinr without it.
    assert (rates[1] <= rates[0]).all() and (rates[1] < rates[0]).any()
    assert delivery(swarm, landmarks, quiet) == delivery(swarm, landmarks, UnitDisc(5.0)) == 2.0


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("w_visit", -1.0, r"w_visit must be >= 0, got -1"),
        ("w_delivery", float("nan"), r"w_delivery must be a finite number >= 0"),
        ("delivery_rate", -5.0, r"delivery_rate must be >= 0, got -5"),
    ],
)
def test_bad_mission_weights_are_refused_by_name_with_their_range(key, value, message):
    with pytest.raises(ValueError, match=message):
        UavSwarmEnv(**{key: value})


@pytest.mark.parametrize("link", [UnitDisc(5.0), Sinr(5.0, activity=0.5)], ids=["unit", "sinr"])
def test_the_share_of_landmarks_heard_is_what_the_delivery_term_counts(link):
    """net/landmark_heard (every evaluation) is R_d's count per step over the m landmarks:
    the metric and the reward measure one thing."""
    from uav_marl.metrics import episode_metrics

    env = UavSwarmEnv(num_envs=8, n_uavs=6, n_landmarks=2, accel=5.0, link=link, w_delivery=1.0,
                      shared_reward=True, seed=4)  # fmt: skip
    data = env.rollout(100, RelayPolicy(env), tensordict=env.reset(), auto_reset=False)
    data["next", "agents", "episode_reward"] = data["next", "agents", "reward"].cumsum(1)
    metrics = episode_metrics(data, env.link)
    assert 0 < metrics["net/landmark_heard"] < 1
    assert metrics["net/landmark_heard"] == pytest.approx(metrics["term_per_step/delivery"] / 2)
