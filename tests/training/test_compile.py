"""``compile=true``: the compiled env step and MAT pass give the eager numbers.

Marked slow: compiling takes ~10-60 s on a cold 2-core machine (``-m 'not slow'`` skips).
"""

import pytest
import torch

from uav_marl.algorithms import MATConfig, MATModelConfig
from uav_marl.builders import make_env, make_loss
from uav_marl.config import EnvConfig
from uav_marl.envs import UavSwarmEnv
from uav_marl.modules import MultiAgentTransformer
from uav_marl.training.update import make_buffer, make_gradient, ppo_update

STEPS = 12
pytestmark = pytest.mark.slow


def rollout(env, actions):
    """Per-step outputs of ``env`` under fixed ``actions [T, B, n]``, through
    ``step_and_maybe_reset`` (the compiled call), with a mid-rollout reset."""
    td, outs = env.reset(), []
    for a in actions:
        td.set(("agents", "action"), a)
        out, td = env.step_and_maybe_reset(td)
        outs.append(out.get("next").clone())
    return torch.stack(outs)


def test_compiled_env_step_matches_eager():
    kwargs = dict(num_envs=16, n_uavs=4, n_landmarks=2, accel=5.0, max_steps=7, seed=3)
    actions = torch.randint(0, 5, (STEPS, 16, 4), generator=torch.Generator().manual_seed(0))
    eager = rollout(UavSwarmEnv(**kwargs), actions)
    compiled = rollout(UavSwarmEnv(**kwargs, compile=True), actions)
    assert eager["done"].any()  # the rollout crossed an episode end
    for key in eager.keys(True, True):
        a, b = eager[key], compiled[key]
        if a.dtype.is_floating_point:
            assert torch.allclose(a, b, rtol=1e-5, atol=1e-5), key
        else:
            assert torch.equal(a, b), key


@pytest.mark.parametrize("one_hot", [False, True], ids=["indices", "one-hot"])
def test_compiled_env_step_still_rejects_bad_actions(one_hot):
    env = UavSwarmEnv(
        num_envs=16,
        n_uavs=4,
        n_landmarks=2,
        accel=5.0,
        max_steps=7,
        one_hot_actions=one_hot,
        compile=True,
    )

    def actions(bad: bool) -> torch.Tensor:
        index = torch.zeros(16, 4, dtype=torch.long)
        if one_hot:
            action = torch.nn.functional.one_hot(index, 5)
            action[3, 1, 2] = int(bad)  # two 1s for UAV 1 of env 3
            return action
        index[3, 1] = 5 if bad else 0
        return index

    td = env.reset()
    td.set(("agents", "action"), actions(bad=False))
    _, td = env.step_and_maybe_reset(td)  # compiles the step
    td.set(("agents", "action"), actions(bad=True))
    message = r"must be one-hot" if one_hot else r"\('agents', 'action'\) must be in 0\.\.4"
    with pytest.raises(RuntimeError, match=message):
        env.step_and_maybe_reset(td)


def test_compiled_transformer_forward_and_gradients_match_eager():
    torch.manual_seed(0)
    eager = MultiAgentTransformer(10, 5, 4, n_embd=16, n_head=2, n_block=2)
    compiled = MultiAgentTransformer(10, 5, 4, n_embd=16, n_head=2, n_block=2)
    compiled.load_state_dict(eager.state_dict())
    compiled.compile()
    obs, action = torch.randn(32, 4, 10), torch.randint(0, 5, (32, 4))
    results = []
    for mat in (eager, compiled):
        logits, value = mat(obs, action)
        grads = torch.autograd.grad(logits.logsumexp(-1).sum() + value.sum(), mat.parameters())
        results.append((logits, value, grads))
    (l0, v0, g0), (l1, v1, g1) = results
    assert torch.allclose(l0, l1, rtol=1e-5, atol=1e-6)
    assert torch.allclose(v0, v1, rtol=1e-5, atol=1e-6)
    for a, b in zip(g0, g1, strict=True):
        assert torch.allclose(a, b, rtol=1e-4, atol=1e-6)


def test_compile_flag_builds_a_pipeline_that_trains_like_the_eager_one():
    """``make_env``/``make_loss`` with ``compile=True``: one PPO update on the same rollout
    (chunked, on worker threads) moves the weights as the eager pipeline does."""
    env_cfg = EnvConfig(n_uavs=3, n_landmarks=1, accel=5.0, max_steps=10)
    algo = MATConfig(epochs=2, chunk_frames=40, gradient_workers=2)
    weights = []
    data = None
    for compile in (False, True):
        torch.manual_seed(0)
        model = MATModelConfig(n_embd=16)
        env = make_env(env_cfg, algo, model, num_envs=8, device="cpu", seed=0, compile=compile)
        loss = make_loss(
            algo, model, obs_dim=env.base_env.obs_dim, n_agents=3, device="cpu", compile=compile
        )
        actor = loss.actor_network
        if data is None:
            with torch.no_grad():
                data = env.rollout(10, actor, break_when_any_done=False)
        else:  # the compiled env gives the same rollout under the same policy and seeds
            with torch.no_grad():
                again = env.rollout(10, actor, break_when_any_done=False)
            assert torch.allclose(
                again["next", "agents", "reward"], data["next", "agents", "reward"], atol=1e-5
            )
        optimizer = torch.optim.Adam(loss.parameters(), lr=algo.lr)
        gradient = make_gradient(loss, algo, torch.device("cpu"))
        ppo_update(data.clone(), loss, gradient, optimizer, make_buffer(80, 1, "cpu"), algo)
        weights.append([p.detach().clone() for p in actor.transformer.parameters()])
    moved = [(a - b).abs().max() for a, b in zip(weights[0], weights[1], strict=True)]
    assert max(moved) < 1e-4
