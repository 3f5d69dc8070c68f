"""The replay's mapping from the env to ns-3, its refusals and its summaries: everything that
needs no ns-3 (the fast lane; the replays themselves are in test_replay.py, ``-m netsim``)."""

import json
import math
import sys

import numpy as np
import pytest
import torch

from uav_marl.envs.graph import node_positions, pairwise_distance
from uav_marl.envs.links import make_link
from uav_marl.netsim.episodes import Episodes, load_episodes, save_episodes
from uav_marl.netsim.ns3_replay import MISSING_NS3, ns3_missing, offered_per_step
from uav_marl.netsim.options import NetsimOptions
from uav_marl.netsim.scenario import (
    BLOCKED_LOSS_DB,
    channel_of,
    matrix_loss_db,
    path_loss_db,
    scenario_of,
)
from uav_marl.netsim.summary import _p95, markdown_table, summarise


def test_unit_disc_range_is_l_wave_in_metres():
    for l_wave, metres in ((5.0, 100.0), (3.0, 250.0)):
        link = make_link(l_wave, {"name": "unit_disc", "metres_per_unit": metres})
        channel = channel_of(link)
        assert channel.kind == "range"
        assert channel.max_range_m == pytest.approx(l_wave * metres)


@pytest.mark.parametrize(("exponent", "metres"), [(2.0, 100.0), (2.5, 100.0), (3.5, 10.0)])
def test_sinr_sensitivity_is_the_power_at_the_env_range(exponent, metres):
    """ns-3's log-distance loss with the channel's numbers leaves exactly the sensitivity at the
    env's range: without interference a frame is received just inside it and not beyond."""
    link = make_link(
        5.0, {"name": "sinr", "path_loss_exponent": exponent, "metres_per_unit": metres}
    )
    c = channel_of(link)
    assert c.kind == "log_distance" and c.exponent == exponent
    range_m = link.range * link.metres_per_unit
    ns3_loss = c.reference_loss_db + 10 * c.exponent * math.log10(range_m / c.reference_distance_m)
    assert c.tx_power_dbm - ns3_loss == pytest.approx(c.rx_sensitivity_dbm, abs=1e-9)
    # and the env's own SNR at the range is its threshold: the two budgets agree
    assert link.snr_db_at(link.range) == pytest.approx(link.threshold_db, abs=1e-9)
    assert float(path_loss_db(link, torch.tensor(link.range))) == pytest.approx(ns3_loss)


def test_a2g_matrix_is_the_env_path_loss():
    """Each pair's loss is the env's: free space between UAVs (the budget's l_wave at
    PL_max), the air-to-ground loss's free-space equivalent between a UAV and the ground."""
    link = make_link(5.0, {"name": "a2g"})
    channel = channel_of(link)
    assert channel.kind == "matrix"
    assert channel.tx_power_dbm - channel.rx_sensitivity_dbm == pytest.approx(link.max_path_loss_db)
    uav = torch.tensor([[[5.0, 0.0, 1.0], [10.0, 0.0, 1.0]]], dtype=torch.float64)
    landmarks = torch.tensor([[12.0, 0.0]], dtype=torch.float64)
    sc = scenario_of(uav, landmarks, link, NetsimOptions())
    loss = torch.from_numpy(sc.loss_db[0])
    # UAV-UAV 5 units apart in free space: exactly the budget
    assert float(loss[1, 2]) == pytest.approx(link.max_path_loss_db, abs=1e-6)
    # UAV-BS: the env's own adjacency agrees with the loss against the budget
    nodes = node_positions(uav[0])
    dist = pairwise_distance(nodes, nodes)
    adj = link.adjacency(dist, nodes)
    assert bool(adj[0, 1]) == bool(loss[0, 1] <= link.max_path_loss_db)
    # ground pairs (BS-landmark) are blocked by default
    assert float(loss[0, 3]) == BLOCKED_LOSS_DB
    direct = matrix_loss_db(
        torch.cat([nodes, torch.tensor([[12.0, 0.0, 0.0]], dtype=torch.float64)]),
        torch.tensor([True, False, False, True]),
        link,
    )
    assert float(direct[2, 3]) == pytest.approx(float(loss[2, 3]))


def test_scenario_waypoints_are_the_episode_in_metres():
    link = make_link(5.0)
    uav = torch.randn(11, 3, 2) * 4
    landmarks = torch.tensor([[6.0, -2.0], [1.0, 9.0]])
    sc = scenario_of(uav, landmarks, link, NetsimOptions())
    assert sc.waypoints_m.shape == (11, 6, 3)
    assert np.allclose(sc.waypoints_m[:, 1:4, :2], uav.numpy() * 100, atol=1e-4)
    assert np.all(sc.waypoints_m[:, 0] == 0)  # the BS at the origin
    assert np.allclose(sc.waypoints_m[:, 4:, :2], landmarks.numpy() * 100)
    assert np.all(sc.waypoints_m[..., 2] == 0)  # the plane
    # the BS and the landmarks are blocked from each other, never from the UAVs
    ground = [0, 4, 5]
    assert all(sc.blocked[i, j] for i in ground for j in ground if i != j)
    assert not sc.blocked[1:4].any() and not sc.blocked[:, 1:4].any()
    assert not scenario_of(uav, landmarks, link, NetsimOptions(ground_links=True)).blocked.any()


def test_scenario_in_the_air_keeps_altitude():
    link = make_link(5.0, {"name": "a2g"})
    uav = torch.rand(4, 2, 3) + torch.tensor([0.0, 0.0, 1.0])
    sc = scenario_of(uav, torch.zeros(1, 2), link, NetsimOptions())
    assert np.allclose(sc.waypoints_m[:, 1:3], uav.numpy() * 100, atol=1e-4)
    assert np.all(sc.waypoints_m[:, 3, 2] == 0)  # the landmark on the ground


@pytest.mark.parametrize(
    ("link", "message"),
    [
        ({"name": "sinr", "carrier_sense": 0.5}, "env.link.carrier_sense=0.5 is not matched"),
        ({"name": "a2g", "activity": 0.1}, "env.link.activity=0.1"),
    ],
)
def test_unmatched_link_models_are_refused_by_name(link, message):
    with pytest.raises(ValueError, match=message):
        channel_of(make_link(5.0, link))


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("routing", "batman", r"routing must be one of \['aodv', 'olsr', 'dsdv'\]"),
        ("rate_bps", 0.0, r"rate_bps must be in \(0, 100000000.0\]"),
        ("rate_bps", -5.0, r"rate_bps must be in \(0"),
        ("telemetry_bps", -1.0, r"telemetry_bps must be in \[0"),
        ("seconds_per_step", 0.0, r"seconds_per_step must be in \(0, 60\]"),
        ("packet_bytes", 2000, r"packet_bytes must be an integer in \[12, 1472\]"),
        ("ns3_seed", 0, r"ns3_seed must be an integer >= 1"),
        ("wifi_rate_mbps", 11, r"wifi_rate_mbps must be one of 802.11g's OFDM rates"),
        ("olsr_tc_s", 0.0, r"olsr_tc_s must be in \(0, 60\]"),
        ("aodv_destination_only", 1, "aodv_destination_only must be true or false"),
    ],
)
def test_bad_options_are_refused_by_name(key, value, message):
    with pytest.raises(ValueError, match=message):
        NetsimOptions(**{key: value}).check()


def test_offered_packets_follow_the_onoff_schedule():
    """Packet k >= 1 at k * interval, strictly before the traffic's end: 64 kbit/s of 512-byte
    packets is one every 64 ms, 15.625 a second."""
    options = NetsimOptions(rate_bps=64_000, packet_bytes=512, seconds_per_step=1.0)
    sent = offered_per_step(options, 40)
    assert sent.sum() == 624  # 40 / 0.064 = 625, the 625th falls on the end
    assert set(sent.tolist()) == {15, 16}
    half = offered_per_step(NetsimOptions(rate_bps=64_000, seconds_per_step=0.5), 80)
    assert half.sum() == 624 and len(half) == 80


def test_delay_p95_from_the_histogram():
    histogram = {2: 90, 7: 5, 40: 5}  # 1 ms bins
    assert _p95(histogram) == pytest.approx(0.0075)
    assert math.isnan(_p95({}))


def _fake_results(episodes=3, steps=5, m=2):
    results = []
    for e in range(episodes):
        tx = [10 * steps] * m
        rx = [5 * steps + e] * m
        results.append(
            {
                "tx": tx,
                "rx": rx,
                "rx_bytes": [r * 540 for r in rx],
                "delay_sum_s": [0.01 * r for r in rx],
                "delay_histogram": [{10: r} for r in rx],
                "step_tx": [[10] * m] * steps,
                "step_rx": [[5] * m] * steps,
                "step_delay_sum_s": [[0.05] * m] * steps,
                "telemetry_tx": 0,
                "telemetry_rx": 0,
                "control_packets": 100 + e,
                "control_bytes": 5000,
                "duration_s": float(steps),
                "wall_s": 1.0,
            }
        )
    return results


def test_summary_figures_and_table():
    results = _fake_results()
    heard = torch.zeros(3, 5, 2, dtype=torch.bool)
    heard[:, :, 0] = True
    graph = {"heard": heard, "route_bps": torch.full((3, 5, 2), 2e6)}
    s = summarise(results, graph, meta={"routing": "olsr", "packet_bytes": 512})
    assert s["pdr"] == pytest.approx((25 + 26 + 27) * 2 / 300)
    assert s["delay_mean_s"] == pytest.approx(0.01)
    assert s["delay_p95_s"] == pytest.approx(0.0105)
    assert s["throughput_bps"] == pytest.approx(8 * 512 * (25 + 26 + 27) * 2 / (5 * 3))
    assert s["control_packets"] == pytest.approx(101)
    assert s["heard_share"] == pytest.approx(0.5)
    assert [row["heard_share"] for row in s["per_landmark"]] == [1.0, 0.0]
    assert s["over_time"]["pdr"] == pytest.approx([0.5] * 5)
    json.dumps(s)  # netsim.json
    table = markdown_table({"relay": s})
    assert "| relay | olsr | all | 0.520 | 0.500 | 10.0 | 10.5 |" in table
    assert table.count("\n") == 2 + 3


def _episodes(count=2, steps=4, n=3, m=2):
    return Episodes(
        uav_position=torch.rand(count, steps + 1, n, 2),
        landmark_position=torch.rand(count, m, 2),
        env={"l_wave": 5.0, "n_uavs": n, "dims": 2, "link": {"name": "unit_disc"}},
        policy="scripted relay",
        seed=1,
        coverage_final=[0.5] * count,
        connected_rate=[1.0] * count,
    )


def test_episodes_file_round_trip(tmp_path):
    episodes = _episodes()
    save_episodes(episodes, tmp_path / "episodes.npz")
    back = load_episodes(tmp_path / "episodes.npz")
    assert torch.equal(back.uav_position, episodes.uav_position)
    assert torch.equal(back.landmark_position, episodes.landmark_position)
    assert back.policy == "scripted relay" and back.env == episodes.env
    assert not list(tmp_path.glob("*.tmp*"))


def test_bad_episodes_files_are_refused_by_name(tmp_path):
    missing = tmp_path / "nope.npz"
    with pytest.raises(ValueError, match=f"episodes_file={missing}: no such file"):
        load_episodes(missing)
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match=f"episodes_file={garbage}: not an episodes file"):
        load_episodes(garbage)
    other = tmp_path / "other.npz"
    np.savez(other, something=np.zeros(3))
    with pytest.raises(ValueError, match="missing"):
        load_episodes(other)
    wrong = _episodes()
    wrong.env = {**wrong.env, "n_uavs": 6}  # a file whose env is not its arrays'
    save_episodes(wrong, tmp_path / "wrong.npz")
    with pytest.raises(ValueError, match="3 UAVs in uav_position, env.n_uavs=6"):
        load_episodes(tmp_path / "wrong.npz")
    bad = _episodes()
    bad.uav_position[0, 1, 0, 0] = float("nan")
    save_episodes(bad, tmp_path / "nan.npz")
    with pytest.raises(ValueError, match="not finite"):
        load_episodes(tmp_path / "nan.npz")


def test_missing_ns3_is_one_line_naming_the_extra(monkeypatch, capsys):
    """Without the ns3 package the command stops before Hydra with one line that names the
    extra to install (the missing import faked)."""
    monkeypatch.setitem(sys.modules, "ns", None)
    assert ns3_missing() == MISSING_NS3
    assert '".[ns3]"' in MISSING_NS3 and "\n" not in MISSING_NS3
    from uav_marl.cli import netsim

    monkeypatch.setattr(sys, "argv", ["uav-marl-netsim", "policy=relay"])
    with pytest.raises(SystemExit) as stopped:
        netsim.main()
    assert stopped.value.code == MISSING_NS3


def test_a_threshold_below_what_80211g_decodes_is_refused():
    """At 250 m a unit the derived sinr threshold is -3.5 dB over the noise: the env links where
    802.11g at 6 Mbit/s cannot decode (4 dB), so ns-3's range would be shorter."""
    link = make_link(5.0, {"name": "sinr", "metres_per_unit": 250.0})
    with pytest.raises(ValueError, match=r"below what ns-3's 802.11g decodes at wifi_rate_mbps=6"):
        channel_of(link)
    fine = make_link(5.0, {"name": "sinr"})  # 6.5 dB: decoded at 6 Mbit/s, not at 24
    assert channel_of(fine, 6).kind == "log_distance"
    with pytest.raises(ValueError, match="wifi_rate_mbps=24"):
        channel_of(fine, 24)
