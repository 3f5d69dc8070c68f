"""The slot head in the air (issue 51 item 3): the air relay's tree (one high hub shared by
every chain, the chains low from it) as two choices per UAV, its place and the hub's, from
which the slot is rebuilt exactly off the paper's observation; fresh 3-D layouts labelled by
the air relay; a head that learns the tree from them."""

import pytest
import torch

from uav_marl.envs import RelayPolicy, UavSwarmEnv
from uav_marl.envs.heuristics import (
    air_place_count,
    air_slot_geometry,
    hub_candidate_count,
    relay_allocation,
)
from uav_marl.modules import AirSlotHead, find_slot_head
from uav_marl.objectives import TEACHER_SLOT_CLASS_KEY, TEACHER_SLOT_KEY
from uav_marl.training.teaching.dagger import TeacherLabels
from uav_marl.training.teaching.fresh_states import fresh_states

OBSERVATION = ("agents", "observation")


def air_swarm(n=6, m=2, num_envs=32, seed=0, normalize=True):
    """The paper's swarm in the air (paper3d's actuation, a2g urban)."""
    return UavSwarmEnv(num_envs=num_envs, n_uavs=n, n_landmarks=m, accel=5.0, dims=3,
                       link="a2g", z_min=0.0, z_max=3.0, seed=seed,
                       normalize_observations=normalize)  # fmt: skip


def head_of(env, **kwargs) -> AirSlotHead:
    scale = env.observation_scale()[0] if env.normalize_observations else 1.0
    return AirSlotHead(env.obs_dim, env.n_uavs, env.n_landmarks, air_slot_geometry(env),
                       scale, **kwargs)  # fmt: skip


@pytest.mark.parametrize("normalize", [True, False])
def test_the_air_relays_slots_are_rebuilt_exactly_from_its_two_choices(normalize):
    """On the air relay's own trajectories, its place and its hub's (the teacher's one label
    per UAV) rebuild its 3-D slot off the paper's observation to float precision."""
    env = air_swarm(normalize=normalize)
    with torch.no_grad():
        data = env.rollout(100, RelayPolicy(env))
    data = TeacherLabels("relay", env, slots=True)(data)
    head = head_of(env, num_cells=16, depth=1)
    place, hub = head.split(data[TEACHER_SLOT_CLASS_KEY])
    rebuilt = head.rebuild(data[OBSERVATION], place, hub)
    scale = env.observation_scale()[0] if normalize else 1.0
    target = data[TEACHER_SLOT_KEY]
    assert target.shape[-1] == 3 and (rebuilt - target).abs().max() * scale < 1e-4
    # The label is the relay's own target (where its controller flies each UAV).
    relay = RelayPolicy(env)
    slots = relay.targets(data) - data["agents", "position"]
    torch.testing.assert_close(target * scale, slots, atol=1e-5, rtol=0)
    # Every kind of place occurs: home, the hub (UAV 0 only), members of both landmarks' chains.
    assert 0 in place and 1 in place and set(place[..., 1:].unique().tolist()).isdisjoint({1})
    members = place[place >= 2] - 2
    q = env.n_uavs * (env.n_uavs - 1) // 2
    assert set((members // q).unique().tolist()) == {0, 1}
    assert int(place.max()) < air_place_count(6, 2) and int(hub.max()) < hub_candidate_count(2)
    # ...and the hub mostly stays where UAV 0 is (candidate 0) once it is up.
    assert float((hub == 0).float().mean()) > 0.5


def test_the_heads_classes_and_geometry_are_the_env_sides():
    """The head knows no env: its counts and its geometry's order are the relay's own."""
    from uav_marl.envs.heuristics import HUB_DIRECTIONS, AirSlotGeometry
    from uav_marl.modules.air_slot_head import GEOMETRY_FIELDS

    assert AirSlotGeometry._fields == GEOMETRY_FIELDS
    for n, m in ((3, 1), (6, 2), (8, 4)):
        env = air_swarm(n=n, m=m, num_envs=1)
        head = head_of(env, num_cells=8, depth=1, n_directions=HUB_DIRECTIONS)
        assert head.n_places == air_place_count(n, m)
        assert head.n_hubs == hub_candidate_count(m)


def test_every_uav_reads_the_same_hub_candidates_off_its_own_observation():
    """The candidates need UAV 0's place: its own position for UAV 0, its own plus UAV 0's
    relative position for the others; every UAV gets the same numbers."""
    env = air_swarm(num_envs=8)
    with torch.no_grad():
        data = env.rollout(30, RelayPolicy(env))
    head = head_of(env, num_cells=16, depth=1)
    candidates = head.hub_candidates(data[OBSERVATION])  # [B, T, n, H, 2]
    assert candidates.shape[-2:] == (hub_candidate_count(2), 2)
    torch.testing.assert_close(candidates, candidates[..., :1, :, :].expand_as(candidates))
    # Candidate 0 is UAV 0 pulled within the hub's reach of the BS.
    scale = env.observation_scale()[0]
    uav0 = data["agents", "position"][..., 0, :2]
    reach = air_slot_geometry(env).reach
    pulled = uav0 * (reach / uav0.norm(dim=-1, keepdim=True).clamp(min=reach))
    torch.testing.assert_close(candidates[..., 0, 0, :] * scale, pulled, atol=1e-5, rtol=0)


def test_the_head_appends_a_3d_slot_is_found_and_passes_no_gradient_through_it():
    env = air_swarm(num_envs=4)
    head = head_of(env, num_cells=16, depth=1)
    with torch.no_grad():
        obs = env.rollout(3, RelayPolicy(env))[OBSERVATION]
    obs = obs.clone().requires_grad_(True)
    out = head(obs)
    assert out.shape[-1] == env.obs_dim + 3 == head.out_dim
    torch.testing.assert_close(out[..., : env.obs_dim], obs.detach())
    torch.testing.assert_close(out[..., -3:], head.slot(obs.detach()))
    out[..., -3:].sum().backward()  # the slot carries no gradient to the head or the input
    assert float(obs.grad.abs().sum()) == 0.0
    assert all(p.grad is None for p in head.parameters())
    assert find_slot_head(torch.nn.Sequential(head)) is head


def test_fresh_air_states_are_observed_as_the_env_observes_and_labelled_by_the_air_relay():
    env = air_swarm(num_envs=4)
    label = TeacherLabels("relay", env, slots=True)
    data = fresh_states(label, 2000, generator=torch.Generator().manual_seed(0))
    pos, vel = data["agents", "position"], data["agents", "velocity"]
    landmarks, visited = data["landmark_position"], data["landmark_visited"]
    assert pos.shape == (2000, 6, 3) and vel.shape == (2000, 6, 3)
    assert pos[..., :2].abs().max() <= env.limit
    assert float(pos[..., 2].min()) >= env.z_min and float(pos[..., 2].max()) <= env.z_max
    own = env.observation_of(pos, vel, landmarks, visited, None)
    torch.testing.assert_close(data[OBSERVATION], own)
    # The labels are the air relay's allocation of the state as it ends up.
    relay = label.teacher
    allocation = relay_allocation(landmarks, visited, 6, relay.link_length, relay.first_hop, pos)
    place, hub = head_of(env).split(data[TEACHER_SLOT_CLASS_KEY])
    assert torch.equal(place, allocation.place)
    assert torch.equal(hub, allocation.hub.unsqueeze(-1).expand_as(hub))
    # The hub is up at its altitude in some states and on its way in others.
    up = pos[:, 0, 2] >= 0.9 * relay.first_hop.altitude
    assert 0.1 < float(up.float().mean()) < 0.9
    a = fresh_states(label, 50, generator=torch.Generator().manual_seed(3))
    b = fresh_states(label, 50, generator=torch.Generator().manual_seed(3))
    assert torch.equal(a[OBSERVATION], b[OBSERVATION])


def test_fresh_air_layouts_teach_the_head_the_tree_of_layouts_it_never_saw():
    """A small head fitted on fresh 3-D layouts gets most of the air relay's own held-out
    states right (places and slots), far above what it got before fitting."""
    torch.manual_seed(0)
    env = air_swarm(num_envs=16, seed=11)
    label = TeacherLabels("relay", env, slots=True)
    with torch.no_grad():
        held = label(env.rollout(100, label.teacher)).reshape(-1)
    head = head_of(env, num_cells=128, depth=2)

    def accuracy() -> float:
        with torch.no_grad():
            _, hit, _ = head.loss(held[OBSERVATION], held[TEACHER_SLOT_CLASS_KEY],
                                  held[TEACHER_SLOT_KEY])  # fmt: skip
        return float(hit.float().mean())

    before = accuracy()
    optimizer = torch.optim.Adam(head.parameters(), lr=3e-3)
    g = torch.Generator().manual_seed(1)
    for _ in range(400):
        batch = fresh_states(label, 256, generator=g)
        loss, _, _ = head.loss(batch[OBSERVATION], batch[TEACHER_SLOT_CLASS_KEY],
                               batch[TEACHER_SLOT_KEY])  # fmt: skip
        optimizer.zero_grad()
        loss.mean().backward()
        optimizer.step()
    after = accuracy()
    assert before < 0.3 and after > 0.65, (before, after)


def test_a_slot_head_in_the_air_needs_the_air_relays_tree():
    env = UavSwarmEnv(num_envs=2, n_uavs=3, n_landmarks=2, dims=3, seed=0)  # the unit disc
    with pytest.raises(ValueError, match="env.link=a2g"):
        air_slot_geometry(env)
    with pytest.raises(ValueError, match="one-hot id"):
        AirSlotHead(20, 6, 2, air_slot_geometry(air_swarm(num_envs=1)))


def test_the_heads_geometry_is_the_teaching_relays_at_its_spacing():
    """A relay at another chain spacing (``warm_start.teacher_kwargs.spacing``) labels other
    slots; the head built for it (``make_loss(relay_spacing=)``) rebuilds them exactly, the
    default one does not."""
    from tests.helpers import compose_config
    from uav_marl.builders import make_loss
    from uav_marl.modules import find_slot_head

    env = air_swarm(num_envs=16)
    label = TeacherLabels("relay", env, slots=True, spacing=0.8)
    with torch.no_grad():
        data = label(env.rollout(60, label.teacher))
    cfg = compose_config("experiment=paper3d_taught", "model=mat_swarm")
    errors = {}
    for spacing in (0.8, 0.9):
        loss = make_loss(cfg.algo, cfg.model, obs_dim=env.obs_dim, n_agents=6, device="cpu",
                         n_actions=7, n_landmarks=2, dims=3, swarm=env,
                         relay_spacing=spacing)  # fmt: skip
        head = find_slot_head(loss.actor_network)
        place, hub = head.split(data[TEACHER_SLOT_CLASS_KEY])
        rebuilt = head.rebuild(data[OBSERVATION], place, hub)
        errors[spacing] = float((rebuilt - data[TEACHER_SLOT_KEY]).abs().max())
    assert errors[0.8] < 1e-5 < 1e-2 < errors[0.9]
