import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import ExplorationType, check_env_specs, set_exploration_type

from uav_marl.algorithms import RandomAgentOrder
from uav_marl.envs import UavSwarmEnv
from uav_marl.modules import MATActor, MATCritic
from uav_marl.modules.mat_actor import _permute, _unpermute

from .conftest import make_transformer


def test_actor_on_env_rollout_writes_per_agent_action_and_log_prob():
    env = UavSwarmEnv(num_envs=4, n_uavs=3, seed=0)
    actor = MATActor(make_transformer(obs_dim=env.obs_dim, n_agents=3, n_embd=16))
    data = env.rollout(5, actor)
    assert data["agents", "action"].shape == (4, 5, 3)
    lp = data["agents", "action_log_prob"]
    assert lp.shape == (4, 5, 3) and (lp <= 0).all()
    dist = actor.get_dist(data)
    assert dist.logits.shape == (4, 5, 3, 5)
    assert torch.allclose(dist.log_prob(data["agents", "action"]), lp, atol=1e-5)
    assert actor.log_prob_keys == [("agents", "action_log_prob")]
    assert actor.dist_sample_keys == [("agents", "action")]


def test_deterministic_exploration_decodes_by_argmax():
    mat = make_transformer(n_embd=16)
    actor = MATActor(mat)
    td = TensorDict({("agents", "observation"): torch.randn(64, 4, 7)}, [64])
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        a1 = actor(td.clone())["agents", "action"]
        a2 = actor(td.clone())["agents", "action"]
    assert torch.equal(a1, a2)
    logits = actor.get_dist(td.clone().set(("agents", "action"), a1)).logits
    assert torch.equal(logits.argmax(-1), a1)
    sampled = actor(td.clone())["agents", "action"]
    assert not torch.equal(sampled, a1)  # default exploration samples


def test_decoding_order_lands_actions_on_the_right_agents():
    mat = make_transformer(n_embd=16)
    obs = torch.randn(32, 4, 7)
    order = torch.stack([torch.randperm(4) for _ in range(32)])
    td = TensorDict({("agents", "observation"): obs, "order": order}, [32])
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        out = MATActor(mat, order_key="order")(td.clone())
        # Same as decoding the permuted observations in plain index order, un-permuted.
        ref, _ = mat.sample(mat.encode(_permute(obs, order))[1], deterministic=True)
    assert torch.equal(out["agents", "action"], _unpermute(ref, order))
    # The teacher-forced pass uses the same order: its log-probs match the sampled ones.
    actor = MATActor(mat, order_key="order")
    sampled = actor(td.clone())
    dist = actor.get_dist(sampled)
    assert torch.allclose(
        dist.log_prob(sampled["agents", "action"]), sampled["agents", "action_log_prob"], atol=1e-5
    )
    # Identity order == no order.
    ident = td.clone().set("order", torch.arange(4).expand(32, 4))
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        a = MATActor(mat, order_key="order")(ident)["agents", "action"]
        b = MATActor(mat)(td.clone())["agents", "action"]
    assert torch.equal(a, b)


def test_permute_roundtrip():
    x = torch.randn(5, 6, 3)
    order = torch.stack([torch.randperm(6) for _ in range(5)])
    assert torch.equal(_unpermute(_permute(x, order), order), x)
    assert torch.equal(_permute(x, order)[2, 0], x[2, order[2, 0]])


def test_critic_values_and_denormalisation():
    from torchrl.modules import PopArtValueNorm

    mat = make_transformer(n_embd=16)
    td = TensorDict({("agents", "observation"): torch.randn(3, 2, 4, 7)}, [3, 2])
    raw = MATCritic(mat)(td.clone())["agents", "state_value"]
    assert raw.shape == (3, 2, 4, 1)
    norm = PopArtValueNorm(shape=1)
    norm.update(torch.randn(1000, 1) * 4 + 10)
    value = MATCritic(mat, value_norm=norm)(td.clone())["agents", "state_value"]
    assert torch.allclose(value, norm.denormalize(raw))
    assert torch.allclose(norm.normalize(value), raw, atol=1e-5)


def test_random_agent_order_transform():
    env = TransformedEnv(
        UavSwarmEnv(num_envs=6, n_uavs=5, max_steps=4, seed=0),
        RandomAgentOrder(5, order_key="order", seed=0),
    )
    check_env_specs(env)
    data = env.rollout(12, break_when_any_done=False)
    order = data["order"]
    assert torch.equal(order.sort(-1).values, torch.arange(5).expand(6, 12, 5))
    # Constant within an episode (steps 0-3, 4-7, 8-11), redrawn at each reset.
    for start in (0, 4, 8):
        assert (order[:, start : start + 4] == order[:, start : start + 1]).all()
    assert not torch.equal(order[:, 0], order[:, 4])
    assert not torch.equal(order[0, 0], order[1, 0])


def test_the_decoding_order_transform_is_still_importable_from_its_old_home():
    import uav_marl.modules

    with pytest.warns(DeprecationWarning, match="moved to uav_marl.algorithms.RandomAgentOrder"):
        old = uav_marl.modules.RandomAgentOrder
    assert old is RandomAgentOrder
    with pytest.raises(AttributeError, match="no attribute 'Nothing'"):
        uav_marl.modules.Nothing  # noqa: B018
