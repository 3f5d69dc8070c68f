import pytest
import torch
from torchrl.envs import TransformedEnv
from torchrl.modules import PopArtValueNorm
from torchrl.objectives.value import MultiAgentGAE

from uav_marl.algorithms import RandomAgentOrder
from uav_marl.envs import UavSwarmEnv
from uav_marl.modules import MATActor, MATCritic, MultiAgentTransformer
from uav_marl.objectives import MATPPOLoss


def setup(n_uavs=3, value_norm=True, **loss_kwargs):
    env = UavSwarmEnv(num_envs=6, n_uavs=n_uavs, n_landmarks=2, accel=5.0, max_steps=8, seed=0)
    mat = MultiAgentTransformer(env.obs_dim, 5, n_uavs, n_embd=16, n_head=2, n_block=2)
    actor = MATActor(mat)
    critic = MATCritic(mat, value_norm=PopArtValueNorm(shape=1) if value_norm else None)
    return env, actor, critic, MATPPOLoss(actor, critic, **loss_kwargs)


def collect(env, actor, steps=12):
    with torch.no_grad():
        return env.rollout(steps, actor, break_when_any_done=False)


def test_forward_backward_on_a_real_rollout_trains_every_parameter():
    env, actor, critic, loss = setup()
    data = collect(env, actor)
    loss.compute_advantage(data)
    loss.update_value_norm(data)
    out = loss(data.reshape(-1))
    total = out["loss_objective"] + out["loss_critic"] + out["loss_entropy"]
    total.backward()
    params = dict(actor.transformer.named_parameters())
    # One shared network: the loss holds exactly the transformer's parameters, once.
    assert {id(p) for p in loss.parameters()} == {id(p) for p in params.values()}
    for name, p in params.items():
        assert p.grad is not None, f"{name} is unused"
        assert torch.isfinite(p.grad).all(), name
        assert p.grad.abs().sum() > 0, f"{name} gets no gradient"


@pytest.mark.parametrize("recorded_values", [True, False])
def test_first_epoch_ratio_is_one_and_no_value_is_clipped(recorded_values):
    """Nothing was updated yet: every ratio is 1 and no value prediction is clipped, even
    though the value normaliser's statistics moved between collection and the loss (as in
    training: ``update_value_norm`` runs on the rollout before the first epoch)."""
    env, actor, critic, loss = setup()
    for _ in range(2):  # the second rollout meets non-trivial, then updated, statistics
        data = collect(env, actor)
        loss.compute_advantage(data, recorded_values=recorded_values)
        before = critic.value_norm.denormalize(torch.zeros(1)).clone()
        loss.update_value_norm(data)
    assert not torch.allclose(before, critic.value_norm.denormalize(torch.zeros(1)))
    out = loss(data.reshape(-1))
    assert abs(out["mean_ratio"].item() - 1) < 1e-5 and abs(out["max_ratio"].item() - 1) < 1e-4
    assert abs(out["kl_approx"].item()) < 1e-5
    assert out["clip_fraction"].item() == 0
    assert out["value_clip_fraction"].item() == 0


def test_per_agent_shapes():
    env, actor, critic, loss = setup(n_uavs=4)
    data = collect(env, actor)
    loss.compute_advantage(data)
    for key in ("advantage", "value_target", ("agents", "state_value")):
        assert data[key].shape == (6, 12, 4, 1), key
    adv = data["advantage"]
    assert abs(adv.mean().item()) < 1e-5 and abs(adv.std().item() - 1) < 1e-3


@pytest.mark.filterwarnings("ignore:There is a performance drop")  # MultiAgentGAE vmaps MAT
def test_gae_matches_torchrl_multi_agent_gae():
    env, actor, critic, loss = setup(value_norm=False, gamma=0.9, lmbda=0.8)
    data = collect(env, actor, steps=20)
    reference = data.clone()
    loss.compute_advantage(data, normalize=False)
    gae = MultiAgentGAE(gamma=0.9, lmbda=0.8, value_network=critic)
    gae.set_keys(reward=("agents", "reward"), value=("agents", "state_value"))
    with torch.no_grad():
        gae(reference)
    assert torch.allclose(data["advantage"], reference["advantage"], atol=1e-4)
    assert torch.allclose(data["value_target"], reference["value_target"], atol=1e-4)


def test_truncated_episodes_bootstrap_from_the_next_value():
    env, actor, critic, loss = setup(value_norm=False, gamma=0.9, lmbda=1.0)
    data = collect(env, actor, steps=8)  # exactly one episode: the last step is truncated
    loss.compute_advantage(data, normalize=False)
    with torch.no_grad():
        next_value = critic(data["next"][:, -1].clone())["agents", "state_value"]
    last_target = data["value_target"][:, -1]
    reward = data["next", "agents", "reward"][:, -1]
    assert torch.allclose(last_target, reward + 0.9 * next_value, atol=1e-4)


def test_next_values_reuse_the_following_step_and_recompute_only_after_resets():
    env, actor, critic, loss = setup(value_norm=False)
    data = collect(env, actor, steps=20)  # episodes of 8: resets after t = 7 and 15
    with torch.no_grad():
        value = critic(data.select(*critic.in_keys))["agents", "state_value"]
        expected = critic(data["next"].select(*critic.in_keys))["agents", "state_value"]
    frames = []
    hook = critic.register_forward_pre_hook(lambda _, args: frames.append(args[0].numel()))
    with torch.no_grad():
        next_value = loss._next_values(data, value)
    hook.remove()
    assert torch.allclose(next_value, expected, rtol=1e-5, atol=1e-7)  # batching: float rounding
    assert frames == [6 * 3]  # per env: the two episode ends and the rollout's last step


def test_values_recorded_while_sampling_give_the_critics_advantage():
    """The actor records the encoder's value while sampling (in a random decoding order,
    under a non-trivial value normaliser): GAE from it equals GAE from a critic pass, and the
    critic then runs only on the next states that follow no step of the rollout."""
    env, _, critic, loss = setup(n_uavs=4)
    actor = MATActor(critic.transformer, order_key="agent_order")
    loss = MATPPOLoss(actor, critic)
    env = TransformedEnv(env, RandomAgentOrder(4, order_key="agent_order", seed=1))
    loss.update_value_norm(loss.compute_advantage(collect(env, actor)))  # mean, std != 0, 1
    assert not torch.allclose(critic.value_norm.denormalize(torch.zeros(1)), torch.zeros(1))
    data = collect(env, actor, steps=20)
    assert data["agents", "encoder_value"].shape == (6, 20, 4, 1)
    frames = []
    hook = critic.register_forward_pre_hook(lambda _, args: frames.append(args[0].numel()))
    recorded = loss.compute_advantage(data.clone())
    hook.remove()
    recomputed = loss.compute_advantage(data.clone(), recorded_values=False)
    for key in (("agents", "state_value"), "advantage", "value_target"):
        assert torch.allclose(recorded[key], recomputed[key], rtol=1e-5, atol=1e-5), key
    assert frames == [6 * 3]  # the two episode ends and the last step, per env


def _critic_case(delta_error, old_offset=0.0, clip=0.05):
    env, actor, critic, loss = setup(value_norm=False, huber_delta=10.0, clip_epsilon=clip)
    data = collect(env, actor, steps=2).reshape(-1)
    with torch.no_grad():
        value = critic(data.clone())["agents", "state_value"]
    data["value_target"] = value + delta_error
    data["agents", "state_value_normalised"] = value + old_offset  # no normaliser: same space
    loss_value, clip_fraction, _ = loss.loss_critic(data)
    return loss_value, clip_fraction


@pytest.mark.parametrize("error", [-50.0, -12.0, -3.0, 3.0, 12.0, 50.0])
def test_huber_is_correct_on_both_tails(error):
    loss_value, _ = _critic_case(error)
    expected = 0.5 * error**2 if abs(error) <= 10 else 10 * (abs(error) - 5)
    # The authors' version gives 0 for error < -10; this one is symmetric.
    assert torch.allclose(loss_value, torch.full_like(loss_value, expected), rtol=1e-4)


def test_value_clipping_takes_the_pessimistic_term():
    # Old prediction 1 below the current one, target 2 above the current one. The clipped
    # prediction (old + 0.05) is further from the target, so it wins: 0.5 * 2.95^2.
    loss_value, clip_fraction = _critic_case(2.0, old_offset=-1.0)
    assert torch.allclose(loss_value, torch.full_like(loss_value, 0.5 * 2.95**2), rtol=1e-4)
    assert clip_fraction.item() == 1.0
    loss_value, _ = _critic_case(-2.0, old_offset=-1.0)  # now the unclipped term is worse
    assert torch.allclose(loss_value, torch.full_like(loss_value, 0.5 * 2.0**2), rtol=1e-4)


def _critic_gradient(error, old_offset, **loss_kwargs):
    """d(value loss)/d(prediction) per element, the prediction ``error`` below its target and
    ``-old_offset`` above the prediction recorded at collection (no normaliser)."""
    env, actor, critic, loss = setup(value_norm=False, huber_delta=10.0, **loss_kwargs)
    data = collect(env, actor, steps=2).reshape(-1)
    with torch.no_grad():
        value = critic(data.clone())["agents", "state_value"]
    prediction = value.clone().requires_grad_(True)
    data["value_target"] = value + error
    data["agents", "state_value_normalised"] = value + old_offset
    data.set("_mat_encoder_value", prediction)  # what the actor's pass hands loss_critic
    loss_value, clip_fraction, _ = loss.loss_critic(data)
    loss_value.sum().backward()
    return loss_value.detach(), clip_fraction, prediction.grad


def test_value_clip_off_is_the_unclipped_loss():
    # The prediction is 1 away from the recorded one: clipped at any radius below 1, and the
    # clipped term (further from the target) would win. Off, the loss is the plain Huber.
    loss_value, clip_fraction, grad = _critic_gradient(2.0, -1.0, clip_value_loss=False)
    assert clip_fraction is None
    assert torch.allclose(loss_value, torch.full_like(loss_value, 0.5 * 2.0**2))
    assert torch.allclose(grad, torch.full_like(grad, -2.0))  # d/dv 0.5 (v - t)^2


def test_value_clip_has_its_own_radius():
    """value_clip_epsilon decouples the value clip from the ratio clip: a prediction 0.3
    from the recorded one is inside a 0.5 radius (the plain Huber gradient) although outside
    the ratio's 0.05; at 1.0 away, outside the radius, the gradient vanishes."""
    inside = dict(clip_epsilon=0.05, value_clip_epsilon=0.5)
    loss_value, clip_fraction, grad = _critic_gradient(2.0, -0.3, **inside)
    assert clip_fraction.item() == 0
    assert torch.allclose(grad, torch.full_like(grad, -2.0), atol=1e-6)
    loss_value, clip_fraction, grad = _critic_gradient(2.0, -1.0, **inside)
    assert clip_fraction.item() == 1.0
    assert torch.allclose(loss_value, torch.full_like(loss_value, 0.5 * 2.5**2), rtol=1e-5)
    assert torch.count_nonzero(grad) == 0
    # Coupled (the authors' default): the same 0.3 is outside the ratio's radius, clipped.
    _, clip_fraction, grad = _critic_gradient(2.0, -0.3, clip_epsilon=0.05)
    assert clip_fraction.item() == 1.0 and torch.count_nonzero(grad) == 0


def test_value_norm_space():
    env, actor, critic, loss = setup()
    data = collect(env, actor)
    loss.compute_advantage(data)
    loss.update_value_norm(data)
    norm = critic.value_norm
    target = norm.normalize(data["value_target"])
    assert abs(target.mean().item()) < 0.05 and abs(target.std().item() - 1) < 0.05


@pytest.mark.parametrize(
    "kwargs,name",
    [
        ({"clip_epsilon": 0.0}, "clip_epsilon"),
        ({"gamma": 1.5}, "gamma"),
        ({"lmbda": -0.1}, "lmbda"),
        ({"huber_delta": 0}, "huber_delta"),
        ({"entropy_coeff": -1}, "entropy_coeff"),
        ({"value_clip_epsilon": 0.0}, "value_clip_epsilon"),
    ],
)
def test_bad_hyperparameters(kwargs, name):
    mat = MultiAgentTransformer(7, 5, 2)
    with pytest.raises(ValueError, match=name):
        MATPPOLoss(MATActor(mat), MATCritic(mat), **kwargs)


@pytest.mark.slow
def test_tiny_learning_problem_improves_well_beyond_the_untrained_policy():
    """300 PPO steps on 2 UAVs / 1 landmark raise the greedy episode reward clearly."""
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    torch.manual_seed(0)
    kwargs = dict(n_uavs=2, n_landmarks=1, accel=5.0, limit=3.0, max_steps=20)
    env = UavSwarmEnv(num_envs=32, seed=0, **kwargs)
    mat = MultiAgentTransformer(env.obs_dim, 5, 2, n_embd=32)
    actor, critic = MATActor(mat), MATCritic(mat, value_norm=PopArtValueNorm(shape=1))
    loss = MATPPOLoss(actor, critic)
    optimizer = torch.optim.Adam(mat.parameters(), lr=7e-4, eps=1e-5)

    def greedy_return():
        eval_env = UavSwarmEnv(num_envs=32, seed=99, **kwargs)
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            data = eval_env.rollout(20, actor)
        return data["next", "agents", "reward"].sum(1).mean().item()

    before = greedy_return()
    for _ in range(30):
        data = collect(env, actor, steps=20)
        loss.compute_advantage(data)
        loss.update_value_norm(data)
        flat = data.reshape(-1)
        for _ in range(10):
            out = loss(flat)
            optimizer.zero_grad()
            (out["loss_objective"] + out["loss_critic"] + out["loss_entropy"]).backward()
            torch.nn.utils.clip_grad_norm_(mat.parameters(), 10.0)
            optimizer.step()
    after = greedy_return()
    assert after > before + 0.3 * abs(before), (before, after)


def test_critic_loss_reuses_the_actor_pass_without_changing_it():
    env, actor, critic, loss = setup()
    data = collect(env, actor)
    loss.compute_advantage(data)
    loss.update_value_norm(data)
    flat = data.reshape(-1)
    shared = loss(flat)["loss_critic"]  # encoder values taken from the actor's pass
    separate, _, _ = loss.loss_critic(flat.clone())  # the critic runs on its own
    assert torch.allclose(shared, separate.mean(), rtol=1e-4, atol=1e-6)


def separate_critic_loss():
    """MAT as ``algo=mat model.critic=mlp`` builds it, on a small swarm."""
    from tests.helpers import compose_config
    from uav_marl.builders import make_loss

    cfg = compose_config("experiment=quick", "model.critic=mlp", "model.critic_cells=32")
    env = UavSwarmEnv(num_envs=6, n_uavs=3, n_landmarks=2, accel=5.0, max_steps=8, seed=0)
    loss = make_loss(cfg.algo, cfg.model, obs_dim=env.obs_dim, n_agents=3, device="cpu")
    return env, loss


def test_a_separate_critic_trains_apart_from_the_transformer():
    """model.critic=mlp: no value head on the encoder; the value loss reaches the critic's
    parameters only and the policy loss the transformer's only; every value reads every
    UAV's observation (centralised); the advantage comes from the critic's own pass."""
    env, loss = separate_critic_loss()
    transformer = loss.actor_network.transformer
    assert transformer.value_head is None
    data = collect(env, loss.actor_network)
    assert ("agents", "encoder_value") not in data.keys(True)  # nothing recorded to reuse
    loss.compute_advantage(data)
    value = loss.critic_network(data.select(("agents", "observation")).clone())
    assert torch.allclose(data["agents", "state_value"], value["agents", "state_value"])
    loss.update_value_norm(data)
    out = loss(data.reshape(-1))
    critic_params = list(loss.critic_network.parameters())
    actor_params = list(transformer.parameters())
    for term, gets, spared in (
        ("loss_critic", critic_params, actor_params),
        ("loss_objective", actor_params, critic_params),
    ):
        grads = torch.autograd.grad(out[term], gets + spared, retain_graph=True, allow_unused=True)
        got, left = grads[: len(gets)], grads[len(gets) :]
        assert any(g is not None and g.abs().sum() > 0 for g in got), term
        assert all(g is None or g.abs().sum() == 0 for g in left), term
    td = env.reset()
    perturbed = td.clone()
    perturbed["agents", "observation"][:, 2] += torch.randn_like(td["agents", "observation"][:, 2])
    moved = (
        loss.critic_network(perturbed)["agents", "state_value"]
        - loss.critic_network(td.clone())["agents", "state_value"]
    )
    assert moved[:, :2].abs().min() > 0  # agents 0 and 1 see agent 2


def test_a_separate_critic_is_refused_with_a_bad_name():
    from tests.helpers import compose_config
    from uav_marl.builders import make_loss

    cfg = compose_config("experiment=quick", "model.critic=attention")
    with pytest.raises(ValueError, match=r"model.critic must be one of \('encoder', 'mlp'\)"):
        make_loss(cfg.algo, cfg.model, obs_dim=10, n_agents=3, device="cpu")


def test_mappo_network_in_mat_objective_is_decentralised_and_trains():
    """model.actor=mlp (MAPPO's MLP in the transformer's place, with the MLP critic): each
    UAV's logits read its own observation only, the sampled log-probs are the ones the loss
    recomputes, and the policy loss reaches the MLP's parameters; with the encoder critic it
    is refused (there is no encoder)."""
    from tests.helpers import compose_config
    from uav_marl.builders import make_loss

    cfg = compose_config(
        "experiment=quick", "model.actor=mlp", "model.critic=mlp", "model.actor_cells=16"
    )
    env = UavSwarmEnv(num_envs=6, n_uavs=3, n_landmarks=2, accel=5.0, max_steps=8, seed=0)
    loss = make_loss(cfg.algo, cfg.model, obs_dim=env.obs_dim, n_agents=3, device="cpu")
    core = loss.actor_network.transformer
    data = collect(env, loss.actor_network)
    dist = loss.actor_network.get_dist(data)
    taken = data["agents", "action"]
    assert torch.allclose(dist.log_prob(taken), data["agents", "action_log_prob"], atol=1e-5)
    obs = data["agents", "observation"].reshape(-1, 3, env.obs_dim)
    moved = obs.clone()
    moved[:, 2] += torch.randn_like(moved[:, 2])
    delta = core.decode(moved, taken.reshape(-1, 3)) - core.decode(obs, taken.reshape(-1, 3))
    assert delta[:, :2].abs().max() == 0 and delta[:, 2].abs().max() > 0
    loss.compute_advantage(data)
    loss.update_value_norm(data)
    out = loss(data.reshape(-1))
    grads = torch.autograd.grad(out["loss_objective"], list(core.parameters()), allow_unused=True)
    assert all(g is not None and g.abs().sum() > 0 for g in grads[-2:])  # the logit layer
    gelu = compose_config(
        "experiment=quick", "model.actor=mlp", "model.critic=mlp", "model.actor_activation=gelu"
    )
    built = make_loss(gelu.algo, gelu.model, obs_dim=env.obs_dim, n_agents=3, device="cpu")
    activations = {type(m) for m in built.actor_network.transformer.modules()}
    assert torch.nn.GELU in activations and torch.nn.ReLU not in activations
    swish = compose_config(
        "experiment=quick", "model.actor=mlp", "model.critic=mlp", "model.actor_activation=swish"
    )
    with pytest.raises(ValueError, match="model.actor_activation must be one of"):
        make_loss(swish.algo, swish.model, obs_dim=env.obs_dim, n_agents=3, device="cpu")
    refused = compose_config("experiment=quick", "model.actor=mlp")
    with pytest.raises(ValueError, match="model.actor=mlp has no encoder"):
        make_loss(refused.algo, refused.model, obs_dim=env.obs_dim, n_agents=3, device="cpu")


def test_the_mlp_actor_can_normalise_after_its_activation():
    """model.actor_norm=after: each hidden layer is Linear -> activation -> LayerNorm (MAT's
    heads' order), so every hidden LayerNorm reads an activation's output; the network stays
    decentralised; a bad value is refused by name."""
    from tests.helpers import compose_config
    from uav_marl.builders import make_loss

    base = ("experiment=quick", "model.actor=mlp", "model.critic=mlp", "model.actor_cells=16")
    cfg = compose_config(*base, "model.actor_norm=after")
    loss = make_loss(cfg.algo, cfg.model, obs_dim=10, n_agents=3, device="cpu")
    layers = list(loss.actor_network.transformer.logit_head)
    kinds = [type(m).__name__ for m in layers]
    assert kinds == ["LayerNorm"] + ["Linear", "ReLU", "LayerNorm"] * 2 + ["Linear"]
    assert torch.linalg.matrix_norm(layers[-1].weight.detach(), 2).item() == pytest.approx(
        0.01, rel=1e-4
    )
    obs = torch.randn(4, 3, 10)
    moved = obs.clone()
    moved[:, 1] += 1.0
    core = loss.actor_network.transformer
    delta = core.decode(moved, None) - core.decode(obs, None)
    assert delta[:, [0, 2]].abs().max() == 0 and delta[:, 1].abs().max() > 0
    before = compose_config(*base)
    kinds = {type(m).__name__ for m in make_loss(
        before.algo, before.model, obs_dim=10, n_agents=3, device="cpu"
    ).actor_network.transformer.modules()}  # fmt: skip
    assert "MultiAgentMLP" in kinds  # the default: TorchRL's Linear -> LayerNorm -> ReLU
    bad = compose_config(*base, "model.actor_norm=middle")
    with pytest.raises(ValueError, match=r"model.actor_norm must be one of \('before', 'after'\)"):
        make_loss(bad.algo, bad.model, obs_dim=10, n_agents=3, device="cpu")


def _first_adam_step(block_lr_scale):
    """One Adam step of a MAT loss from a gradient of ones: ``{name: |change| max}``."""
    from tests.helpers import compose_config
    from uav_marl.builders import make_loss
    from uav_marl.training.loop import Learner

    cfg = compose_config("experiment=quick", f"algo.block_lr_scale={block_lr_scale}")
    loss = make_loss(cfg.algo, cfg.model, obs_dim=10, n_agents=3, device="cpu")
    learner = Learner.build(loss, cfg.algo, "cpu", frames=64)
    before = {name: p.detach().clone() for name, p in loss.named_parameters()}
    for p in loss.parameters():
        p.grad = torch.ones_like(p)
    learner.optimizer.step()
    return cfg.algo.lr, {n: (p - before[n]).abs().max().item() for n, p in loss.named_parameters()}


def test_the_blocks_learning_rate_scale_moves_only_the_blocks_slower():
    """algo.block_lr_scale: Adam's first step moves each parameter by its group's lr (the
    gradient's sign, eps aside); the transformer's blocks move block_lr_scale times as far,
    the embeddings and heads as far as at scale 1. Refused at 0, and without blocks."""
    lr, plain = _first_adam_step(1.0)
    _, scaled = _first_adam_step(0.1)
    in_block = [n for n in plain if "encoder_blocks." in n or "decoder_blocks." in n]
    assert in_block and len(in_block) < len(plain)
    for name in plain:
        assert plain[name] == pytest.approx(lr, rel=1e-3)
        wanted = 0.1 * lr if name in in_block else lr
        assert scaled[name] == pytest.approx(wanted, rel=1e-3), name
    from tests.helpers import compose_config
    from uav_marl.builders import make_loss

    zero = compose_config("experiment=quick", "algo.block_lr_scale=0")
    loss = make_loss(zero.algo, zero.model, obs_dim=10, n_agents=3, device="cpu")
    with pytest.raises(ValueError, match="algo.block_lr_scale"):
        zero.algo.param_groups(loss)
    mlp = compose_config(
        "experiment=quick", "model.actor=mlp", "model.critic=mlp", "algo.block_lr_scale=0.5"
    )
    loss = make_loss(mlp.algo, mlp.model, obs_dim=10, n_agents=3, device="cpu")
    with pytest.raises(ValueError, match="model.actor=mlp has none"):
        mlp.algo.param_groups(loss)
