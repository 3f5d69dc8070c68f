import math

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

from uav_marl.envs import ACTION_DIRECTIONS, REWARD_TERMS, UavSwarmEnv, reward_terms


@pytest.mark.parametrize("n,m,b", [(1, 1, 1), (2, 1, 3), (6, 2, 4), (3, 5, 2), (12, 2, 1)])
def test_check_env_specs(n, m, b):
    check_env_specs(UavSwarmEnv(num_envs=b, n_uavs=n, n_landmarks=m, seed=0))


def test_one_hot_actions_pass_specs_and_match_indices():
    hot = UavSwarmEnv(num_envs=4, one_hot_actions=True, seed=3)
    idx = UavSwarmEnv(num_envs=4, seed=3)
    check_env_specs(hot)
    hot.reset(), idx.reset()
    actions = torch.randint(0, 5, (4, 6))
    for _ in range(3):
        a = hot.step(
            TensorDict({("agents", "action"): torch.nn.functional.one_hot(actions, 5)}, [4])
        )
        b = idx.step(TensorDict({("agents", "action"): actions}, [4]))
        assert torch.equal(a["next", "agents", "position"], b["next", "agents", "position"])


def test_multi_agent_api_like_torchrl_wrappers():
    env = UavSwarmEnv(num_envs=2, n_uavs=4)
    assert env.n_agents == 4
    assert env.group_map == {"agents": ["uav_0", "uav_1", "uav_2", "uav_3"]}
    assert env.action_key == ("agents", "action")
    assert env.reward_key == ("agents", "reward")
    assert env.done_keys == ["done", "terminated", "truncated"]


def test_paper_weights_are_derived():
    env = UavSwarmEnv(n_uavs=6, limit=13.0, l_wave=5.0)
    assert env.reward_weights == {
        "landmark": 1.0,
        "separation": 1.0,
        "connectivity": 13.0 * 7 / 2,
        "base": 5.0,
    }
    env = UavSwarmEnv(w_connectivity=20.0, w_base=1.5)
    assert env.reward_weights["connectivity"] == 20.0 and env.reward_weights["base"] == 1.5


def test_reset_state():
    env = UavSwarmEnv(num_envs=64, limit=13.0, seed=1)
    td = env.reset()
    assert torch.equal(td["agents", "position"], torch.zeros(64, 6, 2))
    assert torch.equal(td["agents", "velocity"], torch.zeros(64, 6, 2))
    lm = td["landmark_position"]
    assert lm.abs().max() <= 13.0 and lm.abs().max() > 6.0  # spread over the square
    assert td["connected"].all() and (td["n_flying"] == 0).all()


@pytest.mark.parametrize("action", range(5))
@pytest.mark.parametrize("accel,decay", [(0.5, 0.75), (5.0, 0.75), (1.0, 1.0)])
def test_kinematics_closed_form(action, accel, decay):
    """Constant thrust: v_k = c (1 - g^k) / (1 - g), p_k = dt * sum_{j<=k} v_j, c = a dt dir."""
    dt, steps = 0.1, 100
    env = UavSwarmEnv(
        num_envs=3, n_uavs=2, accel=accel, velocity_decay=decay, dt=dt, max_steps=steps, seed=0
    )
    env.reset()
    actions = torch.full((3, 2), action)
    direction = torch.tensor(ACTION_DIRECTIONS[action], dtype=torch.float64)
    c = accel * dt * direction
    for k in range(1, steps + 1):
        out = env.step(TensorDict({("agents", "action"): actions}, [3]))["next"]
        if decay == 1.0:
            v, p = c * k, dt * c * k * (k + 1) / 2
        else:
            g = decay
            v = c * (1 - g**k) / (1 - g)
            p = dt * c / (1 - g) * (k - g * (1 - g**k) / (1 - g))
        assert torch.allclose(
            out["agents", "velocity"].double(), v.expand(3, 2, 2), atol=1e-5, rtol=1e-4
        )
        assert torch.allclose(
            out["agents", "position"].double(), p.expand(3, 2, 2), atol=1e-4, rtol=1e-4
        )
    if action and decay < 1:
        # Terminal speed a dt / (1 - gamma): 0.2 for the paper, 2.0 for the MPE actuation.
        speed = out["agents", "velocity"].norm(dim=-1)
        assert torch.allclose(speed, torch.full_like(speed, accel * dt / (1 - decay)), rtol=1e-3)


def test_step_reward_is_weighted_sum_of_terms_of_new_state():
    env = UavSwarmEnv(num_envs=5, n_uavs=3, accel=5.0, w_connectivity=7.0, seed=2)
    env.reset()
    for _ in range(20):
        td = env.rand_step()
        nxt = td["next"]
        expected = reward_terms(
            nxt["agents", "position"],
            nxt["landmark_position"],
            nxt["landmark_visited"],
            l_wave=env.l_wave,
            bs_radius=env.bs_radius,
        )
        total = sum(env.reward_weights[k] * expected[k] for k in REWARD_TERMS)
        assert torch.allclose(nxt["agents", "reward"].squeeze(-1), total, atol=1e-5)
        for k in REWARD_TERMS:
            assert torch.allclose(nxt["agents", "reward_terms", k].squeeze(-1), expected[k])
        assert torch.equal(nxt["connected"], expected["connectivity"][:, 0] == 0)
        assert torch.equal(
            nxt["n_flying"], (nxt["agents", "position"].norm(dim=-1) > env.bs_radius).sum(-1)
        )


def test_landmarks_within_reach_at_reset_are_visited_at_once():
    # limit 0.3: every landmark lies within 0.3 * sqrt(2) < visit_radius of the BS.
    td = UavSwarmEnv(num_envs=16, limit=0.3, visit_radius=0.5, seed=0).reset()
    assert td["landmark_visited"].all() and (td["coverage"] == 1).all()
    td = UavSwarmEnv(num_envs=16, limit=13.0, visit_radius=0.5, seed=0).reset()
    assert not td["landmark_visited"].all()


def test_visited_is_sticky():
    env = UavSwarmEnv(num_envs=1, n_uavs=1, n_landmarks=2, accel=5.0, visit_radius=0.5, seed=0)
    env.reset()
    env._landmarks = torch.tensor([[[1.0, 0.0], [30.0, 30.0]]])
    env._visited = env._newly_visited()
    assert env._visited.tolist() == [[False, False]]
    # Fly +x past the first landmark and beyond: it stays visited.
    for _ in range(15):
        td = env.step(TensorDict({("agents", "action"): torch.tensor([[1]])}, [1]))["next"]
    assert td["agents", "position"][0, 0, 0] > 2.0
    assert td["landmark_visited"].tolist() == [[True, False]]
    assert td["coverage"].tolist() == [0.5]
    far = (torch.tensor([30.0, 30.0]) - td["agents", "position"][0, 0]).norm()
    assert torch.allclose(td["agents", "reward_terms", "landmark"], -far.view(1, 1, 1))


def test_truncation_and_auto_reset():
    env = UavSwarmEnv(num_envs=2, max_steps=4, accel=5.0, seed=0)
    td = env.rollout(10, break_when_any_done=False)
    done = td["next", "done"].squeeze(-1)
    assert done[:, [3, 7]].all() and done.sum() == 4
    assert not td["next", "terminated"].any()
    assert torch.equal(td["next", "truncated"], td["next", "done"])
    # After the auto reset the swarm is back at the BS.
    assert torch.equal(td["agents", "position"][:, 4], torch.zeros(2, 6, 2))


def test_partial_reset_only_resets_masked_envs():
    env = UavSwarmEnv(num_envs=3, accel=5.0, seed=0)
    env.reset()
    for _ in range(5):
        td = env.rand_step()
    before = td["next"].clone()
    mask = torch.tensor([[True], [False], [True]])
    state = before.clone()
    state["_reset"] = mask  # what collectors pass: the current state plus the mask
    after = env.reset(state)
    assert torch.equal(after["agents", "position"][1], before["agents", "position"][1])
    assert torch.equal(after["landmark_position"][1], before["landmark_position"][1])
    assert torch.equal(after["agents", "position"][[0, 2]], torch.zeros(2, 6, 2))
    assert not torch.equal(after["landmark_position"][0], before["landmark_position"][0])
    # The step counter restarts only where reset: env 1 truncates 5 steps earlier.
    for k in range(95):
        out = env.rand_step()["next"]
        assert out["done"].squeeze(-1).tolist() == [False, k == 94, False]


def test_seeding():
    a, b = UavSwarmEnv(num_envs=4, seed=7), UavSwarmEnv(num_envs=4, seed=7)
    la, lb = a.reset()["landmark_position"], b.reset()["landmark_position"]
    assert torch.equal(la, lb)
    assert not torch.equal(la[0], la[1])  # envs of a batch differ
    assert not torch.equal(la, UavSwarmEnv(num_envs=4, seed=8).reset()["landmark_position"])
    # Same seed, same actions -> same episode.
    actions = torch.randint(0, 5, (30, 4, 6))
    for env in (a, b):
        for k in range(30):
            env.step(TensorDict({("agents", "action"): actions[k]}, [4]))
    assert torch.equal(a._pos, b._pos)


def test_observation_layout():
    env = UavSwarmEnv(num_envs=1, n_uavs=3, n_landmarks=2, seed=0)
    env.reset()
    env._pos = torch.tensor([[[1.0, 2.0], [4.0, 0.0], [-1.0, -1.0]]])
    env._vel = torch.tensor([[[0.1, 0.0], [0.0, 0.2], [0.3, 0.3]]])
    env._landmarks = torch.tensor([[[5.0, 5.0], [-2.0, 0.0]]])
    env._visited = torch.tensor([[False, True]])
    obs = env._observe(
        reward_terms(env._pos, env._landmarks, env._visited, l_wave=5.0, bs_radius=0.5)
    )["agents", "observation"][0]
    assert obs.shape == (3, env.obs_dim) and env.obs_dim == 4 + 6 + 8 + 3
    o1 = obs[1]  # UAV 1 at (4, 0) with velocity (0, 0.2)
    expected = [
        0.0,
        0.2,
        4.0,
        0.0,  # own velocity, position relative to the BS
        1.0,
        5.0,
        -6.0,
        0.0,  # landmarks relative to the UAV
        0.0,
        1.0,  # visited flags
        -3.0,
        2.0,
        -5.0,
        -1.0,  # other UAVs (0, 2) relative positions
        0.1,
        -0.2,
        0.3,
        0.1,  # other UAVs relative velocities
        0.0,
        1.0,
        0.0,
    ]  # one-hot id
    assert torch.allclose(o1, torch.tensor(expected), atol=1e-6)
    assert UavSwarmEnv(n_uavs=3, agent_id=False).obs_dim == 4 + 6 + 8


def test_the_time_feature_is_the_elapsed_share_of_the_episode_and_restarts_at_each_reset():
    """time_feature=True appends t / max_steps (0 at reset, 1 at the last step, 0 again in a
    reset env); the rest of the observation, the state and the reward stay as without it."""
    kw = dict(num_envs=3, n_uavs=3, n_landmarks=2, max_steps=4, seed=5)
    plain, timed = UavSwarmEnv(**kw), UavSwarmEnv(time_feature=True, **kw)
    assert timed.obs_dim == plain.obs_dim + 1
    check_env_specs(UavSwarmEnv(time_feature=True, **kw))
    actions = torch.randint(0, 5, (6, 3, 3), generator=torch.Generator().manual_seed(1))
    td_p, td_t = plain.reset(), timed.reset()
    assert torch.equal(td_t["agents", "observation"][..., -1], torch.zeros(3, 3))
    for t in range(6):
        td_p["agents", "action"] = td_t["agents", "action"] = actions[t]
        out_p, out_t = plain.step_and_maybe_reset(td_p), timed.step_and_maybe_reset(td_t)
        next_p, next_t = out_p[0]["next"], out_t[0]["next"]
        assert torch.equal(
            next_t["agents", "observation"][..., :-1], next_p["agents", "observation"]
        )
        assert torch.equal(next_t["agents", "reward"], next_p["agents", "reward"])
        elapsed = next_t["agents", "observation"][..., -1]
        assert torch.allclose(elapsed, torch.full((3, 3), (t % 4 + 1) / 4))
        td_p, td_t = out_p[1], out_t[1]  # after step 4 every env was reset: back to 0
        wanted = 0.0 if t % 4 == 3 else (t % 4 + 1) / 4
        assert torch.allclose(td_t["agents", "observation"][..., -1], torch.full((3, 3), wanted))


def test_the_relay_slot_feature_is_where_the_relay_sends_each_uav_relative_to_it():
    """relay_slot_feature=True appends the relay's slot of each UAV minus its position (scaled
    as a position feature), so the relay's own thrust is a function of it and the velocity;
    the rest of the observation, the state and the reward stay as without it. A visit moves
    the slots (the chain of a visited landmark flies home)."""
    from uav_marl.envs import RelayPolicy

    kw = dict(num_envs=16, n_uavs=6, n_landmarks=2, accel=5.0, seed=3)
    kw["normalize_observations"] = True
    plain, slotted = UavSwarmEnv(**kw), UavSwarmEnv(relay_slot_feature=True, **kw)
    assert slotted.obs_dim == plain.obs_dim + 2
    check_env_specs(UavSwarmEnv(relay_slot_feature=True, **kw))
    relay = RelayPolicy(slotted)
    td_p, td_s = plain.reset(), slotted.reset()
    scale = slotted.observation_scale()[0]
    moved = torch.zeros(16, dtype=torch.bool)
    for _ in range(60):
        slot = td_s["agents", "observation"][..., -2:] * scale
        want = relay.targets(td_s) - td_s["agents", "position"]
        assert torch.allclose(slot, want, atol=1e-5)
        assert torch.equal(td_s["agents", "observation"][..., :-2], td_p["agents", "observation"])
        before = relay.targets(td_s)
        td_s = relay(td_s)
        td_p["agents", "action"] = td_s["agents", "action"]
        out_p, td_p = plain.step_and_maybe_reset(td_p)
        out_s, td_s = slotted.step_and_maybe_reset(td_s)
        assert torch.equal(out_s["next", "agents", "reward"], out_p["next", "agents", "reward"])
        moved |= (relay.targets(td_s) - before).abs().amax((-2, -1)) > 0
    assert bool(moved.any())  # some visit re-allocated the chains in 60 steps


def test_the_relay_slot_feature_is_refused_where_no_chain_keeps_its_links():
    with pytest.raises(ValueError, match="relay_slot_feature"):
        UavSwarmEnv(
            n_uavs=6, relay_slot_feature=True,
            link={"name": "sinr", "activity": 1.0, "carrier_sense": 0.0},
        )  # fmt: skip


def test_staggered_envs_start_out_of_phase_and_then_run_whole_episodes():
    """stagger_starts: env i's first episode begins at step i * max_steps // num_envs (the
    time feature says so), truncates at max_steps, and every episode after it is whole; a
    rollout of half an episode then holds every phase of it."""
    env = UavSwarmEnv(num_envs=4, n_uavs=3, n_landmarks=2, max_steps=8, time_feature=True, seed=2)
    env.stagger_starts()
    td = env.reset()
    assert torch.equal(env.carried_state()["step_count"], torch.tensor([0, 2, 4, 6]))
    assert torch.allclose(td["agents", "observation"][:, 0, -1], torch.tensor([0, 2, 4, 6]) / 8)
    assert torch.equal(td["agents", "position"], torch.zeros(4, 3, 2))  # at the BS, as at t 0
    ends, gen = [], torch.Generator().manual_seed(0)
    for _ in range(24):
        td["agents", "action"] = torch.randint(0, 5, (4, 3), generator=gen)
        out, td = env.step_and_maybe_reset(td)
        ends.append(out["next", "truncated"].reshape(4))
    ends = torch.stack(ends)  # [t, env]
    first_end = [int(ends[:, i].nonzero()[0]) + 1 for i in range(4)]
    assert first_end == [8, 6, 4, 2]  # the first episode short by the env's start step
    for i in range(4):  # then every 8 steps: whole episodes from step 0
        gaps = torch.diff(ends[:, i].nonzero().flatten())
        assert torch.equal(gaps, torch.full_like(gaps, 8))
    # Still out of phase after 3 episodes (synchronised envs: all at one step).
    assert env.carried_state()["step_count"].unique().numel() == 4


@pytest.mark.parametrize("decay", [0.75, 1.0])
def test_normalized_observations_divide_positions_by_limit_and_velocities_by_top_speed(decay):
    kw = dict(num_envs=4, n_uavs=3, n_landmarks=2, accel=5.0, velocity_decay=decay, seed=3)
    raw, scaled = UavSwarmEnv(**kw), UavSwarmEnv(normalize_observations=True, **kw)
    top_speed = 5.0 * 0.1 / (1 - decay) if decay < 1 else 5.0 * 0.1 * 100
    assert scaled.observation_scale() == pytest.approx((13.0, top_speed))
    td_raw, td_scaled = raw.reset(), scaled.reset()
    actions = torch.randint(0, 5, (6, 4, 3), generator=torch.Generator().manual_seed(0))
    n, m = 3, 2
    for t in range(6):
        td_raw["agents", "action"] = actions[t]
        td_scaled["agents", "action"] = actions[t]
        td_raw, td_scaled = raw.step(td_raw), scaled.step(td_scaled)
        # Same world: state and reward do not depend on the observation's units.
        assert torch.equal(
            td_raw["next", "agents", "position"], td_scaled["next", "agents", "position"]
        )
        assert torch.equal(
            td_raw["next", "agents", "reward"], td_scaled["next", "agents", "reward"]
        )
        o_raw, o_scaled = (
            td_raw["next", "agents", "observation"],
            td_scaled["next", "agents", "observation"],
        )
        vel = torch.cat(
            [o_raw[..., 0:2], o_raw[..., 4 + 3 * m + 2 * (n - 1) : 4 + 3 * m + 4 * (n - 1)]], -1
        )
        vel_s = torch.cat(
            [o_scaled[..., 0:2], o_scaled[..., 4 + 3 * m + 2 * (n - 1) : 4 + 3 * m + 4 * (n - 1)]],
            -1,
        )
        pos = torch.cat(
            [o_raw[..., 2 : 4 + 2 * m], o_raw[..., 4 + 3 * m : 4 + 3 * m + 2 * (n - 1)]], -1
        )
        pos_s = torch.cat(
            [o_scaled[..., 2 : 4 + 2 * m], o_scaled[..., 4 + 3 * m : 4 + 3 * m + 2 * (n - 1)]], -1
        )
        assert torch.allclose(vel_s, vel / top_speed, atol=1e-6)
        assert torch.allclose(pos_s, pos / 13.0, atol=1e-6)
        flags_and_ids = list(range(4 + 2 * m, 4 + 3 * m)) + list(
            range(4 + 3 * m + 4 * (n - 1), raw.obs_dim)
        )
        assert torch.equal(o_raw[..., flags_and_ids], o_scaled[..., flags_and_ids])
        td_raw, td_scaled = td_raw["next"], td_scaled["next"]
    check_env_specs(scaled)


def test_large_batch_step():
    env = UavSwarmEnv(num_envs=4096, n_uavs=12, seed=0)
    td = env.rollout(3)
    assert td["next", "agents", "reward"].shape == (4096, 3, 12, 1)
    assert torch.isfinite(td["next", "agents", "reward"]).all()


@pytest.mark.parametrize(
    "kwargs,name",
    [
        ({"n_uavs": 0}, "n_uavs"),
        ({"n_landmarks": 0}, "n_landmarks"),
        ({"num_envs": 0}, "num_envs"),
        ({"n_uavs": 2.5}, "n_uavs"),
        ({"l_wave": 0.0}, "l_wave"),
        ({"l_wave": -1.0}, "l_wave"),
        ({"limit": 0}, "limit"),
        ({"accel": -0.5}, "accel"),
        ({"dt": 0.0}, "dt"),
        ({"max_steps": 0}, "max_steps"),
        ({"velocity_decay": 0.0}, "velocity_decay"),
        ({"velocity_decay": 1.5}, "velocity_decay"),
        ({"bs_radius": -0.1}, "bs_radius"),
        ({"visit_radius": -1}, "visit_radius"),
        ({"l_wave": math.inf}, "l_wave"),
        ({"accel": math.nan}, "accel"),
        ({"w_connectivity": math.nan}, "w_connectivity"),
        ({"w_landmark": "x"}, "w_landmark"),
    ],
)
def test_bad_constructor_values_name_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name):
        UavSwarmEnv(**kwargs)


def test_bad_actions_fail_clearly():
    env = UavSwarmEnv(num_envs=2, n_uavs=3)
    env.reset()
    with pytest.raises(ValueError, match=r"in 0\.\.4.*\[5, 7\]"):
        env.step(TensorDict({("agents", "action"): torch.tensor([[0, 5, 1], [7, 0, 0]])}, [2]))
    with pytest.raises(ValueError, match=r"in 0\.\.4.*\[-1\]"):
        env.step(TensorDict({("agents", "action"): torch.tensor([[0, -1, 1], [0, 0, 0]])}, [2]))
    with pytest.raises(ValueError, match="shape"):
        env.step(TensorDict({("agents", "action"): torch.zeros(2, 4, dtype=torch.long)}, [2]))
    with pytest.raises(ValueError, match="integer"):
        env.step(TensorDict({("agents", "action"): torch.zeros(2, 3)}, [2]))
    hot = UavSwarmEnv(num_envs=1, n_uavs=2, one_hot_actions=True)
    hot.reset()
    with pytest.raises(ValueError, match="one-hot"):
        hot.step(
            TensorDict(
                {("agents", "action"): torch.tensor([[[1, 1, 0, 0, 0], [1, 0, 0, 0, 0]]])}, [1]
            )
        )


@pytest.mark.parametrize("n_uavs", [1, 3, 6])
def test_shared_reward_keeps_the_team_return_of_any_action_sequence(n_uavs):
    kwargs = dict(num_envs=16, n_uavs=n_uavs, n_landmarks=2, accel=5.0, max_steps=30, seed=4)
    own, shared = UavSwarmEnv(**kwargs), UavSwarmEnv(shared_reward=True, **kwargs)
    actions = torch.randint(0, 5, (30, 16, n_uavs), generator=torch.Generator().manual_seed(0))
    td_own, td_shared = own.reset(), shared.reset()
    for action in actions:
        td_own["agents", "action"], td_shared["agents", "action"] = action, action.clone()
        step_own, step_shared = own.step(td_own)["next"], shared.step(td_shared)["next"]
        r_own, r_shared = step_own["agents", "reward"], step_shared["agents", "reward"]
        assert torch.allclose(r_own.sum(-2), r_shared.sum(-2), rtol=1e-5, atol=1e-4)
        assert torch.equal(r_shared, r_shared[:, :1].expand_as(r_shared))  # one value per team
        td_own, td_shared = step_own, step_shared  # the env carries its state itself


@pytest.mark.parametrize(
    "kwargs",
    [
        {"shared_reward": True},
        {"shared_reward": False, "link": "sinr"},
        {"capacity_rate": 2e6, "w_capacity": 1.0, "link": "sinr"},
    ],
)
def test_open_loop_returns_are_the_stepped_team_returns_bit_for_bit(kwargs):
    """``open_loop_returns`` (the planner's observation-free rollout) gives exactly the team
    return of stepping the same actions, advances the state as stepping does, and refuses a
    wrong shape or more steps than the episode has left."""
    fast = UavSwarmEnv(num_envs=16, n_uavs=4, n_landmarks=2, max_steps=12, seed=3, **kwargs)
    slow = UavSwarmEnv(num_envs=16, n_uavs=4, n_landmarks=2, max_steps=12, seed=3, **kwargs)
    actions = torch.randint(0, 5, (16, 12, 4), generator=torch.Generator().manual_seed(0))
    fast.reset()
    td = slow.reset()
    got = fast.open_loop_returns(actions[:, :7])
    total = torch.zeros(16)
    for t in range(7):
        td.set(("agents", "action"), actions[:, t])
        td = slow.step(td)
        total += td["next", "agents", "reward"].sum((-2, -1))
        td = td["next"]
    assert torch.equal(got, total)
    assert total.std() > 0  # the actions matter: not a constant
    for name in ("_pos", "_vel", "_visited", "_step_count"):
        assert torch.equal(getattr(fast, name), getattr(slow, name)), name
    with pytest.raises(ValueError, match="5 left"):
        fast.open_loop_returns(actions[:, :6])
    with pytest.raises(ValueError, match=r"actions must have shape \[num_envs=16, T, n_uavs=4\]"):
        fast.open_loop_returns(actions[:8])
