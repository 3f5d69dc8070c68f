"""A script written for TorchRL's multi-agent envs (its MAPPO example's pieces) runs on ours."""

import torch
from tensordict.nn import TensorDictModule
from torch.distributions import Categorical
from torchrl.collectors import Collector
from torchrl.modules import MultiAgentMLP, ProbabilisticActor
from torchrl.objectives import ClipPPOLoss, ValueEstimators

from uav_marl.envs import UavSwarmEnv


def test_mappo_style_pieces_train_on_the_env():
    env = UavSwarmEnv(num_envs=8, n_uavs=3, seed=0)
    n_actions = env.full_action_spec_unbatched[env.action_key].space.n
    obs_dim = env.observation_spec["agents", "observation"].shape[-1]
    policy = ProbabilisticActor(
        TensorDictModule(
            MultiAgentMLP(
                obs_dim,
                n_actions,
                n_agents=env.n_agents,
                centralized=False,
                share_params=True,
                depth=2,
                num_cells=32,
            ),
            in_keys=[("agents", "observation")],
            out_keys=[("agents", "logits")],
        ),
        spec=env.full_action_spec_unbatched[env.action_key],
        in_keys=[("agents", "logits")],
        out_keys=[env.action_key],
        distribution_class=Categorical,
        return_log_prob=True,
    )
    critic = TensorDictModule(
        MultiAgentMLP(
            obs_dim,
            1,
            n_agents=env.n_agents,
            centralized=True,
            share_params=True,
            depth=2,
            num_cells=32,
        ),
        in_keys=[("agents", "observation")],
        out_keys=[("agents", "state_value")],
    )
    loss = ClipPPOLoss(policy, critic, entropy_coeff=0.01)
    loss.set_keys(reward=env.reward_key, value=("agents", "state_value"))
    loss.make_value_estimator(ValueEstimators.MAGAE, gamma=0.99, lmbda=0.9)
    collector = Collector(
        env, policy, frames_per_batch=160, total_frames=160, auto_register_policy_transforms=False
    )
    data = next(iter(collector))
    collector.shutdown()
    assert data.batch_size == (8, 20)
    with torch.no_grad():
        loss.value_estimator(data)
    out = loss(data.reshape(-1))
    (out["loss_objective"] + out["loss_critic"] + out["loss_entropy"]).backward()
    grads = [p.grad for p in loss.parameters()]
    assert all(g is not None and torch.isfinite(g).all() for g in grads)
