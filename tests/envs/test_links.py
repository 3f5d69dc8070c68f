"""The link-model seam: the unit disc is the env as it was, ``sinr`` reduces to it without
interference and only loses links to interference, and every consumer asks the model."""

from pathlib import Path

import gymnasium
import pytest
import torch

from uav_marl.config import Config, SinrConfig
from uav_marl.envs import RelayPolicy, UavSwarmEnv
from uav_marl.envs.graph import node_positions, pairwise_distance
from uav_marl.envs.links import LINK_MODELS, Sinr, UnitDisc, make_link
from uav_marl.envs.rewards import connectivity_reward, reward_term_tensors, reward_terms

REFERENCE = Path(__file__).parents[1] / "data" / "unit_disc_reference.pt"


def node_distances(uav_pos: torch.Tensor) -> torch.Tensor:
    nodes = node_positions(uav_pos)
    return pairwise_distance(nodes, nodes)


def random_swarm(batch: int, n: int, seed: int, spread: float = 12.0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return (torch.rand(batch, n, 2, generator=g) * 2 - 1) * spread


@pytest.fixture(scope="module")
def reference():
    """Adjacency, reward terms and 10 env steps' rewards of main before link models
    (commit 60231f1), for random states and actions of swarms of 1 to 40 UAVs (a UAV at the
    BS and, from n = 3, two UAVs exactly ``l_wave`` apart: the boundary is not linked)."""
    return torch.load(REFERENCE, weights_only=True)


def test_unit_disc_is_main_bit_for_bit(reference):
    link = UnitDisc(5.0)
    for n, ref in reference.items():
        adj = link.adjacency(node_distances(ref["pos"]))
        assert torch.equal(adj, ref["adjacency"]), n
        terms = reward_term_tensors(
            ref["pos"], ref["landmarks"], ref["visited"], link=link, bs_radius=0.5
        )
        assert torch.equal(torch.stack(terms), ref["terms"]), n  # R_c among them, exactly
        assert torch.equal(connectivity_reward(adj), ref["terms"][2][..., 0]), n
        b, m = ref["landmarks"].shape[:2]
        env = UavSwarmEnv(num_envs=b, n_uavs=n, n_landmarks=m, accel=5.0, seed=n)
        td = env.reset()
        for t, action in enumerate(ref["actions"].long()):
            td.set(("agents", "action"), action)
            td = env.step(td)
            assert torch.equal(td["next", "agents", "reward"][..., 0], ref["env_rewards"][t]), n
            td = td["next"]


@pytest.mark.parametrize("n", [1, 2, 6, 40])
def test_sinr_without_interference_is_the_unit_disc_at_its_derived_range(n):
    link = Sinr(5.0, activity=0.0)
    assert link.range == 5.0 and link.threshold_db == pytest.approx(link.snr_db_at(5.0))
    dist = node_distances(random_swarm(64, n, seed=n))
    assert torch.equal(link.adjacency(dist), UnitDisc(5.0).adjacency(dist))
    # The quality is the unit disc's too, and the SINR rule agrees with the adjacency.
    sinr, unit = link.quality(dist), UnitDisc(5.0).quality(dist)
    assert torch.equal(sinr.capacity, unit.capacity)
    off = ~torch.eye(n + 1, dtype=torch.bool)
    away = (dist - 5.0).abs() > 1e-3  # float rounding decides pairs on the boundary
    linked = link.adjacency(dist)
    assert torch.equal((sinr.sinr_db > link.threshold_db)[off & away], linked[off & away])


@pytest.mark.parametrize("carrier_sense", [0.0, 1.0])
def test_interference_only_removes_links(carrier_sense):
    dist = node_distances(random_swarm(128, 8, seed=3, spread=8.0))
    previous = UnitDisc(5.0).adjacency(dist)
    for activity in (0.01, 0.05, 0.2, 1.0):
        adj = Sinr(5.0, activity=activity, carrier_sense=carrier_sense).adjacency(dist)
        assert not (adj & ~previous).any(), activity  # never a link the quieter air lacked
        previous = adj
    assert previous.sum() < UnitDisc(5.0).adjacency(dist).sum()  # and some are lost
    # One more transmitter (a ninth UAV) never adds a link between the first eight.
    swarm = random_swarm(128, 9, seed=4, spread=8.0)
    link = Sinr(5.0, activity=0.3, carrier_sense=carrier_sense)
    with_ninth = link.adjacency(node_distances(swarm))[..., :9, :9]
    without = link.adjacency(node_distances(swarm[:, :8]))
    assert not (with_ninth & ~without).any()
    assert (without & ~with_ninth).any()


def test_capacity_is_monotone_in_sinr_and_shannons():
    link = Sinr(5.0, activity=0.1)
    quality = link.quality(node_distances(random_swarm(64, 6, seed=5, spread=6.0)))
    off = ~torch.eye(7, dtype=torch.bool).expand(64, 7, 7)
    sinr, capacity = quality.sinr_db[off], quality.capacity[off]
    order = sinr.argsort()
    assert (capacity[order].diff() >= 0).all()
    linked = capacity > 0
    expected = 20e6 * torch.log2(1 + 10 ** (sinr[linked] / 10))
    torch.testing.assert_close(capacity[linked], expected)
    # At the range, a unit-disc link carries B log2(1 + SNR(l_wave)) (48.8 Mbit/s here).
    edge = float(UnitDisc(5.0).capacity_at(torch.tensor(5.0 - 1e-4)))
    assert edge == pytest.approx(20e6 * torch.log2(torch.tensor(1 + 10**0.6463)).item(), 1e-3)


def test_the_budget_is_the_textbook_one():
    link = UnitDisc(5.0)
    assert link.noise_dbm == pytest.approx(-174 + 73.0103 + 7, abs=1e-3)  # kT B F
    # Friis at 1 m and 2.4 GHz, 20 log10(4 pi f / c) = 40.05 dB; SNR(d0) = 20 - 40.05 + 93.99.
    assert link.reference_snr_db == pytest.approx(20 - 40.0520 + 93.9897, abs=1e-3)
    # 10 alpha dB per decade of distance.
    assert link.snr_db_at(0.5) - link.snr_db_at(5.0) == pytest.approx(25.0)


@pytest.mark.parametrize(
    "keywords, message",
    [
        ({"activity": 1.5}, r"link\.activity must be in \[0, 1\], got 1\.5"),
        ({"path_loss_exponent": 9}, r"link\.path_loss_exponent must be in \[1\.5, 6\]"),
        ({"bandwidth_hz": 0}, r"link\.bandwidth_hz must be in \[1000, 10000000000\], got 0"),
        ({"carrier_sense": -1}, r"link\.carrier_sense must be >= 0"),
        ({"metres_per_unit": 0}, r"link\.metres_per_unit must be > 0"),
        ({"threshold_db": 90}, r"link\.threshold_db must be in \[-20, 60\]"),
        ({"tx_power_dbm": -30, "threshold_db": 50}, r"range .* must be longer than"),
        ({"activty": 0.1}, r"link='sinr'.*activty"),
    ],
)
def test_out_of_range_radio_parameters_are_refused_by_name(keywords, message):
    with pytest.raises(ValueError, match=message):
        make_link(5.0, {"name": "sinr", **keywords})
    with pytest.raises(ValueError, match=message):  # the env's own argument, same message
        UavSwarmEnv(link={"name": "sinr", **keywords})


def test_a_link_model_is_chosen_by_name_mapping_or_instance():
    assert isinstance(make_link(5.0), UnitDisc) and isinstance(make_link(5.0, "sinr"), Sinr)
    model = Sinr(4.0, activity=0.2)
    assert make_link(4.0, model) is model
    assert make_link(4.0, model.config()).config() == model.config()
    with pytest.raises(ValueError, match="l_wave"):
        make_link(5.0, model)
    with pytest.raises(ValueError, match=r"link must be one of \['a2g', 'sinr', 'unit_disc'\]"):
        make_link(5.0, "radio")
    assert sorted(LINK_MODELS) == ["a2g", "sinr", "unit_disc"]


def test_every_consumer_asks_the_link_model():
    """R_c and R_u's spacing, the env's metrics, the relay's chain and the front doors follow
    the link model: an explicit threshold that halves the range halves the relay's links."""
    link = Sinr(5.0, activity=0.0, threshold_db=Sinr(5.0).snr_db_at(2.5))
    assert link.range == pytest.approx(2.5, rel=1e-5)
    env = UavSwarmEnv(num_envs=2, link=link, accel=5.0, seed=0)
    assert env.link is link and RelayPolicy(env).link_length == pytest.approx(0.9 * 2.5, 1e-5)
    uav = torch.tensor([[[3.0, 0.0]], [[2.0, 0.0]]])  # beyond / within the shorter range
    terms = reward_terms(uav, torch.zeros(2, 1, 2), torch.ones(2, 1, dtype=torch.bool),
                         bs_radius=0.5, link=link)  # fmt: skip
    assert terms["connectivity"][:, 0].tolist() == [-1.0, 0.0]  # -N_zero / (n (n + 1))
    assert terms["separation"].flatten().tolist() == [0.0, 0.0]  # a lone UAV
    gym_env = gymnasium.make("uav_marl/UavSwarm-v0", link="sinr", n_uavs=3)
    assert isinstance(gym_env.unwrapped.swarm.link, Sinr)
    from uav_marl.envs.pettingzoo import parallel_env

    assert isinstance(parallel_env(link={"name": "sinr", "activity": 0.3}).swarm.link, Sinr)


def test_a_config_picks_the_link_model():
    from tests.helpers import compose_config
    from uav_marl.builders import make_env

    cfg = compose_config("env/link=sinr", "env.link.activity=0.3", "env.link.carrier_sense=0")
    assert isinstance(cfg.env.link, SinrConfig)
    env = make_env(cfg.env, num_envs=2, device=torch.device("cpu"), seed=0)
    assert isinstance(env.base_env.link, Sinr)
    assert (env.base_env.link.activity, env.base_env.link.carrier_sense) == (0.3, 0.0)
    assert isinstance(make_env(Config().env, num_envs=1, device="cpu", seed=0).base_env.link,
                      UnitDisc)  # fmt: skip


def test_sinr_cuts_the_relays_network_as_activity_grows():
    """The unit disc's relay chains (spaced by l_wave) flown on the paper's swarm (MPE
    actuation): they hold under the unit disc and lose links as more nodes transmit at once."""
    rates = []
    unit_disc_relay = RelayPolicy(UavSwarmEnv(num_envs=32, accel=5.0, seed=0))
    for link in (
        "unit_disc",
        {"name": "sinr", "activity": 0.02},
        {"name": "sinr", "activity": 0.3},
    ):
        env = UavSwarmEnv(num_envs=32, accel=5.0, link=link, seed=0)
        rates.append(float(env.rollout(100, unit_disc_relay)["next", "connected"].float().mean()))
    assert rates[0] == 1.0 and rates[0] > rates[1] > rates[2]


def test_a_chain_range_is_the_spacing_below_which_a_straight_chain_keeps_its_links():
    """Under the unit disc (and sinr without interference) it is the range; under sinr with
    carrier sensing at activity 0.5 a chain holds below half the range (nodes two hops apart
    hear each other), checked against the adjacency of chains just below and above it; the
    relay spaces its chains by it and keeps more of its network under interference."""
    assert UnitDisc(5.0).chain_range(6) == Sinr(5.0, activity=0.0).chain_range(6) == 5.0
    busy = Sinr(5.0, activity=0.5)
    chain = busy.chain_range(6)
    assert chain == pytest.approx(2.5, abs=0.01) and busy.chain_range(1) == 5.0
    for spacing, holds in ((0.99 * chain, True), (1.01 * chain, False)):
        line = torch.arange(7.0) * spacing  # the BS, then six UAVs
        adj = busy.adjacency((line.view(-1, 1) - line.view(1, -1)).abs())
        assert bool(adj.diagonal(offset=1).all()) == holds
    assert Sinr(5.0, activity=1.0, carrier_sense=0.0).chain_range(6) == 0.0
    with pytest.raises(ValueError, match="no chain of UAVs keeps its links"):
        RelayPolicy(UavSwarmEnv(num_envs=1, link={"name": "sinr", "activity": 1.0,
                                                 "carrier_sense": 0.0}))  # fmt: skip
    env = UavSwarmEnv(num_envs=32, accel=5.0, link={"name": "sinr", "activity": 0.5}, seed=0)
    relay = RelayPolicy(env)
    assert relay.link_length == pytest.approx(0.9 * chain)
    fixed = RelayPolicy(UavSwarmEnv(num_envs=32, accel=5.0, seed=0))
    rates = [float(env.rollout(100, p)["next", "connected"].float().mean()) for p in (fixed, relay)]
    assert rates[1] > rates[0] + 0.2


def test_the_capacity_term_rewards_the_landmarks_rate():
    """R_cap: 0 when the landmark's nearest UAV relays ``capacity_rate`` to the BS, -1 when
    the landmark has no access link; off (no term) unless w_capacity is set."""
    assert "capacity" not in UavSwarmEnv(num_envs=1).reward_term_names
    env = UavSwarmEnv(num_envs=1, n_uavs=1, n_landmarks=1, w_capacity=2.0, capacity_rate=1e6)
    assert env.reward_term_names[-1] == "capacity" and env.reward_weights["capacity"] == 2.0
    link = env.link
    visited = torch.zeros(2, 1, dtype=torch.bool)
    uav = torch.tensor([[[2.0, 0.0]], [[2.0, 0.0]]])
    landmark = torch.tensor([[[2.5, 0.0]], [[9.0, 0.0]]])
    terms = reward_terms(uav, landmark, visited, bs_radius=0.5, link=link, capacity_rate=1e6)
    rate = float(link.capacity_at(torch.tensor(2.0)))  # the UAV's one-hop route
    high = reward_terms(uav, landmark, visited, bs_radius=0.5, link=link, capacity_rate=2 * rate)
    assert terms["capacity"][:, 0].tolist() == [0.0, -1.0]
    assert high["capacity"][0, 0].item() == pytest.approx(-0.5, abs=1e-5)
    with pytest.raises(ValueError, match=r"capacity_rate must be > 0"):
        UavSwarmEnv(capacity_rate=0)
