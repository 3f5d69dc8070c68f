import math

import networkx as nx
import pytest
import torch

from uav_marl.envs.graph import adjacency, connected_to_bs, hop_counts, reachability, widest_path


def test_adjacency_links_strictly_below_l_wave_with_self_loops():
    uav = torch.tensor([[3.0, 0.0], [8.0, 0.0], [20.0, 0.0]])
    adj = adjacency(uav, l_wave=5.0)
    # BS-u1 is 3 (linked); u1-u2 is exactly 5 (not < 5, no link); u3 is far from all.
    expected = torch.eye(4, dtype=torch.bool)
    expected[0, 1] = expected[1, 0] = True
    assert torch.equal(adj, expected)


def test_reachability_matches_integer_matrix_power():
    gen = torch.Generator().manual_seed(1)
    for n in (1, 2, 3, 5, 8):
        uav = torch.rand(64, n, 2, generator=gen) * 12 - 6
        adj = adjacency(uav, l_wave=4.0)
        for hops in (0, 1, 2, 3, n):
            power = torch.linalg.matrix_power(adj.double(), hops)
            assert torch.equal(reachability(adj, hops), power > 0), (n, hops)


def test_reachability_exact_for_long_chains_where_integer_powers_overflow():
    n = 60  # A^60 of a path graph has entries far beyond int64 / float32 exactness
    uav = torch.stack([torch.arange(1, n + 1) * 4.0, torch.zeros(n)], dim=-1)
    adj = adjacency(uav, l_wave=5.0)
    assert connected_to_bs(adj).all()
    assert torch.equal(hop_counts(adj), torch.arange(n + 1))
    uav[30:, 1] = 100.0  # cut the chain after the 30th UAV
    adj = adjacency(uav, l_wave=5.0)
    connected = connected_to_bs(adj)
    assert connected[:30].all() and not connected[30:].any()
    # The detached UAVs still form their own chain with each other.
    assert reachability(adj)[31, n].item()


def test_hop_counts_relay_and_cut_off():
    uav = torch.tensor([[[4.0, 0.0], [8.0, 0.0], [0.0, 30.0]]])
    assert hop_counts(adjacency(uav, 5.0)).tolist() == [[0, 1, 2, -1]]


def test_batched_leading_dims():
    uav = torch.rand(2, 3, 4, 2) * 10
    adj = adjacency(uav, 5.0)
    assert adj.shape == (2, 3, 5, 5)
    assert connected_to_bs(adj).shape == (2, 3, 4)
    with pytest.raises(ValueError, match="hops"):
        reachability(adj, -1)


def _random_graphs(batch: int, n_nodes: int, seed: int):
    """Random symmetric adjacencies (true diagonal) and link capacities (0 off the links,
    +inf on the diagonal), as a link model gives them."""
    g = torch.Generator().manual_seed(seed)
    upper = torch.rand(batch, n_nodes, n_nodes, generator=g) < 0.25
    adj = torch.triu(upper, diagonal=1)
    adj = adj | adj.transpose(-1, -2) | torch.eye(n_nodes, dtype=torch.bool)
    weights = torch.rand(batch, n_nodes, n_nodes, generator=g) * 100
    weights = torch.triu(weights, diagonal=1)
    weights = weights + weights.transpose(-1, -2)
    capacity = torch.where(adj, weights, 0.0).masked_fill(
        torch.eye(n_nodes, dtype=torch.bool), math.inf
    )
    return adj, capacity


def _networkx_routes(adj, capacity):
    """Hop counts and widest-path bottlenecks from node 0, by networkx (the reference)."""
    graph = nx.Graph()
    n_nodes = adj.shape[-1]
    graph.add_nodes_from(range(n_nodes))
    for i, j in zip(*torch.nonzero(torch.triu(adj, diagonal=1), as_tuple=True), strict=True):
        graph.add_edge(int(i), int(j), capacity=float(capacity[i, j]))
    lengths = nx.single_source_shortest_path_length(graph, 0)
    hops = [lengths.get(v, -1) for v in range(n_nodes)]
    # Widest path: the bottleneck between 0 and v on the maximum spanning tree.
    tree = nx.maximum_spanning_tree(graph, weight="capacity")
    widest = [math.inf] + [0.0] * (n_nodes - 1)
    for v in range(1, n_nodes):
        if nx.has_path(tree, 0, v):
            path = nx.shortest_path(tree, 0, v)
            widest[v] = min(
                tree[a][b]["capacity"] for a, b in zip(path[:-1], path[1:], strict=True)
            )
    return hops, widest


@pytest.mark.parametrize("n_nodes", [2, 3, 7, 12, 41])
def test_hop_counts_and_widest_paths_match_networkx(n_nodes):
    adj, capacity = _random_graphs(16, n_nodes, seed=n_nodes)
    hops, widest = hop_counts(adj), widest_path(capacity)
    assert hops.shape == widest.shape == (16, n_nodes)
    for b in range(16):  # row by row against networkx, and each row alone = the batch's row
        expected_hops, expected_widest = _networkx_routes(adj[b], capacity[b])
        assert hops[b].tolist() == expected_hops
        assert widest[b].tolist() == pytest.approx(expected_widest)
        assert torch.equal(hop_counts(adj[b]), hops[b])
        assert torch.equal(widest_path(capacity[b]), widest[b])
    # Any leading batch dimensions.
    shaped = adj.reshape(2, 8, n_nodes, n_nodes)
    assert torch.equal(hop_counts(shaped), hops.reshape(2, 8, n_nodes))


def test_network_state_of_a_chain_and_its_blocks():
    from uav_marl.envs.links import UnitDisc
    from uav_marl.envs.network import network_state

    link = UnitDisc(5.0)
    uav = torch.tensor([[[3.0, 0.0], [7.0, 0.0], [20.0, 0.0]]]).expand(10, 3, 2)
    landmark = torch.tensor([[[8.0, 0.0], [20.0, 1.0]]]).expand(10, 2, 2)
    net = network_state(uav, landmark, link)
    cap = lambda d: float(link.capacity_at(torch.tensor(d)))  # noqa: E731
    assert net["hops"][0].tolist() == [1, 2, -1]
    assert net["bottleneck"][0].tolist() == pytest.approx([cap(3.0), cap(4.0), 0.0])
    # Landmark 0: access 1 unit to UAV 2, then its route (4 units at the narrowest);
    # landmark 1: next to the cut-off UAV 3: nothing reaches the BS.
    assert net["landmark_capacity"][0].tolist() == pytest.approx([cap(4.0), 0.0])
    assert net["landmark_route"][0].tolist() == pytest.approx([cap(4.0), 0.0])
    small = network_state(uav, landmark, link, block=64)  # one row per block
    assert all(torch.equal(small[k], net[k]) for k in net)
