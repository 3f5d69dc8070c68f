"""Episodes replayed in ns-3 (``pytest -m netsim``; needs the ns3 extra, CI's netsim lane): what
a static chain delivers, the waypoints, the seeds, the unit mapping, the command end to end.

Each test module process imports ns-3 once (about 15-30 s); every replay after that takes
well under a second."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
import torch

from tests.helpers import REPO, assert_image
from uav_marl.envs.links import make_link
from uav_marl.envs.network import network_state
from uav_marl.netsim.ns3_replay import NetsimError, ns3_missing, simulate
from uav_marl.netsim.options import NetsimOptions
from uav_marl.netsim.replay import replay_all
from uav_marl.netsim.scenario import scenario_of

_REQUIRED = os.environ.get("UAV_MARL_REQUIRE_NS3") == "1"  # CI's netsim lane: never skip
pytestmark = [
    pytest.mark.netsim,
    pytest.mark.skipif(not _REQUIRED and ns3_missing() is not None, reason="needs the ns3 extra"),
]

STEPS = 40


def _static(uavs, landmarks, steps=STEPS):
    """A swarm holding ``uavs [n, 2]`` for ``steps`` steps, and its landmarks ``[m, 2]``."""
    uav = torch.tensor(uavs, dtype=torch.float32)
    return uav.expand(steps + 1, *uav.shape).clone(), torch.tensor(landmarks)


# a chain of three UAVs 4.5 units apart (l_wave 5), the landmark 3.5 beyond the last
CHAIN = ([[4.5, 0.0], [9.0, 0.0], [13.5, 0.0]], [[17.0, 0.0]])
# the last UAV 5.6 from the one before it: the chain is cut, the landmark 4.4 from it
BROKEN = ([[4.5, 0.0], [9.0, 0.0], [14.6, 0.0]], [[19.0, 0.0]])


def _heard(uav, landmarks, link):
    net = network_state(uav[1:], landmarks.expand(uav.shape[0] - 1, -1, -1), link)
    return (net["landmark_capacity"] > 0).float().mean().item()


# sinr without the env's expected interference (activity 0): its graph's range is then l_wave,
# as ns-3's is for a chain carrying one flow (with the default activity 0.1 the env's graph
# already cuts this 4.5-unit chain: docs/netsim.md)
LINKS = ["unit_disc", {"name": "sinr", "activity": 0.0}]


@pytest.mark.parametrize("link_name", LINKS, ids=["unit_disc", "sinr"])
@pytest.mark.parametrize("routing", ["aodv", "olsr"])
def test_a_static_chain_delivers_and_a_cut_one_delivers_nothing(routing, link_name):
    link = make_link(5.0, link_name)
    options = NetsimOptions(routing=routing, settle_s=10.0)
    uav, landmarks = _static(*CHAIN)
    result = simulate(scenario_of(uav, landmarks, link, options), options)
    assert result["rx"][0] / result["tx"][0] >= 0.95, result
    assert _heard(uav, landmarks, link) == 1.0  # the graph: heard at every step
    uav, landmarks = _static(*BROKEN)
    cut = simulate(scenario_of(uav, landmarks, link, options), options)
    assert cut["tx"][0] > 0 and cut["rx"][0] == 0, cut
    assert _heard(uav, landmarks, link) == 0.0


@pytest.mark.parametrize(("link", "dims"), [("unit_disc", 2), ("a2g", 3)])
def test_the_waypoints_are_the_episode_at_every_step(link, dims):
    """ns-3's nodes stand where the episode's UAVs stood after every step (within 1 cm)."""
    generator = torch.Generator().manual_seed(3)
    steps = torch.randn(STEPS, 4, dims, generator=generator) * 0.2
    uav = torch.cumsum(torch.cat([torch.zeros(1, 4, dims), steps]), 0)
    if dims == 3:
        uav[..., 2] = uav[..., 2].abs() + 1.0
    options = NetsimOptions(settle_s=3.0, seconds_per_step=0.5)
    scenario = scenario_of(uav, torch.tensor([[2.0, 1.0]]), make_link(5.0, link), options)
    result = simulate(scenario, options, record_positions=True)
    ns3 = np.asarray(result["positions_m"])  # [T+1, N, 3]
    assert ns3.shape == scenario.waypoints_m.shape
    assert np.abs(ns3 - scenario.waypoints_m).max() < 0.01
    assert np.allclose(ns3[:, 1:5, :dims], uav.numpy() * 100, atol=0.01)


def test_same_seed_same_figures_another_seed_changes_only_the_random():
    # two landmarks sharing one chain: contention, so backoffs and jitter matter
    uav, landmarks = _static([[4.0, 0.0], [8.0, 0.0], [12.0, 0.0]], [[14.0, 1.0], [14.0, -1.0]])
    link = make_link(5.0)

    def replay(seed):
        options = NetsimOptions(routing="aodv", ns3_seed=seed, rate_bps=400_000)
        out = simulate(scenario_of(uav, landmarks, link, options), options, record_positions=True)
        out.pop("wall_s")
        return out

    first, again, other = replay(1), replay(1), replay(2)
    assert first == again
    for key in ("tx", "positions_m", "step_tx", "duration_s"):  # not random: the same
        assert other[key] == first[key]
    random = ("delay_sum_s", "control_packets", "rx", "step_rx")
    assert any(other[key] != first[key] for key in random)


@pytest.mark.parametrize(
    ("link_name", "metres"),
    [("unit_disc", 100.0), ("unit_disc", 250.0), ("sinr", 100.0), ("sinr", 50.0)],
)
def test_l_wave_in_metres_is_the_ns3_range(link_name, metres):
    """One UAV serving a landmark below it delivers when the UAV is just inside l_wave of the
    BS and nothing just beyond it, at any scale of units (sinr's scales are those whose
    threshold 802.11g decodes: test_mapping.py refuses the others)."""
    link = make_link(5.0, {"name": link_name, "metres_per_unit": metres})
    options = NetsimOptions(settle_s=4.0, routing="olsr")
    delivered = {}
    inside = 0.98
    for factor in (inside, 1.02):
        uav, landmarks = _static([[5.0 * factor, 0.0]], [[5.0 * factor, 0.5]], steps=10)
        result = simulate(scenario_of(uav, landmarks, link, options), options)
        delivered[factor] = result["rx"][0] / result["tx"][0]
    assert delivered[inside] >= 0.95 and delivered[1.02] == 0.0, delivered


def test_an_ns3_abort_stops_the_replay_naming_the_episode():
    """A worker that ns-3 aborts (here: waypoints back in time, a schedule no episode of ours
    makes) fails the replay with the episode named; nothing is returned as if complete."""
    link = make_link(5.0)
    good = NetsimOptions(settle_s=1.0)
    uav, landmarks = _static(*CHAIN, steps=5)
    scenario = scenario_of(uav, landmarks, link, good)
    backwards = NetsimOptions(settle_s=1.0)
    backwards.seconds_per_step = -1.0  # unchecked on purpose
    with pytest.raises(NetsimError, match="episode [01]: the ns-3 worker process died"):
        replay_all([scenario, scenario], backwards, workers=2, progress=False)


def test_the_command_replays_the_evaluation_episodes(tmp_path):
    """``uav-marl-netsim`` on the relay: netsim.json (overall and per landmark), the table, the
    figure and the episodes; the env's heard share is the evaluation's own figure of the same
    episodes, and the saved episodes replay under another protocol without flying again."""
    out = tmp_path / "relay"
    cmd = [sys.executable, "-m", "uav_marl.cli.netsim", "policy=relay", "preset=mission"]
    args = ["episodes=2", "routing=olsr", "workers=2", "experiment.torch_threads=1"]
    proc = subprocess.run(
        [*cmd, *args, f"hydra.run.dir={out}"], cwd=REPO, capture_output=True, text=True, timeout=600
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads((out / "netsim.json").read_text())
    for key in ("pdr", "delay_mean_s", "delay_p95_s", "throughput_bps", "control_packets"):
        assert key in summary and key in summary["per_landmark"][0] or key == "control_packets"
    assert summary["routing"] == "olsr" and summary["policy"] == "scripted relay"
    assert len(summary["per_landmark"]) == 2 and len(summary["over_time"]["pdr"]) == 100
    assert 0 < summary["pdr"] <= 1 and summary["control_packets"] > 0
    assert "| scripted relay | olsr | all |" in (out / "netsim.md").read_text()
    assert_image(out / "netsim.png", "PNG")

    from tests.helpers import compose_config
    from uav_marl.envs import RelayPolicy
    from uav_marl.evaluation import run_episodes

    cfg = compose_config("experiment=mission")
    metrics, _ = run_episodes(RelayPolicy, cfg, episodes=2, seed=12345, device=torch.device("cpu"))
    assert summary["heard_share"] == pytest.approx(metrics["net/landmark_heard"], abs=1e-6)

    again = tmp_path / "dsdv"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "uav_marl.cli.netsim",
            f"episodes_file={out / 'episodes.npz'}",
            "routing=dsdv",
            "workers=1",
            f"hydra.run.dir={again}",
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    replayed = json.loads((again / "netsim.json").read_text())
    assert replayed["routing"] == "dsdv" and replayed["heard_share"] == summary["heard_share"]
    assert not (again / "episodes.npz").exists()  # replayed, not flown


def test_aodv_destination_only_keeps_a_stacked_swarm_routable():
    """Six UAVs stacked on the BS, one landmark in range, one out of it (the hovering swarm of
    the study): under RFC 3561's default, where a node with a route answers a request for it,
    the landmark in range is left with no route; answered at the destination only, it
    delivers."""
    uav, landmarks = _static([[0.0, 0.0]] * 6, [[3.0, 2.0], [-9.0, 7.0]], steps=100)
    link = make_link(5.0)
    pdr = {}
    for only in (False, True):
        options = NetsimOptions(routing="aodv", aodv_destination_only=only)
        result = simulate(scenario_of(uav, landmarks, link, options), options)
        pdr[only] = result["rx"][0] / result["tx"][0]
    assert pdr[False] < 0.1 and pdr[True] >= 0.95, pdr
    near = network_state(uav[1:], landmarks.expand(100, -1, -1), link)["landmark_capacity"]
    assert bool((near[:, 0] > 0).all()) and not bool((near[:, 1] > 0).any())  # the graph's view
