"""3-D flight (``env.dims=3``, issue 43): the plane untouched, the altitude band, the two
vertical actions, the air-to-ground link model's derived ranges and footprint, the relay in
the air and the front doors' checkers."""

import math
from pathlib import Path

import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

from uav_marl.envs import RelayPolicy, UavSwarmEnv, UavSwarmGymEnv
from uav_marl.envs.air_to_ground import ENVIRONMENTS, excess_loss_db, mean_path_loss_db
from uav_marl.envs.graph import node_positions, pairwise_distance
from uav_marl.envs.heuristics import bs_reach, relay_allocation, relay_altitudes, slots_of
from uav_marl.envs.links import AirToGround, Sinr, UnitDisc, make_link

QUICK3D = dict(
    n_uavs=3,
    n_landmarks=1,
    limit=6.0,
    accel=5.0,
    visit_radius=1.0,
    shared_reward=True,
    dims=3,
    link={"name": "a2g"},
)
PAPER3D = dict(n_uavs=6, n_landmarks=2, limit=13.0, accel=5.0, dims=3, link="a2g",
               z_min=0.0, z_max=3.0)  # fmt: skip  # fmt: skip
pytestmark = pytest.mark.filterwarnings("ignore:.*(infinity|ignoring unknown reset|tested using)")


def step(env, actions):
    td = TensorDict({("agents", "action"): torch.as_tensor(actions)}, batch_size=[env.num_envs])
    return env.step(td)["next"]


def test_dims_2_is_the_plane_and_ignores_the_altitude_band():
    plain = UavSwarmEnv(num_envs=16, seed=3, accel=5.0)
    banded = UavSwarmEnv(num_envs=16, seed=3, accel=5.0, dims=2, z_min=1.0, z_max=1.5)
    assert (
        (plain.obs_dim, plain.n_actions)
        == (banded.obs_dim, banded.n_actions)
        == (4 + 6 + 20 + 6, 5)
    )
    a, b = plain.rollout(30, RelayPolicy(plain)), banded.rollout(30, RelayPolicy(banded))
    assert a["next", "agents", "position"].shape[-1] == 2
    assert torch.equal(a["next", "agents", "observation"], b["next", "agents", "observation"])
    assert torch.equal(a["next", "agents", "reward"], b["next", "agents", "reward"])


def test_the_air_has_seven_actions_and_altitude_and_vertical_speed_in_the_observation():
    env = UavSwarmEnv(num_envs=2, n_uavs=2, n_landmarks=1, accel=5.0, dims=3, z_min=0.0, z_max=2.0)
    n, m, d = 2, 1, 3
    assert env.n_actions == 7
    assert env.obs_dim == 2 * d + (d + 1) * m + 2 * d * (n - 1) + n
    td = env.reset()
    assert td["agents", "position"].shape == (2, n, 3)
    assert torch.equal(td["agents", "position"][..., 2], torch.zeros(2, n))  # home at z_min
    nxt = step(env, [[5, 6], [5, 0]])  # up; down (held at the ground)
    pos, vel = nxt["agents", "position"], nxt["agents", "velocity"]
    climb = env.accel * env.dt * env.dt  # one step of thrust from rest
    assert torch.allclose(pos[0, 0], torch.tensor([0.0, 0.0, climb]))
    assert torch.equal(pos[0, 1], torch.zeros(3)) and vel[0, 1, 2] == 0  # stopped at the bound
    obs = nxt["agents", "observation"]
    assert torch.allclose(obs[0, 0, :3], vel[0, 0])  # own velocity: its vertical speed last
    assert torch.allclose(obs[0, 0, 3:6], pos[0, 0])  # own position: its altitude last
    landmark = torch.cat([nxt["landmark_position"][0, 0], torch.zeros(1)])
    assert torch.allclose(obs[0, 0, 6:9], landmark - pos[0, 0])  # the ground below it
    check_env_specs(env)


@settings(max_examples=25, deadline=None)
@given(
    actions=st.lists(st.lists(st.integers(0, 6), min_size=3, max_size=3), min_size=1, max_size=40),
    band=st.tuples(st.floats(0.0, 1.0), st.floats(0.05, 2.0)),
)
def test_altitude_stays_in_its_band_under_every_action_sequence(actions, band):
    z_min, z_max = band[0], band[0] + band[1]
    env = UavSwarmEnv(num_envs=1, n_uavs=3, n_landmarks=1, accel=5.0, dims=3, z_min=z_min,
                      z_max=z_max, seed=0)  # fmt: skip
    env.reset()
    for row in actions:
        nxt = step(env, [row])
        z, vz = nxt["agents", "position"][..., 2], nxt["agents", "velocity"][..., 2]
        assert bool(((z >= z_min) & (z <= z_max)).all())
        at_bound = (z == z_min) | (z == z_max)
        # A UAV pushed onto a bound stops there: no speed carrying it through.
        assert bool((vz[at_bound & (z == z_max)] <= 0).all())
        assert bool((vz[at_bound & (z == z_min)] >= 0).all())


@pytest.mark.parametrize(
    ("keyword", "value", "message"),
    [
        ("dims", 4, r"dims must be an integer in \[2, 3\], got 4"),
        ("z_min", -0.5, r"z_min must be >= 0, got -0.5"),
        ("z_max", 0.0, r"z_max must be > 0.0, got 0.0"),
    ],
)
def test_a_bad_altitude_setting_is_refused_by_name(keyword, value, message):
    with pytest.raises(ValueError, match=message):
        UavSwarmEnv(**{"dims": 3, keyword: value})


def test_a_bad_a2g_setting_is_refused_by_name():
    with pytest.raises(
        ValueError, match=r"link.environment must be one of \['dense_urban', 'highrise'"
    ):
        make_link(5.0, {"name": "a2g", "environment": "rural"})
    with pytest.raises(ValueError, match="link.metres_per_unit must be > 0, got 0.0"):
        make_link(5.0, {"name": "a2g", "metres_per_unit": 0.0})
    with pytest.raises(ValueError, match="path_loss_exponent must be 2 under a2g"):
        make_link(5.0, {"name": "a2g", "path_loss_exponent": 2.5})
    with pytest.raises(ValueError, match="needs the nodes' positions"):
        make_link(5.0, "a2g").adjacency(torch.zeros(3, 3))


def chain(heights, xs) -> torch.Tensor:
    """Node positions ``[N, 3]``: the BS at the origin, UAVs at ``(x, 0, h)``."""
    uavs = torch.tensor([[x, 0.0, h] for x, h in zip(xs, heights, strict=True)])
    return node_positions(uavs)


@pytest.mark.parametrize("environment", sorted(ENVIRONMENTS))
def test_a2g_links_uavs_in_free_space_up_to_l_wave_and_the_bs_by_al_hourani(environment):
    link = AirToGround(5.0, environment=environment)
    # UAV-UAV: free space, range exactly l_wave (the derived budget), at any altitude.
    nodes = chain([3.0, 3.0], [0.0, 4.999])
    adj = link.adjacency(pairwise_distance(nodes, nodes), nodes)
    assert adj[1, 2]
    nodes = chain([3.0, 3.0], [0.0, 5.001])
    assert not link.adjacency(pairwise_distance(nodes, nodes), nodes)[1, 2]
    # UAV-BS: Al-Hourani's mean loss against the same budget, i.e. at elevation theta the
    # slant range is l_wave 10^(-excess(theta) / 20).
    for theta in (15.0, 40.0, 75.0):
        excess = float(excess_loss_db(torch.tensor(theta, dtype=torch.float64),
                                      ENVIRONMENTS[environment]))  # fmt: skip
        slant = 5.0 * 10 ** (-excess / 20)
        for factor, linked in ((0.999, True), (1.001, False)):
            d = slant * factor
            nodes = chain([d * math.sin(math.radians(theta))], [d * math.cos(math.radians(theta))])
            assert bool(link.adjacency(pairwise_distance(nodes, nodes), nodes)[0, 1]) is linked
        # ... which is the path loss in dB of air_to_ground, at the budget.
        d_m = slant * link.metres_per_unit
        loss = mean_path_loss_db(torch.tensor(d_m * math.cos(math.radians(theta))),
                                 torch.tensor(d_m * math.sin(math.radians(theta))),
                                 link.frequency_hz, ENVIRONMENTS[environment])  # fmt: skip
        assert float(loss) == pytest.approx(link.max_path_loss_db, abs=1e-3)


@pytest.mark.parametrize("environment", sorted(ENVIRONMENTS))
def test_the_a2g_footprint_is_visit_radius_at_the_optimal_altitude_and_narrower_elsewhere(
    environment,
):
    radius = 0.5
    link = AirToGround(5.0, environment=environment)
    best = link.best_altitude(radius, 0.0, 100.0)
    assert best == pytest.approx(radius * math.tan(math.radians(link.optimal_elevation_deg)))

    def footprint(h: float) -> float:
        x = torch.linspace(0.0, 3 * radius, 30001)
        d = torch.sqrt(x**2 + h**2)
        visited = link.ground_distance(d, torch.full_like(d, h)) <= link.visit_reach(radius)
        return float(x[visited].max()) if bool(visited.any()) else 0.0

    assert footprint(best) == pytest.approx(radius, abs=2e-4)
    assert footprint(0.6 * best) < radius - 1e-3
    assert footprint(1.5 * best) < radius - 1e-3


def test_distance_models_ignore_the_nodes_positions_bit_for_bit():
    gen = torch.Generator().manual_seed(0)
    uavs = torch.rand(16, 6, 3, generator=gen) * 6
    nodes = node_positions(uavs)
    dist = pairwise_distance(nodes, nodes)
    for link in (UnitDisc(5.0), Sinr(5.0, activity=0.3)):
        assert torch.equal(link.adjacency(dist), link.adjacency(dist, nodes))
        assert torch.equal(link.quality(dist).capacity, link.quality(dist, None, nodes).capacity)
        assert link.best_altitude(0.5, 0.2, 3.0) == 0.2  # the footprint shrinks with height


def test_the_relay_flies_quick3d_high_for_the_bs_and_low_over_the_landmark():
    env = UavSwarmEnv(num_envs=32, seed=11, **QUICK3D)
    relay = RelayPolicy(env)
    assert relay.altitudes.visit == pytest.approx(env.link.best_altitude(1.0, 0.0, 3.0))
    # The first hop high where the BS hears farthest, the rest low at the footprint's best.
    assert relay.first_hop.altitude > relay.altitudes.chain == relay.altitudes.visit
    nxt = env.rollout(100, relay)["next"]
    assert float(nxt["coverage"][:, -1].mean()) >= 0.95
    assert float(nxt["connected"].float().mean()) >= 0.99
    # It climbs and comes home: altitude used, within the band.
    z = nxt["agents", "position"][..., 2]
    assert float(z.max()) > relay.altitudes.visit and float(z.max()) <= env.z_max


def test_the_gymnasium_and_pettingzoo_doors_pass_their_checkers_in_the_air():
    pettingzoo_test = pytest.importorskip("pettingzoo.test")
    from uav_marl.envs.pettingzoo import parallel_env

    kw = dict(QUICK3D, max_steps=12)
    gym_env = UavSwarmGymEnv(render_mode="rgb_array", **kw)
    check_env(gym_env)
    assert gym_env.action_space.nvec.tolist() == [7, 7, 7]
    frame = gym_env.render()
    assert frame.shape == (400, 400, 3) and frame.dtype == np.uint8
    pettingzoo_test.parallel_api_test(parallel_env(**kw), num_cycles=20)
    assert parallel_env(**kw).action_space("uav_0").n == 7


def test_the_relay_slot_feature_in_the_air_is_the_relays_3d_target():
    env = UavSwarmEnv(num_envs=8, seed=2, relay_slot_feature=True, **QUICK3D)
    relay = RelayPolicy(env)
    td = env.reset()
    for _ in range(15):
        td = env.step(relay(td))["next"]
    slot = td["agents", "observation"][..., -3:]
    expected = relay.targets(td) - td["agents", "position"]
    assert torch.allclose(slot, expected) and bool((expected[..., 2] != 0).any())


def test_a2g_with_activity_is_sinr_over_the_free_space_equivalent_distances():
    gen = torch.Generator().manual_seed(4)
    uavs = torch.rand(32, 6, 3, generator=gen) * torch.tensor([8.0, 8.0, 3.0])
    nodes = node_positions(uavs)
    dist = pairwise_distance(nodes, nodes)
    quiet, busy = AirToGround(5.0), AirToGround(5.0, activity=0.4)
    sinr = Sinr(5.0, activity=0.4, path_loss_exponent=2.0)
    equivalent = quiet._equivalent(dist, nodes)
    assert torch.equal(busy.adjacency(dist, nodes), sinr.adjacency(equivalent))
    assert torch.equal(busy.quality(dist, None, nodes).sinr_db, sinr.quality(equivalent).sinr_db)
    # Interference only removes links, and removes some.
    loud, calm = busy.adjacency(dist, nodes), quiet.adjacency(dist, nodes)
    assert bool((loud <= calm).all()) and bool((loud < calm).any())
    assert make_link(5.0, busy.config()).config() == busy.config()


def test_a_landmark_is_heard_in_the_air_as_al_hourani_allows_not_as_the_disc_does():
    from uav_marl.envs.rewards import reward_terms

    uav = torch.tensor([[1.0, 0.0, 1.0]])  # 45 degrees above a point 1 from the BS: linked
    below, aside = torch.tensor([[1.0, 0.0]]), torch.tensor([[1.0, 4.5]])
    visited = torch.zeros(1, dtype=torch.bool)

    def heard(landmark, link):
        terms = reward_terms(uav, landmark, visited, link=link, bs_radius=0.5, delivery_rate=0.0)
        return float(terms["delivery"][0])

    a2g, disc = AirToGround(5.0), UnitDisc(5.0)
    assert heard(below, a2g) == heard(below, disc) == 1.0
    # 4.6 units of slant at 12 degrees: within the disc, but 18 dB of urban excess loss away.
    assert heard(aside, disc) == 1.0 and heard(aside, a2g) == 0.0


def test_the_excess_uavs_bound_in_the_air_follows_the_air_relays_tree():
    """A landmark 9 units out: in the plane (L_wave 5) a UAV at it and floor(9 / 5) = 1
    relay. In the air under a2g urban the BS hears a UAV far only at an elevation: the bound's
    edge from the BS pays for a high first hop (within the BS's farthest reach, 2.96 units)
    and a UAV-UAV link down to the footprint's altitude (4.49 more) before relays 5 apart:
    floor((9 - 7.45) / 5) + 2 = 2 relays; an edge between landmarks is the plane's (free
    space). Hovering flies none: excess -(landmarks + relays). With interference the air relay
    flies one altitude and the bound spaces relays at its chain range there (about 3 units)."""
    from uav_marl.envs import StayPolicy
    from uav_marl.metrics import episode_metrics
    from uav_marl.planning.relay_bound import AirSpacing, spanning_tree_relays, tree_spacing

    kwargs = dict(num_envs=2, n_uavs=6, n_landmarks=2, accel=5.0, max_steps=5)
    plane = UavSwarmEnv(**kwargs)
    air = UavSwarmEnv(**kwargs, dims=3, link={"name": "a2g"})
    disc_air = UavSwarmEnv(**kwargs, dims=3)
    noisy = UavSwarmEnv(**kwargs, dims=3, link={"name": "a2g", "activity": 0.3})
    assert tree_spacing(plane) == tree_spacing(disc_air) == plane.link.range == 5.0
    spacing = tree_spacing(air)
    assert isinstance(spacing, AirSpacing) and spacing.range == 5.0
    hop = first_hop_of(air)
    assert spacing.first == pytest.approx(bs_reach(air.link, hop.altitude) + 4.49, abs=0.02)
    assert 7.3 < spacing.first < 7.6 and 0.9 < spacing.direct < 1.3
    one_altitude = tree_spacing(noisy)
    chain = relay_altitudes(noisy).chain
    assert one_altitude == noisy.link.chain_range(6, resolution=500, altitude=chain) < 5.0
    # Edges: the BS to (9, 0) pays the first hop; (9, 0) to (13, 0) is 4 of free space.
    layout = torch.tensor([[9.0, 0.0], [13.0, 0.0]])
    assert spanning_tree_relays(layout[None], spacing).tolist() == [2]
    assert spanning_tree_relays(layout[None], 5.0).tolist() == [1]
    # 3 units out: the BS hears no low UAV there, so one high first hop; a landmark within
    # the BS's low reach needs none, and one beyond it links that landmark's UAV for free.
    near = torch.tensor([[[3.0, 0.0], [3.0, 0.5]]])
    assert spanning_tree_relays(near, spacing).tolist() == [1]
    assert spanning_tree_relays(near, 5.0).tolist() == [0]
    assert spanning_tree_relays(torch.tensor([[[0.5, 0.0], [3.0, 0.0]]]), spacing).tolist() == [0]
    for env, relays in ((plane, 1), (air, 2)):
        data = env.rollout(5, StayPolicy(env), tensordict=env.reset_with_landmarks(layout),
                           auto_reset=False)  # fmt: skip
        data["next", "agents", "episode_reward"] = data["next", "agents", "reward"].cumsum(1)
        metrics = episode_metrics(data, env.link, tree_spacing(env))
        assert metrics["excess_uavs"] == pytest.approx(-(2 + relays))


def first_hop_of(env):
    return RelayPolicy(env).first_hop


def test_the_air_relays_first_hop_flies_where_the_bs_link_reaches_farthest():
    """Under a2g the first hop's altitude is the one of [z_min, z_max] at which the BS's link
    reaches farthest (within the search's resolution, 0.05 units), and the BS hears no farther
    than 0.9 x that reach there (the spacing)."""
    env = UavSwarmEnv(num_envs=2, seed=0, **PAPER3D)
    hop = RelayPolicy(env).first_hop
    fine = torch.linspace(env.z_min, env.z_max, 301).tolist()
    reach = [bs_reach(env.link, h, resolution=500) for h in fine]
    best = fine[max(range(len(fine)), key=lambda i: reach[i])]
    assert hop.altitude == pytest.approx(best, abs=0.05)
    assert hop.reach == pytest.approx(0.9 * max(reach), rel=0.01)
    assert 2.2 < hop.altitude < 2.8  # urban: steep enough for the BS, below z_max = 3
    # Above the best altitude or below it, the BS hears a shorter way.
    assert bs_reach(env.link, hop.altitude) > bs_reach(env.link, hop.altitude - 0.5)
    assert bs_reach(env.link, hop.altitude) > bs_reach(env.link, env.z_max) - 1e-6


@pytest.mark.parametrize("distance", [0.8, 3.0, 6.0, 9.5, 14.0])
def test_the_air_relays_chain_holds_every_link_on_a_static_layout(distance):
    """Every UAV parked at its slot (one landmark at ``distance``, the other far out of reach
    of the swarm's last chain): the chain to the near landmark keeps every link to the BS,
    its last UAV visits it, and the first hop is the only one high."""
    env = UavSwarmEnv(num_envs=1, seed=0, **PAPER3D)
    relay = RelayPolicy(env)
    landmarks = torch.tensor([[[distance * 0.6, distance * 0.8], [30.0, 30.0]]])
    env.reset_with_landmarks(landmarks)
    td = env.reset_with_landmarks(landmarks)
    slots = relay.targets(td)  # [1, n, 3]
    chain = (slots[0, :, :2].norm(dim=-1) > 1e-6) | (slots[0, :, 2] > 0)
    env._pos = slots.clone()
    terms = env._observe(_terms_of(env))
    assert bool(terms["connected"].all()), slots
    assert bool(env._newly_visited()[0, 0])
    high = slots[0, chain, 2] > relay.altitudes.chain + 1e-6
    assert int(high.sum()) == (1 if int(chain.sum()) > 1 else 0)


def _terms_of(env):
    from uav_marl.envs.rewards import reward_terms

    return reward_terms(env._pos, env._landmarks, env._visited, link=env.link,
                        bs_radius=env.bs_radius)  # fmt: skip


def test_the_relay_in_the_plane_and_under_the_unit_disc_in_the_air_flies_as_before():
    """Off a2g the relay is the one-altitude relay: no first hop, the chains at one altitude,
    and its slots are ceil(D / spacing) UAVs spread evenly (the plane's relay)."""
    for kwargs in ({"dims": 2}, {"dims": 3, "link": "unit_disc", "z_max": 3.0}):
        env = UavSwarmEnv(num_envs=4, seed=3, n_uavs=6, n_landmarks=2, accel=5.0, **kwargs)
        relay = RelayPolicy(env)
        assert relay.first_hop is None
        td = env.reset()
        slots = relay.targets(td)[..., :2]
        weight = relay_allocation(td["landmark_position"], td["landmark_visited"], 6, 4.5).weight
        torch.testing.assert_close(slots, weight @ td["landmark_position"])


GOLDEN = Path(__file__).parents[1] / "data" / "relay_golden_f73b5ed.pt"


@pytest.mark.parametrize(
    ("name", "kwargs"),
    [("plane", {"dims": 2}), ("air_unit_disc", {"dims": 3, "link": "unit_disc", "z_max": 3.0})],
)
def test_the_relay_off_a2g_flies_the_golden_episodes_action_for_action(name, kwargs):
    """The relay's actions on 16 episodes of 100 steps (6 UAVs, 2 landmarks, seed 11) as main
    flew them before the air relay (commit f73b5ed; ``tests/data/relay_golden_f73b5ed.pt``),
    in the plane and in the air under the unit disc: identical."""
    golden = torch.load(GOLDEN, weights_only=True)[name]
    env = UavSwarmEnv(num_envs=16, n_uavs=6, n_landmarks=2, accel=5.0, seed=11, **kwargs)
    with torch.no_grad():
        td = env.rollout(100, RelayPolicy(env), break_when_any_done=False)
    assert torch.equal(td["landmark_position"][:, 0], golden["landmarks"])
    assert torch.equal(td["agents", "action"].to(torch.int8), golden["actions"])


def _parked(env, relay, landmarks, positions=None):
    """Every UAV parked at the air relay's slot for ``landmarks [1, m, 2]`` (from
    ``positions`` when given): the slots, whether the swarm is connected and which landmarks
    its UAVs visit."""
    td = env.reset_with_landmarks(landmarks)
    if positions is not None:
        td["agents", "position"] = positions
    slots = relay.targets(td)
    env._pos = slots.clone()
    connected = bool(env._observe(_terms_of(env))["connected"].all())
    return slots, connected, env._newly_visited()[0]


def test_the_air_relays_tree_serves_two_landmarks_that_two_first_hops_could_not():
    """Landmarks 10.4 and 11.6 units out, 6.7 apart (a held-out layout of paper3d): a chain
    with its own first hop each needs 3 + 4 = 7 UAVs, more than the swarm's 6, so the
    one-hub-per-chain relay served one at a time. One hub toward both serves both with 6, and
    parked at its slots every link holds, both landmarks are visited and only the hub is high."""
    env = UavSwarmEnv(num_envs=1, seed=0, **PAPER3D)
    relay = RelayPolicy(env)
    hop = relay.first_hop
    theta = math.acos((10.4**2 + 11.6**2 - 6.7**2) / (2 * 10.4 * 11.6))
    landmarks = torch.tensor([[[10.4, 0.0], [11.6 * math.cos(theta), 11.6 * math.sin(theta)]]])
    per_chain = [2 + math.ceil((d - hop.reach - hop.gap) / relay.link_length) for d in (10.4, 11.6)]
    assert sum(per_chain) == 7 > env.n_uavs
    slots, connected, visited = _parked(env, relay, landmarks)
    allocation = relay.allocation(env.reset_with_landmarks(landmarks))
    assert bool((allocation.weight > 0).any(-2).all())  # both landmarks have a chain
    assert connected and bool(visited.all())
    high = slots[0, :, 2] > relay.altitudes.chain + 1e-6
    assert high.tolist() == [True] + [False] * 5  # the hub is UAV 0


def test_the_air_relays_hub_stays_where_it_is_when_that_fits_the_swarm():
    """A hub up at its altitude, at a place from which the swarm still reaches the open
    landmark, keeps that place as its slot (the chain re-forms around it instead of breaking
    while it flies to the cheapest hub), pulled back within the BS's reach when beyond it. On
    its way up (at reset), or from a place that does not fit, it flies to the first of the
    fewest UAVs (toward the landmark)."""
    env = UavSwarmEnv(num_envs=1, seed=0, **PAPER3D)
    relay = RelayPolicy(env)
    reach, altitude = relay.first_hop.reach, relay.first_hop.altitude
    # 6 units out (the second beyond the swarm's reach): from a hub toward it 2 UAVs, from
    # one above the BS 3.
    landmarks = torch.tensor([[[6.0, 0.0], [40.0, 40.0]]])
    td = env.reset_with_landmarks(landmarks)
    cases = (([0.0, 0.0, 0.0], [reach, 0.0]), ([0.0, 0.0, altitude], [0.0, 0.0]),
             ([0.0, -2.0, altitude], [0.0, -2.0]), ([0.0, -5.0, altitude], [0.0, -reach]),
             ([0.0, -2.0, 0.5 * altitude], [reach, 0.0]))  # fmt: skip
    for hub_at, expected in cases:
        positions = td["agents", "position"].clone()
        positions[0, 0] = torch.tensor(hub_at)
        slots, connected, visited = _parked(env, relay, landmarks, positions)
        assert slots[0, 0, :2].tolist() == pytest.approx(expected, abs=1e-5), hub_at
        assert connected and bool(visited[0])
    # 19.5 units out: from the BS's reach behind it the chain would need 7 UAVs; toward it, 5.
    far = torch.tensor([[[19.5, 0.0], [60.0, 60.0]]])
    positions = env.reset_with_landmarks(far)["agents", "position"].clone()
    positions[0, 0] = torch.tensor([-reach, 0.0, altitude])
    slots, connected, visited = _parked(env, relay, far, positions)
    assert slots[0, 0, :2].tolist() == pytest.approx([reach, 0.0], abs=1e-5)
    assert connected and bool(visited[0])


@pytest.mark.parametrize("distance", [3.0, 6.0, 9.5, 14.0])
def test_with_one_landmark_the_tree_is_one_first_hop_and_a_chain_spread_by_one_factor(distance):
    """One landmark served and no hub out yet to keep: the hub at min(reach, D) toward it,
    then the chain's UAVs at gaps gap, L, L, ... scaled by one factor so that the last is over
    the landmark, from UAV 1 (the nearest landmark's visitor) up, the fewest UAVs that
    hold: the chain the one-hub-per-chain relay flew."""
    env = UavSwarmEnv(num_envs=1, seed=0, **PAPER3D)
    relay = RelayPolicy(env)
    hop, length = relay.first_hop, relay.link_length
    landmarks = torch.tensor([[[distance, 0.0], [40.0, 40.0]]])
    allocation = relay_allocation(landmarks, torch.zeros(1, 2, dtype=torch.bool), 6, length, hop)
    slots = slots_of(allocation, landmarks, relay.altitudes, hop)[0]
    after = 1 + max(0, math.ceil((distance - hop.reach - hop.gap) / length))
    x0 = min(hop.reach, distance)
    scale = min(1.0, (distance - x0) / (hop.gap + (after - 1) * length))
    chain = [x0 + scale * (hop.gap + q * length) for q in reversed(range(after))]
    expected = [x0] + chain + [0.0] * (5 - after)
    assert slots[:, 0].tolist() == pytest.approx(expected, abs=1e-4)
    assert slots[1, :2].tolist() == pytest.approx([distance, 0.0], abs=1e-4)


def test_the_air_relays_chains_keep_their_uavs_when_the_other_chain_changes_length():
    """A held-out layout of paper3d (landmarks 5.1 and 6.2 units out, on opposite sides):
    the hub moving by 0.08 units changes the length of the chain toward the farther
    landmark; the nearer landmark's chain keeps the same UAVs in the same roles (it had
    flickered between two UAVs and was never visited), and so does the farther one's when
    the nearer is visited."""
    env = UavSwarmEnv(num_envs=1, seed=0, **PAPER3D)
    relay = RelayPolicy(env)
    landmarks = torch.tensor([[[4.7641, -3.9968], [-4.6192, 2.2578]]])
    td = env.reset_with_landmarks(landmarks)
    altitude = relay.first_hop.altitude

    def chains(hub_xy, visited=(False, False)):
        state = td.clone()
        state["agents", "position"][0, 0] = torch.tensor([*hub_xy, altitude])
        state["landmark_visited"] = torch.tensor([visited])
        allocation = relay.allocation(state)
        members = [set((allocation.weight[0, :, j] > 0).nonzero()[:, 0].tolist()) for j in (0, 1)]
        return members, allocation.last[0].nonzero()[:, 0].tolist()

    toward = landmarks[0, 0] / landmarks[0, 0].norm()  # the hub on the way to the farther
    gap = relay.first_hop.gap  # within it of the hub, one UAV serves the farther landmark
    near_edge = float(landmarks[0, 0].norm()) - gap
    (far_a, near_a), last_a = chains((toward * (near_edge - 0.04)).tolist())
    (far_b, near_b), last_b = chains((toward * (near_edge + 0.04)).tolist())
    assert len(far_a) != len(far_b)  # the farther chain's length changed
    assert near_a == near_b and min(near_a) == 1 and 1 in last_a and 1 in last_b
    (far_c, near_c), _ = chains((toward * (near_edge + 0.04)).tolist(), visited=(False, True))
    assert not near_c and far_c == far_b
