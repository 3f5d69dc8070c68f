"""The gymnasium and PettingZoo views of the swarm: their own API checkers, TorchRL's
PettingZoo wrapper, the vector env's autoreset against gymnasium's SyncVectorEnv, and the same
rewards in every view."""

import subprocess
import sys

import gymnasium
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

import uav_marl.envs
from uav_marl.envs import ENV_ID, UavSwarmEnv, UavSwarmGymEnv, UavSwarmVectorEnv

pettingzoo_test = pytest.importorskip("pettingzoo.test")
from uav_marl.envs.pettingzoo import parallel_env  # noqa: E402

KW = dict(n_uavs=3, n_landmarks=2, accel=5.0, max_steps=12)
pytestmark = pytest.mark.filterwarnings("ignore:.*(infinity|ignoring unknown reset|tested using)")


def test_pettingzoo_api_and_seed_tests_pass():
    pettingzoo_test.parallel_api_test(parallel_env(**KW), num_cycles=40)
    pettingzoo_test.parallel_seed_test(lambda: parallel_env(**KW))


def test_pettingzoo_view_agents_spaces_truncation_and_infos():
    env = parallel_env(**KW)
    assert env.possible_agents == ["uav_0", "uav_1", "uav_2"]
    assert env.observation_space("uav_1") is env.observation_space("uav_1")
    assert env.action_space("uav_2") is env.action_space("uav_2")
    assert env.action_space("uav_0").n == 5
    assert env.observation_space("uav_0").shape == (env.swarm.obs_dim,)
    obs, infos = env.reset(seed=3)
    assert set(obs) == set(env.agents) == set(env.possible_agents)
    for t in range(KW["max_steps"]):
        obs, rewards, terms, truncs, infos = env.step(dict.fromkeys(env.agents, 1))
        assert not any(terms.values())
        assert all(truncs.values()) == (t == KW["max_steps"] - 1)
        for agent in env.possible_agents:
            assert obs[agent].dtype == np.float32 and obs[agent] in env.observation_space(agent)
            assert type(rewards[agent]) is float
            info = infos[agent]
            assert {"landmark", "separation", "connectivity", "base"} <= set(info)
            assert all(type(v) in (float, int, bool) for v in info.values())
    assert env.agents == []
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(dict.fromkeys(env.possible_agents, 0))
    env.reset()
    with pytest.raises(ValueError, match=r"missing \['uav_2'\]"):
        env.step({"uav_0": 0, "uav_1": 0})
    with pytest.raises(ValueError, match=r"action must be in 0..4"):
        env.step({"uav_0": 0, "uav_1": 7, "uav_2": 0})


def test_torchrl_pettingzoo_wrapper_wraps_it_and_passes_check_env_specs():
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    wrapped = PettingZooWrapper(env=parallel_env(**KW), use_mask=False)
    assert wrapped.group_map == {"uav": ["uav_0", "uav_1", "uav_2"]}  # TorchRL's group name
    check_env_specs(wrapped)
    td = wrapped.rollout(KW["max_steps"])
    assert td["next", "uav", "reward"].shape == (KW["max_steps"], 3, 1)
    assert td["next", "done"][-1].all() and not td["next", "done"][:-1].any()


def test_importing_the_envs_does_not_import_pettingzoo():
    code = "import sys, uav_marl.envs; assert 'pettingzoo' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_gymnasium_make_gives_the_joint_view_and_passes_check_env():
    env = gymnasium.make(ENV_ID, **KW)
    assert isinstance(env.unwrapped, UavSwarmGymEnv)
    n, d = 3, env.unwrapped.swarm.obs_dim
    assert env.observation_space.shape == (n, d) and env.observation_space.dtype == np.float32
    assert env.action_space == gymnasium.spaces.MultiDiscrete([5, 5, 5])
    check_env(env.unwrapped, skip_render_check=True)
    uav_marl.envs.register()  # idempotent
    obs, info = env.reset(seed=1)
    steps = 0
    while True:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        steps += 1
        assert isinstance(reward, float) and not terminated
        assert set(info) >= {"landmark", "connectivity", "coverage", "connected"}
        if truncated:
            break
    assert steps == KW["max_steps"]


def test_gymnasium_make_vec_is_one_batched_env():
    vec = gymnasium.make_vec(ENV_ID, num_envs=16, **KW)
    assert isinstance(vec, UavSwarmVectorEnv)
    assert vec.swarm.num_envs == 16  # one UavSwarmEnv, no sub-env per worker
    assert vec.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, info = vec.reset(seed=0)
    assert obs.shape == (16, 3, vec.swarm.obs_dim) and info["coverage"].shape == (16,)
    again, _ = vec.reset(seed=0)
    assert np.array_equal(obs, again)
    obs, reward, terminated, truncated, info = vec.step(vec.action_space.sample())
    assert reward.shape == terminated.shape == truncated.shape == (16,)
    assert info["_connected"].all()
    with pytest.raises(ValueError, match="one int for the whole batch"):
        vec.reset(seed=[0, 1])
    with pytest.raises(ValueError, match=r"action must be integers of shape \(16, 3\)"):
        vec.step(np.zeros((16, 2), dtype=int))
    with pytest.raises(ValueError, match="num_envs cannot be set here"):
        UavSwarmGymEnv(num_envs=4)


def uav_columns(obs: np.ndarray, m: int) -> np.ndarray:
    """The observation columns that depend only on the UAVs (own velocity and position, the
    others' relative positions and velocities, ids), not on the landmarks."""
    return np.concatenate([obs[..., :4], obs[..., 4 + 3 * m :]], axis=-1)


def test_vector_env_autoresets_like_gymnasiums_sync_vector_env():
    """NEXT_STEP autoreset: same layout, same actions -> the same steps as SyncVectorEnv of
    the single env, episode ends at the same step, the next step returns a fresh episode
    (UAVs at the BS, reward 0, not done) whatever the action, and the episode after it runs
    the same dynamics (its landmarks are drawn at random: only the UAV columns compare)."""
    n_envs, m, T = 4, KW["n_landmarks"], KW["max_steps"]
    ours = UavSwarmVectorEnv(num_envs=n_envs, **KW)
    sync = SyncVectorEnv(
        [lambda: UavSwarmGymEnv(**KW) for _ in range(n_envs)],
        autoreset_mode=AutoresetMode.NEXT_STEP,
    )
    layout = {"landmark_position": np.array([[3.0, 4.0], [-6.0, 1.0]])}
    obs_a, _ = ours.reset(seed=0, options=layout)
    obs_b, _ = sync.reset(seed=0, options=layout)
    np.testing.assert_allclose(obs_a, obs_b, atol=1e-6)
    rng = np.random.default_rng(0)
    for t in range(2 * T + 1):
        actions = rng.integers(0, 5, size=(n_envs, 3))
        obs_a, rew_a, term_a, trunc_a, _ = ours.step(actions)
        obs_b, rew_b, term_b, trunc_b, _ = sync.step(actions)
        assert np.array_equal(trunc_a, trunc_b) and np.array_equal(term_a, term_b), t
        assert trunc_a.all() == (t in (T - 1, 2 * T))
        if t < T:  # the first episode: everything equal
            np.testing.assert_allclose(obs_a, obs_b, atol=1e-5)
            np.testing.assert_allclose(rew_a, rew_b, rtol=1e-5, atol=1e-4)
        else:
            np.testing.assert_allclose(uav_columns(obs_a, m), uav_columns(obs_b, m), atol=1e-5)
        if t == T:  # the autoreset step
            assert np.all(rew_a == 0) and np.all(rew_b == 0)
            assert np.all(uav_columns(obs_a, m)[..., :4] == 0)


def test_the_three_views_give_the_same_rewards_for_the_same_seed_and_actions():
    seed, T = 11, KW["max_steps"]
    actions = np.random.default_rng(1).integers(0, 5, size=(T, 3))
    torchrl_env = UavSwarmEnv(num_envs=1, seed=seed, **KW)
    torchrl_env.reset()
    gym_env = gymnasium.make(ENV_ID, **KW)
    gym_env.reset(seed=seed)
    pz_env = parallel_env(**KW)
    pz_env.reset(seed=seed)
    for t in range(T):
        td = TensorDict({("agents", "action"): torch.as_tensor(actions[t])[None]}, [1])
        ours = torchrl_env.step(td)["next", "agents", "reward"][0, :, 0].numpy()
        _, gym_reward, *_ = gym_env.step(actions[t])
        _, pz_rewards, *_ = pz_env.step(dict(zip(pz_env.agents, actions[t].tolist(), strict=True)))
        np.testing.assert_allclose([pz_rewards[f"uav_{i}"] for i in range(3)], ours, rtol=1e-6)
        assert gym_reward == pytest.approx(float(ours.mean()), rel=1e-6)


def test_gymnasium_views_check_their_input():
    env = UavSwarmGymEnv(**KW)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be in 0..4"):
        env.step([0, 5, 0])
    with pytest.warns(UserWarning, match=r"ignoring unknown reset option\(s\) \['speed'\]"):
        env.reset(options={"speed": 2})
    with pytest.raises(ValueError, match="n_uavs"):
        UavSwarmGymEnv(n_uavs=0)
