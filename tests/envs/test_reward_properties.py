"""Property tests of the reward terms on random swarms (hypothesis), n from 1 to 40.

Swarms are drawn by hypothesis as (n, m, seed, spread, visited flags): positions come from a
seeded torch generator (so every example is reproducible from what hypothesis prints) and are
continuous, hence free of distance ties almost surely; the permutation test skips the rare
tie explicitly (R_u's nearest neighbour is then ambiguous and may differ in at-BS status).
"""

from collections import deque

import pytest
import torch

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import assume, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from uav_marl.envs import REWARD_TERMS, adjacency, reward_terms  # noqa: E402

L_WAVE, BS_RADIUS = 5.0, 0.5
PROPERTY = settings(max_examples=60, deadline=None)


@st.composite
def swarms(draw, max_uavs: int = 40):
    """``(uav_pos [n, 2], landmark_pos [m, 2], visited [m])`` of a random scene: UAVs spread
    over about ``spread`` units around the BS (some of them at it), landmarks over 13."""
    n = draw(st.integers(1, max_uavs))
    m = draw(st.integers(1, 5))
    seed = draw(st.integers(0, 2**31 - 1))
    spread = draw(st.sampled_from([0.3, 2.0, 5.0, 15.0, 60.0]))
    g = torch.Generator().manual_seed(seed)
    uav = torch.randn(n, 2, generator=g, dtype=torch.float64) * spread
    at_bs = torch.rand(n, generator=g) < draw(st.sampled_from([0.0, 0.3]))
    uav[at_bs] *= BS_RADIUS / (uav[at_bs].norm(dim=-1, keepdim=True) + 1.0)  # inside the disc
    landmarks = (torch.rand(m, 2, generator=g, dtype=torch.float64) * 2 - 1) * 13.0
    visited = torch.tensor(draw(st.lists(st.booleans(), min_size=m, max_size=m)))
    return uav.float(), landmarks.float(), visited


def terms_of(uav, landmarks, visited) -> dict[str, torch.Tensor]:
    td = reward_terms(uav, landmarks, visited, l_wave=L_WAVE, bs_radius=BS_RADIUS)
    return {k: td[k] for k in REWARD_TERMS}


def has_distance_ties(uav: torch.Tensor) -> bool:
    d = torch.cdist(uav.double(), uav.double())
    d = d[~torch.eye(len(uav), dtype=torch.bool)].reshape(len(uav), -1) if len(uav) > 1 else d
    s = d.sort(dim=-1).values
    return bool((s[:, 1:] - s[:, :-1]).abs().lt(1e-5).any()) if s.shape[-1] > 1 else False


@PROPERTY
@given(swarms(), st.randoms(use_true_random=False))
def test_permuting_the_uavs_permutes_their_terms_and_nothing_else(scene, rnd):
    uav, landmarks, visited = scene
    assume(not has_distance_ties(uav))
    perm = torch.tensor(rnd.sample(range(len(uav)), len(uav)))
    before, after = terms_of(uav, landmarks, visited), terms_of(uav[perm], landmarks, visited)
    for k in REWARD_TERMS:
        torch.testing.assert_close(after[k], before[k][perm], rtol=1e-5, atol=1e-4, msg=k)


SYMMETRIES = {
    "rotate 90": torch.tensor([[0.0, -1.0], [1.0, 0.0]]),
    "rotate 180": torch.tensor([[-1.0, 0.0], [0.0, -1.0]]),
    "rotate 270": torch.tensor([[0.0, 1.0], [-1.0, 0.0]]),
    "reflect x": torch.tensor([[-1.0, 0.0], [0.0, 1.0]]),
    "reflect y": torch.tensor([[1.0, 0.0], [0.0, -1.0]]),
    "reflect diagonal": torch.tensor([[0.0, 1.0], [1.0, 0.0]]),
}


@PROPERTY
@given(swarms(), st.sampled_from(sorted(SYMMETRIES)))
def test_symmetries_of_the_action_set_leave_every_term_unchanged(scene, name):
    """90-degree rotations and axis reflections about the BS map the five actions onto
    themselves and preserve every distance: no term may change."""
    uav, landmarks, visited = scene
    r = SYMMETRIES[name]
    before = terms_of(uav, landmarks, visited)
    after = terms_of(uav @ r.T, landmarks @ r.T, visited)
    for k in REWARD_TERMS:
        torch.testing.assert_close(after[k], before[k], rtol=1e-6, atol=1e-5, msg=k)


def reachable_from(start: int, nodes: list[tuple[float, float]]) -> set[int]:
    """Breadth-first search over links shorter than L_wave (a reference written independently
    of the package's matrix-power reachability)."""
    seen, queue = {start}, deque([start])
    while queue:
        i = queue.popleft()
        for j, q in enumerate(nodes):
            dist = ((nodes[i][0] - q[0]) ** 2 + (nodes[i][1] - q[1]) ** 2) ** 0.5
            if j not in seen and dist < L_WAVE:
                seen.add(j)
                queue.append(j)
    return seen


def nodes_of(uav: torch.Tensor) -> list[tuple[float, float]]:
    """[BS, u_1, ..., u_n] as plain tuples."""
    return [(0.0, 0.0)] + [tuple(p) for p in uav.tolist()]


def reaches_bs(uav: torch.Tensor) -> list[bool]:
    seen = reachable_from(0, nodes_of(uav))
    return [j in seen for j in range(1, len(uav) + 1)]


def zero_entries_of_the_closure(uav: torch.Tensor) -> int:
    """Zero entries of A^n: node pairs with no path, by BFS from every node."""
    nodes = nodes_of(uav)
    return sum(len(nodes) - len(reachable_from(i, nodes)) for i in range(len(nodes)))


@PROPERTY
@given(swarms())
def test_connectivity_counts_unreachable_pairs_and_is_zero_exactly_when_all_reach_the_bs(scene):
    uav, landmarks, visited = scene
    n = len(uav)
    r_c = terms_of(uav, landmarks, visited)["connectivity"]
    assert torch.all(r_c == r_c[0])  # shared
    k = -float(r_c[0]) * n * (n + 1)
    assert k == pytest.approx(round(k), abs=1e-3) and round(k) >= 0  # -k / (n (n + 1))
    assert round(k) == zero_entries_of_the_closure(uav)
    assert (float(r_c[0]) == 0.0) == all(reaches_bs(uav))
    assert torch.equal(adjacency(uav, L_WAVE), adjacency(uav, L_WAVE).transpose(-1, -2))


@PROPERTY
@given(st.integers(1, 40), st.integers(0, 2**31 - 1))
def test_exactly_one_uav_cut_off_costs_two_over_n_plus_one(n, seed):
    """A connected swarm (a random walk of steps shorter than L_wave from the BS) plus one
    UAV far from all of them."""
    g = torch.Generator().manual_seed(seed)
    steps = torch.randn(n - 1, 2, generator=g)
    steps = steps / steps.norm(dim=-1, keepdim=True) * (torch.rand(n - 1, 1, generator=g) * 4.5)
    chain = torch.cumsum(steps, dim=0) if n > 1 else torch.zeros(0, 2)
    far = chain.abs().max() + 100.0 if n > 1 else torch.tensor(100.0)
    uav = torch.cat([chain, torch.stack([far, far]).reshape(1, 2)])
    assert reaches_bs(uav) == [True] * (n - 1) + [False]
    r_c = terms_of(uav, torch.zeros(1, 2), torch.tensor([True]))["connectivity"]
    torch.testing.assert_close(r_c, torch.full((n,), -2.0 / (n + 1)))


@PROPERTY
@given(swarms())
def test_landmark_term_is_non_positive_and_zero_exactly_when_all_are_visited(scene):
    uav, landmarks, visited = scene
    r_l = terms_of(uav, landmarks, visited)["landmark"]
    assert torch.all(r_l <= 0) and torch.all(r_l == r_l[0])
    if visited.all():
        assert torch.all(r_l == 0)
    else:  # an unvisited landmark is never exactly under a UAV in a continuous draw
        assert torch.all(r_l < 0)


@PROPERTY
@given(swarms(max_uavs=10), st.integers(0, 2**31 - 1), st.floats(0.01, 20.0))
def test_moving_away_from_every_unvisited_landmark_never_raises_the_landmark_term(
    scene, seed, length
):
    uav, landmarks, visited = scene
    assume(not visited.all())
    g = torch.Generator().manual_seed(seed)
    j = int(torch.randint(len(uav), (1,), generator=g))
    step = torch.randn(2, generator=g)
    step = step / step.norm() * length
    moved = uav.clone()
    moved[j] += step
    open_landmarks = landmarks[~visited]
    assume(
        bool(
            (
                (open_landmarks - moved[j]).norm(dim=-1) >= (open_landmarks - uav[j]).norm(dim=-1)
            ).all()
        )
    )
    before = terms_of(uav, landmarks, visited)["landmark"][0]
    after = terms_of(moved, landmarks, visited)["landmark"][0]
    assert float(after) <= float(before) + 1e-5


@PROPERTY
@given(swarms())
def test_separation_is_non_positive_and_base_is_zero_or_minus_one(scene):
    uav, landmarks, visited = scene
    t = terms_of(uav, landmarks, visited)
    assert torch.all(t["separation"] <= 0)
    at_bs = uav.norm(dim=-1) <= BS_RADIUS
    assert torch.equal(t["base"], torch.where(at_bs, 0.0, -1.0))
    assert torch.all(t["separation"][at_bs] == 0)


@PROPERTY
@given(st.integers(2, 40), st.integers(0, 2**31 - 1), st.sampled_from([0.0, 1e3, 1e6]))
def test_every_term_is_finite_for_coincident_and_far_away_uavs(n, seed, far):
    g = torch.Generator().manual_seed(seed)
    spot = torch.randn(1, 2, generator=g) * 10
    uav = spot.repeat(n, 1)  # all coincident
    uav[: n // 2] += far  # half of them up to 1e6 units away (still coincident among themselves)
    landmarks = torch.randn(3, 2, generator=g) * 1e6
    for visited in (torch.tensor([False, False, False]), torch.tensor([True, False, True])):
        for k, v in terms_of(uav, landmarks, visited).items():
            assert torch.isfinite(v).all(), (k, v)
