"""The entity encoder (issue 49): the observation as self, landmark and other-UAV tokens with
attention pooling. Permuting the other UAVs or the landmarks inside an observation leaves each
UAV's action distribution unchanged (MAPPO's actor and MAT's), and the same weights read
swarms of 3, 6 and 12 UAVs."""

import pytest
import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from tests.helpers import compose_config
from uav_marl.builders import make_env, make_loss
from uav_marl.envs import UavSwarmEnv
from uav_marl.modules import EntityEncoder, InputChain, find_slot_head

OBSERVATION = ("agents", "observation")


def permute_inside(obs: torch.Tensor, n: int, m: int, d: int = 2, seed: int = 0) -> torch.Tensor:
    """Each UAV's observation ``[*B, n, O]`` with its landmarks (and their flags) and its other
    UAVs (their positions and velocities) listed in another order (the same for all UAVs)."""
    g = torch.Generator().manual_seed(seed)
    lm, ot = torch.randperm(m, generator=g), torch.randperm(n - 1, generator=g)
    at = 2 * d
    rel = obs[..., at : at + d * m].unflatten(-1, (m, d))[..., lm, :].flatten(-2)
    flags = obs[..., at + d * m : at + (d + 1) * m][..., lm]
    at += (d + 1) * m
    k = n - 1
    pos = obs[..., at : at + d * k].unflatten(-1, (k, d))[..., ot, :].flatten(-2)
    vel = obs[..., at + d * k : at + 2 * d * k].unflatten(-1, (k, d))[..., ot, :].flatten(-2)
    rest = obs[..., at + 2 * d * k :]
    return torch.cat([obs[..., : 2 * d], rel, flags, pos, vel, rest], dim=-1)


@pytest.mark.parametrize(
    "overrides",
    [
        ("algo=mappo",),
        ("algo=mat",),
        ("algo=mat", "model=mat_swarm"),
        ("algo=mappo", "env.time_feature=true"),
    ],
)
def test_the_policy_is_blind_to_the_order_of_landmarks_and_other_uavs(overrides):
    cfg = compose_config("experiment=mission", "model.encoder=entity", *overrides)
    env = make_env(cfg.env, cfg.algo, cfg.model, num_envs=8, device="cpu", seed=0)
    swarm = env.base_env
    torch.manual_seed(0)
    loss = make_loss(cfg.algo, cfg.model, obs_dim=swarm.obs_dim, n_agents=swarm.n_uavs,
                     device="cpu", n_landmarks=swarm.n_landmarks)  # fmt: skip
    actor = loss.actor_network
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        data = env.rollout(10, actor)
    data = data[:, -1]  # a state where the UAVs have spread
    shuffled = data.clone()
    shuffled.set(OBSERVATION, permute_inside(data.get(OBSERVATION), swarm.n_uavs, 2))
    assert not torch.equal(shuffled.get(OBSERVATION), data.get(OBSERVATION))

    def log_probs(td):
        td = td.select(*actor.in_keys, ("agents", "action")).clone()
        dist = actor.get_dist(td)
        return dist.log_prob(td.get(("agents", "action")))

    torch.testing.assert_close(log_probs(shuffled), log_probs(data), atol=1e-5, rtol=0)
    # ...while the flat observation's MLP is not blind to it (the check can fail).
    flat = compose_config("experiment=mission", *overrides)
    torch.manual_seed(0)
    flat_actor = make_loss(flat.algo, flat.model, obs_dim=swarm.obs_dim, n_agents=swarm.n_uavs,
                           device="cpu", n_landmarks=2).actor_network  # fmt: skip
    with torch.no_grad():
        a = flat_actor.get_dist(data.select(*flat_actor.in_keys, ("agents", "action")).clone())
        b = flat_actor.get_dist(shuffled.select(*flat_actor.in_keys, ("agents", "action")).clone())
        action = data.get(("agents", "action"))
        assert not torch.allclose(a.log_prob(action), b.log_prob(action), atol=1e-5)


def test_the_same_weights_read_swarms_of_3_6_and_12_uavs():
    torch.manual_seed(0)
    encoder = EntityEncoder(6, 2, embed=16)
    state = encoder.state_dict()
    outputs = {}
    for n, m in ((3, 1), (6, 2), (12, 4)):
        env = UavSwarmEnv(num_envs=2, n_uavs=n, n_landmarks=m, seed=n)
        other = EntityEncoder(n, m, embed=16)
        other.load_state_dict(state)  # no shape depends on n or m
        obs = env.reset()[OBSERVATION]
        assert obs.shape[-1] == other.obs_dim
        outputs[n] = other(obs)
        assert outputs[n].shape == (2, n, 48)
    # The first encoder, told the bigger swarm's layout, gives what the new one gave.
    encoder.set_swarm(12, 4)
    torch.testing.assert_close(
        encoder(UavSwarmEnv(num_envs=2, n_uavs=12, n_landmarks=4, seed=12).reset()[OBSERVATION]),
        outputs[12],
    )
    with pytest.raises(ValueError, match="reads observations of"):
        encoder(torch.zeros(2, 6, 10))


def test_behind_a_slot_head_the_encoder_reads_the_slot_into_the_self_token():
    cfg = compose_config("experiment=mission_taught", "model.encoder=entity", "algo=mappo")
    swarm = make_env(cfg.env, num_envs=2, device="cpu", seed=0).base_env
    loss = make_loss(cfg.algo, cfg.model, obs_dim=swarm.obs_dim, n_agents=6, device="cpu",
                     n_landmarks=2)  # fmt: skip
    chain = next(m for m in loss.actor_network.modules() if isinstance(m, InputChain))
    head, encoder = chain
    assert find_slot_head(loss.actor_network) is head
    assert encoder.extra == 2 and encoder.obs_dim == swarm.obs_dim + 2  # the slot's 2


def test_a_bad_encoder_is_refused_by_name():
    with pytest.raises(ValueError, match="model.encoder must be one of"):
        cfg = compose_config("experiment=mission", "model.encoder=graph")
        make_loss(cfg.algo, cfg.model, obs_dim=40, n_agents=6, device="cpu", n_landmarks=2)
    with pytest.raises(ValueError, match="model.entity_embed"):
        cfg = compose_config("experiment=mission", "model.encoder=entity", "model.entity_embed=0")
        make_loss(cfg.algo, cfg.model, obs_dim=40, n_agents=6, device="cpu", n_landmarks=2)
