"""The scripted references: hovering, random actions and the relay chains."""

import pytest
import torch
from torchrl.collectors import Collector

from uav_marl.envs import RandomPolicy, RelayPolicy, StayPolicy, UavSwarmEnv

MPE = dict(accel=5.0)


def rollout(env, policy, tensordict=None):
    with torch.no_grad():
        if tensordict is None:
            return env.rollout(env.max_steps, policy)
        return env.rollout(env.max_steps, policy, tensordict=tensordict, auto_reset=False)


def team_return(data):
    return data["next", "agents", "reward"].sum((-3, -2, -1))  # over steps, UAVs: [B]


@pytest.mark.parametrize(
    "layout,home",
    [
        ([[9.0, 0.0]], True),  # 1.8 L_wave along an axis
        ([[3.0, -7.0]], True),
        # 1.8 L_wave on a diagonal: one axis per step, so 12.8 units of thrust each way, more
        # than 100 steps at 0.2 units per step out and back.
        ([[-6.4, 6.4]], False),
    ],
)
def test_relay_holds_the_network_visits_the_landmark_and_comes_home(layout, home):
    env = UavSwarmEnv(num_envs=1, n_uavs=3, n_landmarks=1, **MPE)
    data = rollout(env, RelayPolicy(env), env.reset_with_landmarks(layout))
    assert bool(data["next", "connected"].all()), "a UAV was cut off from the BS"
    assert bool(data["next", "landmark_visited"][:, -1].all())
    flying = data["next", "n_flying"][0]
    assert int(flying.max()) >= 2
    assert (int(flying[-1]) == 0) == home, "the swarm should be home once it can be"


@pytest.mark.parametrize("accel,velocity_decay", [(1.0, 0.9), (10.0, 0.5)])
def test_relay_controller_follows_the_envs_kinematics(accel, velocity_decay):
    env = UavSwarmEnv(
        num_envs=1, n_uavs=3, n_landmarks=1, accel=accel, velocity_decay=velocity_decay
    )
    data = rollout(env, RelayPolicy(env), env.reset_with_landmarks([[9.0, 0.0]]))
    assert bool(data["next", "connected"].all())
    assert bool(data["next", "landmark_visited"][:, -1].all())
    speed = data["next", "agents", "velocity"].norm(dim=-1)
    assert float(speed[0, -1].max()) < 0.5 * float(speed.max())  # it settles, no oscillation


def test_relay_serves_two_landmarks_with_two_chains_and_stays_connected():
    env = UavSwarmEnv(num_envs=2, n_uavs=6, n_landmarks=2, **MPE)
    layout = torch.tensor([[[8.0, 3.0], [-4.0, -9.0]], [[12.0, 0.0], [0.0, 2.0]]])
    data = rollout(env, RelayPolicy(env), env.reset_with_landmarks(layout))
    assert bool(data["next", "connected"].all())
    assert bool(data["next", "landmark_visited"][:, -1].all())


def test_a_landmark_that_needs_more_uavs_than_the_swarm_has_is_not_served():
    env = UavSwarmEnv(num_envs=1, n_uavs=2, n_landmarks=1, **MPE)
    reset = env.reset_with_landmarks([[12.0, 0.0]])  # 2.4 L_wave: a chain of 3
    assert torch.equal(RelayPolicy(env).targets(reset), torch.zeros(1, 2, 2))
    data = rollout(env, RelayPolicy(env), reset)
    assert int(data["next", "n_flying"].max()) == 0  # nobody flies out for nothing


def test_freed_uavs_serve_the_landmark_that_waited():
    # 3 UAVs: the near landmark needs 1, the far one 3; the far one waits for the near one.
    env = UavSwarmEnv(num_envs=1, n_uavs=3, n_landmarks=2, **MPE)
    data = rollout(env, RelayPolicy(env), env.reset_with_landmarks([[3.0, 0.0], [0.0, -11.0]]))
    visited = data["next", "landmark_visited"][0]  # [T, 2]
    first = visited.long().argmax(0)
    assert bool(visited[-1].all()) and first[0] < first[1]


def test_relay_targets_keep_a_chain_when_the_landmark_before_it_is_visited():
    env = UavSwarmEnv(num_envs=1, n_uavs=6, n_landmarks=2, **MPE)
    td = env.reset_with_landmarks([[4.0, 0.0], [0.0, 13.0]])  # chains of 1 and 3
    policy = RelayPolicy(env)
    before = policy.targets(td)
    td["landmark_visited"] = torch.tensor([[True, False]])
    after = policy.targets(td)
    far = before[..., 1] > 0  # the UAVs of the far chain
    assert int((before[0, :, 1] > 0).sum()) == 3
    assert torch.equal(after[far], before[far])
    assert bool((after[~far] == 0).all()), "the freed UAV should fly home"


def test_relay_is_batched_over_any_leading_dims():
    env = UavSwarmEnv(num_envs=8, n_uavs=4, n_landmarks=2, seed=3, **MPE)
    data = rollout(env, RandomPolicy(env, seed=1))[:, ::7]  # varied states [8, T', ...]
    policy = RelayPolicy(env)
    state = data.select(*policy.in_keys)
    batched = policy(state.clone())["agents", "action"]
    rows = torch.stack([policy(s.clone())["agents", "action"] for s in state.unbind(0)])
    assert batched.shape == (8, data.shape[1], 4) and torch.equal(batched, rows)


def test_relay_on_the_paper_swarm_with_the_mpe_actuation():
    env = UavSwarmEnv(num_envs=128, seed=7, **MPE)
    data = rollout(env, RelayPolicy(env))
    stay = rollout(env, StayPolicy(env), env.reset_with_landmarks(data[:, 0]["landmark_position"]))
    assert data["next", "coverage"][:, -1].mean() >= 0.8
    assert data["next", "connected"].float().mean() >= 0.95
    assert team_return(data).mean() > team_return(stay).mean()


def test_stay_return_is_the_closed_form_of_hovering():
    env = UavSwarmEnv(num_envs=64, n_uavs=4, n_landmarks=3, limit=4.0, seed=0, **MPE)
    reset = env.reset()
    data = rollout(env, StayPolicy(env), reset)
    landmarks, visited = reset["landmark_position"], reset["landmark_visited"]
    assert bool(visited.any()) and not bool(visited.all())  # some landmarks start visited
    per_step = -(landmarks.norm(dim=-1) * ~visited).sum(-1)  # R_l with every UAV at the BS
    expected = env.max_steps * env.n_uavs * env.reward_weights["landmark"] * per_step
    assert torch.allclose(team_return(data), expected, rtol=1e-5)
    assert int(data["next", "n_flying"].max()) == 0


def test_random_policy_is_reproducible_and_uniform():
    env = UavSwarmEnv(num_envs=256, n_uavs=3, n_landmarks=1, seed=0)
    a = rollout(env, RandomPolicy(env, seed=5))["agents", "action"]
    b = rollout(env, RandomPolicy(env, seed=5))["agents", "action"]
    assert torch.equal(a, b)
    freq = torch.bincount(a.flatten(), minlength=5).float() / a.numel()
    assert torch.allclose(freq, torch.full((5,), 0.2), atol=0.01)


def test_scripted_policies_write_one_hot_actions_for_a_one_hot_env():
    env = UavSwarmEnv(num_envs=4, n_uavs=3, n_landmarks=1, one_hot_actions=True, **MPE)
    for policy in (StayPolicy(env), RandomPolicy(env), RelayPolicy(env)):
        data = rollout(env, policy)
        assert data["agents", "action"].shape == (4, env.max_steps, 3, 5)


def test_relay_drives_a_collector():
    env = UavSwarmEnv(num_envs=4, n_uavs=3, n_landmarks=1, limit=6.0, max_steps=50, **MPE)
    collector = Collector(
        env,
        RelayPolicy(env),
        frames_per_batch=400,
        total_frames=800,
        auto_register_policy_transforms=False,
    )
    batches = list(collector)
    collector.shutdown()
    assert len(batches) == 2 and batches[0].batch_size == (4, 100)
    assert batches[1]["next", "coverage"].max() > 0


def test_relay_rejects_a_spacing_that_would_break_links():
    env = UavSwarmEnv(num_envs=1)
    with pytest.raises(ValueError, match="spacing"):
        RelayPolicy(env, spacing=1.0)


def test_reset_with_landmarks_rejects_a_wrong_shape():
    env = UavSwarmEnv(num_envs=2, n_landmarks=2)
    with pytest.raises(ValueError, match="landmark_position"):
        env.reset_with_landmarks([[1.0, 2.0, 3.0]])


def test_the_lone_scout_visits_every_landmark_with_one_uav_nearest_first():
    """ScoutPolicy: UAV 0 alone visits the landmarks, the nearer to the BS first, and comes
    home; the others never leave the BS; beyond L_wave nothing links it back (cut off)."""
    from uav_marl.envs import ScoutPolicy

    env = UavSwarmEnv(num_envs=1, n_uavs=3, n_landmarks=2, max_steps=100, **MPE)
    data = rollout(env, ScoutPolicy(env), env.reset_with_landmarks([[[0.0, 6.0], [2.0, 0.0]]]))
    visited = data["next", "landmark_visited"][0]  # [T, m]
    first = visited.float().argmax(0)
    assert bool(visited[-1].all()) and int(first[1]) < int(first[0])  # (2, 0) first
    pos = data["next", "agents", "position"][0]  # [T, n, 2]
    assert float(pos[:, 1:].abs().max()) == 0.0  # the others hover at the BS
    assert float(pos[-1, 0].norm()) <= env.bs_radius  # home once both are visited
    assert not bool(data["next", "connected"].all())  # 6 units out alone: cut off
