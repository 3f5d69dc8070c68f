import pytest
import torch

from uav_marl.envs.graph import adjacency, connected_to_bs, hop_counts, reachability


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
