"""The spanning-tree relay count (uav_marl.planning.relay_bound), against hand computations
and networkx's minimum spanning tree."""

import math

import networkx as nx
import pytest
import torch

from uav_marl.planning import minimum_uavs, spanning_tree_relays
from uav_marl.planning.relay_bound import tree_edge_lengths


def test_no_relay_when_every_landmark_is_within_the_link_range_of_the_bs():
    landmarks = torch.tensor([[[3.0, 0.0], [0.0, -4.0]], [[-4.9, 0.0], [0.0, 4.99]]])
    assert spanning_tree_relays(landmarks, 5.0).tolist() == [0, 0]
    assert minimum_uavs(landmarks, 5.0).tolist() == [2, 2]  # a UAV at each landmark


def test_landmarks_on_a_line_need_a_chain_each_gap():
    # Gaps 7, 5 and 14 from the BS outwards: 1, 1 (a link of exactly 5 is not shorter than
    # L_wave) and 2 relays.
    landmarks = torch.tensor([[[7.0, 0.0], [12.0, 0.0], [26.0, 0.0]]])
    assert tree_edge_lengths(landmarks)[0].sort().values.tolist() == [5.0, 7.0, 14.0]
    assert spanning_tree_relays(landmarks, 5.0).tolist() == [4]
    assert minimum_uavs(landmarks, 5.0).tolist() == [7]
    assert spanning_tree_relays(landmarks, 5.0001).tolist() == [3]


def test_a_three_landmark_layout_by_hand():
    """A (6, 0), B (6, 8), C (-3, -4), L_wave 5. Distances: BS-C 5, BS-A 6, A-B 8, BS-B 10,
    A-C 9.85, B-C 15; the tree is BS-C, BS-A, A-B (19 long), one relay on each edge."""
    landmarks = torch.tensor([[[6.0, 0.0], [6.0, 8.0], [-3.0, -4.0]]])
    assert tree_edge_lengths(landmarks)[0].sort().values.tolist() == pytest.approx([5, 6, 8])
    assert spanning_tree_relays(landmarks, 5.0).tolist() == [3]
    assert minimum_uavs(landmarks, 5.0).tolist() == [6]
    assert spanning_tree_relays(landmarks, 8.5).tolist() == [0]


def test_landmarks_visited_at_reset_need_no_uav():
    landmarks = torch.tensor([[[0.2, 0.1], [9.0, 0.0]]])
    assert minimum_uavs(landmarks, 5.0, visit_radius=0.5).tolist() == [1 + 1]


def test_the_tree_is_networkx_minimum_spanning_tree_on_random_layouts():
    gen = torch.Generator().manual_seed(0)
    landmarks = (torch.rand(64, 5, 2, generator=gen) * 2 - 1) * 13
    lengths = tree_edge_lengths(landmarks)
    for e in range(64):
        nodes = [(0.0, 0.0), *map(tuple, landmarks[e].tolist())]
        graph = nx.Graph()
        for i in range(6):
            for j in range(i + 1, 6):
                graph.add_edge(i, j, weight=math.dist(nodes[i], nodes[j]))
        tree = nx.minimum_spanning_tree(graph)
        expected = sorted(d["weight"] for _, _, d in tree.edges(data=True))
        assert lengths[e].sort().values.tolist() == pytest.approx(expected, rel=1e-5)
        relays = sum(math.floor(w / 5.0) for w in expected)
        assert spanning_tree_relays(landmarks[e : e + 1], 5.0).item() == relays


def test_a_bad_link_range_is_refused():
    with pytest.raises(ValueError, match="l_wave"):
        spanning_tree_relays(torch.zeros(1, 1, 2), 0.0)


def test_visited_landmarks_leave_the_tree():
    landmarks = torch.tensor([[[7.0, 0.0], [12.0, 0.0], [26.0, 0.0]]] * 3)
    open_ = torch.tensor([[True, True, True], [False, True, True], [False, False, False]])
    # All open: 4 relays + 3; (7, 0) visited: BS-(12, 0) 12 and 14 -> 2 + 2 relays + 2; none.
    assert spanning_tree_relays(landmarks, 5.0, open_).tolist() == [4, 4, 0]
    assert minimum_uavs(landmarks, 5.0, open_=open_).tolist() == [7, 6, 0]
