"""The relay's matching assignment (issue 49's geometric teacher): its slots go to the UAVs by
minimum-cost matching of their positions, a permutation of the index-ordered relay's slots."""

import itertools

import pytest
import torch

from tests.helpers import compose_config
from uav_marl.envs import RelayPolicy, UavSwarmEnv
from uav_marl.envs.assignment import min_cost_assignment
from uav_marl.training.teaching import taught_by


def brute_force(points: torch.Tensor, targets: torch.Tensor) -> float:
    n = points.shape[0]
    cost = (points.unsqueeze(1) - targets.unsqueeze(0)).norm(dim=-1)
    return min(
        float(sum(cost[i, p[i]] for i in range(n))) for p in itertools.permutations(range(n))
    )


def test_the_matching_is_the_cheapest_assignment():
    g = torch.Generator().manual_seed(0)
    points, targets = torch.randn(64, 5, 2, generator=g), torch.randn(64, 5, 2, generator=g)
    match = min_cost_assignment(points, targets)
    assert torch.equal(match.sort(-1).values, torch.arange(5).expand(64, 5))  # a permutation
    cost = (points - targets.gather(-2, match.unsqueeze(-1).expand(-1, -1, 2))).norm(dim=-1)
    for b in range(0, 64, 8):
        assert float(cost[b].sum()) == pytest.approx(brute_force(points[b], targets[b]), abs=1e-5)
    # Where every point is the same (the swarm at the BS) the identity wins the tie.
    same = torch.zeros(3, 5, 2)
    assert torch.equal(min_cost_assignment(same, targets[:3]), torch.arange(5).expand(3, 5))
    with pytest.raises(ValueError, match="1..8 UAVs"):
        min_cost_assignment(torch.zeros(1, 9, 2), torch.zeros(1, 9, 2))


def test_the_matched_relays_slots_are_a_permutation_of_the_index_ordered_relays():
    env = UavSwarmEnv(num_envs=32, n_uavs=6, n_landmarks=2, accel=5.0, seed=4)
    index, matched = RelayPolicy(env), RelayPolicy(env, assignment="matching")
    with torch.no_grad():
        data = env.rollout(60, matched)  # the matched relay's own states
    slots_index = index.targets(data)  # [B, T, n, 2]
    slots_matched = matched.targets(data)
    key = lambda s: s[..., 0] * 1e4 + s[..., 1]  # noqa: E731  (sort the slots of each state)
    order = lambda s: s.gather(-2, key(s).argsort(-1).unsqueeze(-1).expand_as(s))  # noqa: E731
    torch.testing.assert_close(order(slots_matched), order(slots_index))
    # ...and not the identity: some UAVs take another index's slot on the way.
    assert not torch.allclose(slots_matched, slots_index)
    # The matched slots are no farther in total from the UAVs than the index-ordered ones.
    pos = data["agents", "position"]
    travel = lambda s: (s - pos).norm(dim=-1).sum(-1)  # noqa: E731
    assert bool((travel(slots_matched) <= travel(slots_index) + 1e-4).all())


def test_matching_is_refused_off_the_plane_and_by_name_and_labelled():
    with pytest.raises(ValueError, match="assignment must be one of"):
        RelayPolicy(UavSwarmEnv(num_envs=1, seed=0), assignment="nearest")
    with pytest.raises(ValueError, match="in the plane"):
        RelayPolicy(UavSwarmEnv(num_envs=1, dims=3, seed=0), assignment="matching")
    cfg = compose_config(
        "experiment=mission_taught", "+warm_start.teacher_kwargs.assignment=matching"
    )
    assert taught_by(cfg) == "taught by the relay (matching)"
    assert taught_by(compose_config("experiment=mission_taught")) == "taught by the relay"


def test_fresh_layouts_are_labelled_with_the_matched_relays_allocation():
    """Fresh states are drawn around the relay's slots before the UAVs have positions (the
    index order: the same slots) and labelled by the matched relay where the UAVs end up."""
    from uav_marl.objectives import TEACHER_SLOT_KEY
    from uav_marl.training.teaching.dagger import TeacherLabels
    from uav_marl.training.teaching.fresh_states import fresh_states

    env = UavSwarmEnv(num_envs=2, n_uavs=6, n_landmarks=2, accel=5.0, seed=0,
                      normalize_observations=True)  # fmt: skip
    label = TeacherLabels("relay", env, slots=True, assignment="matching")
    data = fresh_states(label, 400, generator=torch.Generator().manual_seed(0))
    pos = data["agents", "position"]
    slots = RelayPolicy(env, assignment="matching").targets(data)
    scale = env.observation_scale()[0]
    torch.testing.assert_close(data[TEACHER_SLOT_KEY] * scale, slots - pos, atol=1e-5, rtol=0)
    index_slots = RelayPolicy(env).targets(data)
    assert not torch.allclose(slots, index_slots)  # matched, not the index order
