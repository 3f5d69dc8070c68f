import math

import pytest
import torch

from uav_marl.envs.rewards import REWARD_TERMS, reward_terms

L_WAVE, BS_RADIUS = 5.0, 0.5


def terms(uav, landmarks, visited=None, **kw):
    uav, landmarks = torch.tensor(uav), torch.tensor(landmarks)
    if visited is None:
        visited = torch.zeros(landmarks.shape[:-1], dtype=torch.bool)
    kw.setdefault("l_wave", L_WAVE)
    kw.setdefault("bs_radius", BS_RADIUS)
    return reward_terms(uav, landmarks, torch.as_tensor(visited), **kw)


def test_relay_chain_is_connected():
    # BS -4- u1 -4- u2 -4- u3: every UAV reaches the BS over multi-hop links.
    t = terms([[4.0, 0.0], [8.0, 0.0], [12.0, 0.0]], [[12.0, 0.0]])
    assert torch.equal(t["connectivity"], torch.zeros(3))


@pytest.mark.parametrize("n", [2, 3, 6, 12])
def test_one_uav_cut_off_gives_minus_two_over_n_plus_one(n):
    uav = [[0.0, 0.0]] * (n - 1) + [[9.0, 9.0]]
    t = terms(uav, [[1.0, 1.0]])
    assert torch.allclose(t["connectivity"], torch.full((n,), -2.0 / (n + 1)))


def test_two_uavs_cut_off_together():
    # n = 3: u2, u3 linked to each other but not to the BS. A^3 zeros: BS-u2, BS-u3, u1-u2,
    # u1-u3 and their transposes = 8 -> -8 / (3 * 4).
    t = terms([[0.0, 0.0], [20.0, 0.0], [22.0, 0.0]], [[1.0, 1.0]])
    assert torch.allclose(t["connectivity"], torch.full((3,), -8.0 / 12.0))


def test_all_uavs_at_bs():
    landmarks = [[3.0, 4.0], [-6.0, 8.0]]
    t = terms([[0.0, 0.0]] * 4, landmarks)
    assert torch.equal(t["separation"], torch.zeros(4))
    assert torch.equal(t["base"], torch.zeros(4))
    assert torch.equal(t["connectivity"], torch.zeros(4))
    assert torch.allclose(t["landmark"], torch.full((4,), -(5.0 + 10.0)))


def test_landmark_term_uses_nearest_uav_and_ignores_visited():
    uav = [[1.0, 0.0], [10.0, 0.0]]
    landmarks = [[4.0, 0.0], [10.0, 2.0], [-3.0, 0.0]]
    t = terms(uav, landmarks, visited=[False, False, False])
    assert torch.allclose(t["landmark"], torch.full((2,), -(3.0 + 2.0 + 4.0)))
    t = terms(uav, landmarks, visited=[False, True, False])
    assert torch.allclose(t["landmark"], torch.full((2,), -(3.0 + 4.0)))
    t = terms(uav, landmarks, visited=[True, True, True])
    assert torch.equal(t["landmark"], torch.zeros(2))


def test_separation_rule_of_the_bs_neighbour():
    # u1 at the BS. u2 within L_wave of it: no penalty. u3 beyond L_wave of its nearest
    # (which is at the BS): min(0, 5 - 7) = -2.
    t = terms([[0.0, 0.0], [3.0, 0.0]], [[1.0, 1.0]])
    assert t["separation"].tolist() == [0.0, 0.0]
    t = terms([[0.0, 0.0], [0.0, 7.0]], [[1.0, 1.0]])
    assert torch.allclose(t["separation"], torch.tensor([0.0, -2.0]))


def test_separation_between_flying_uavs_is_two_sided():
    # Both flying, 3 apart: -|5 - 3| = -2; 8 apart: -|5 - 8| = -3; exactly L_wave: 0.
    for gap, expected in ((3.0, -2.0), (8.0, -3.0), (5.0, 0.0)):
        t = terms([[10.0, 0.0], [10.0 + gap, 0.0]], [[1.0, 1.0]])
        assert torch.allclose(t["separation"], torch.tensor([expected, expected])), gap


def test_separation_uses_the_nearest_other_uav():
    # u1 flying at (10, 0); nearest other is u2 (flying, 2 away), not u3 at the BS.
    t = terms([[10.0, 0.0], [12.0, 0.0], [0.0, 0.0]], [[1.0, 1.0]])
    assert math.isclose(t["separation"][0].item(), -3.0, abs_tol=1e-6)
    assert t["separation"][2].item() == 0.0


def test_lone_uav_has_no_neighbour():
    t = terms([[7.0, 0.0]], [[1.0, 1.0]])
    assert t["separation"].tolist() == [0.0]
    assert t["base"].tolist() == [-1.0]
    assert torch.allclose(t["connectivity"], torch.tensor([-1.0]))  # -2 / (1 + 1)


def test_base_term_uses_bs_radius_inclusively():
    t = terms([[0.5, 0.0], [0.51, 0.0]], [[1.0, 1.0]])
    assert t["base"].tolist() == [0.0, -1.0]


def test_batched_and_bs_position():
    uav = torch.rand(2, 3, 4, 2) * 10
    landmarks = torch.rand(2, 3, 2, 2) * 10
    visited = torch.zeros(2, 3, 2, dtype=torch.bool)
    out = reward_terms(uav, landmarks, visited, l_wave=L_WAVE, bs_radius=BS_RADIUS)
    assert out.batch_size == (2, 3, 4)
    for k in REWARD_TERMS:
        assert out[k].shape == (2, 3, 4)
    # Each batch element equals its unbatched computation.
    single = reward_terms(
        uav[1, 2], landmarks[1, 2], visited[1, 2], l_wave=L_WAVE, bs_radius=BS_RADIUS
    )
    for k in REWARD_TERMS:
        assert torch.allclose(out[k][1, 2], single[k])
    # Moving the BS and everything else together changes nothing.
    shift = torch.tensor([3.0, -2.0])
    moved = reward_terms(
        uav + shift,
        landmarks + shift,
        visited,
        l_wave=L_WAVE,
        bs_radius=BS_RADIUS,
        bs_pos=shift.expand(2, 3, 2),
    )
    for k in REWARD_TERMS:
        assert torch.allclose(out[k], moved[k], atol=1e-5)
