"""MAT, MAPPO and IPPO behind one registry and one training loop: each trains, resumes and
evaluates through the entry points; the critics see what their algorithm says; the value
normaliser follows the same schedule for all; schemas refuse another algorithm's keys."""

import inspect
import json
import math
from pathlib import Path

import pytest
import torch
from hydra.core.config_store import ConfigStore
from hydra.errors import ConfigCompositionException

from tests.helpers import compose_config, run
from uav_marl.algorithms import (
    ALGORITHMS,
    MAPPOConfig,
    MATModelConfig,
    MLPModelConfig,
    RandomAgentOrder,
)
from uav_marl.analysis.plotting import read_scalar
from uav_marl.builders import make_env, make_loss
from uav_marl.config import CONF_DIR, EnvConfig
from uav_marl.training.checkpoint import CarriesGenerator, TrainingState, load_checkpoint
from uav_marl.training.loop import train
from uav_marl.training.update import PPOLoss, make_buffer, make_gradient, ppo_update

CPU = torch.device("cpu")


@pytest.mark.slow
@pytest.mark.parametrize("algo", sorted(ALGORITHMS))
def test_each_algorithm_trains_resumes_and_evaluates_through_the_entry_points(algo, tmp_path):
    run_dir = tmp_path / "run"
    common = ["experiment=smoke", f"algo={algo}", "experiment.progress=false"]
    run(
        "uav_marl.cli.train",
        *common,
        "experiment.iterations=2",
        "experiment.checkpoint_every=1",
        "experiment.gif=false",
        f"hydra.run.dir={run_dir}",
    )
    first = load_checkpoint(run_dir)
    assert first["iteration"] == 2 and first["config"]["algo"]["name"] == algo
    run(
        "uav_marl.cli.train",
        *common,
        f"resume={run_dir}",
        "experiment.iterations=3",
        "experiment.eval_episodes=0",
        f"hydra.run.dir={tmp_path / 'resumed'}",
    )
    resumed = load_checkpoint(run_dir)
    assert resumed["iteration"] == 3
    assert any(not torch.equal(first["loss"][k], resumed["loss"][k]) for k in resumed["loss"])
    steps, _ = read_scalar(run_dir, "loss/loss_critic")
    assert steps.tolist() == [1, 2, 3]
    out = tmp_path / "eval"
    run(
        "uav_marl.cli.evaluate",
        f"checkpoint={run_dir}",
        "episodes=2",
        "gif=false",
        f"hydra.run.dir={out}",
    )
    metrics = json.loads((out / "eval_metrics.json").read_text())
    assert metrics["episodes"] == 2 and metrics["team_return_mean"] < 0
    assert {"score", "sampled/score", "relay/team_return_mean"} <= set(metrics)


def mlp_losses(n_agents=4):
    env = make_env(EnvConfig(n_uavs=n_agents), num_envs=5, device=CPU, seed=0)
    losses = {
        name: make_loss(
            ALGORITHMS[name](),
            MLPModelConfig(),
            obs_dim=env.base_env.obs_dim,
            n_agents=n_agents,
            device=CPU,
        )  # fmt: skip
        for name in ("mappo", "ippo")
    }
    return env, losses


def test_the_mappo_critic_sees_every_agent_and_the_ippo_critic_only_its_own():
    env, losses = mlp_losses()
    td = env.reset()
    perturbed = td.clone()
    perturbed["agents", "observation"][:, 2] += torch.randn_like(
        perturbed["agents", "observation"][:, 2]
    )
    for name, loss in losses.items():
        value = loss.critic_network(td.clone())["agents", "state_value"]
        moved = (loss.critic_network(perturbed.clone())["agents", "state_value"] - value).abs()
        others = moved[:, [0, 1, 3]]
        assert moved[:, 2].min() > 0, name  # every critic sees its own agent
        if name == "mappo":
            assert others.min() > 0  # centralised: every value sees agent 2
        else:
            assert torch.equal(others, torch.zeros_like(others))  # IPPO: its own only
        # Both policies are decentralised: agent 2's observation moves only agent 2's logits.
        logits = loss.actor_network(td.clone())["agents", "logits"]
        moved = loss.actor_network(perturbed.clone())["agents", "logits"] - logits
        assert moved[:, 2].abs().min() > 0 and torch.equal(
            moved[:, [0, 1, 3]], torch.zeros_like(moved[:, [0, 1, 3]])
        )


def test_the_value_normaliser_moves_once_per_iteration_and_the_value_clip_stays_centred():
    """TorchRL's MAPPOLoss would update the normaliser in every loss call; here the loss calls
    leave it alone and ``update_value_norm`` moves it once. The value clip is centred on the
    critic's raw output at collection, so the first step after the (large) first update of
    the statistics clips no value."""
    env, losses = mlp_losses()
    for name, loss in losses.items():
        with torch.no_grad():
            data = env.rollout(30, loss.actor_network, break_when_any_done=False)
        loss.compute_advantage(data)
        norm = loss.value_norm
        before = {k: v.clone() for k, v in norm.state_dict().items()}
        loss.update_value_norm(data)
        after = {k: v.clone() for k, v in norm.state_dict().items()}
        assert not torch.equal(before["running_mean"], after["running_mean"]), name
        batch = data.select(*loss.training_keys).reshape(-1)
        out = loss(batch)
        out = loss(batch)  # twice: still the statistics of the one update
        assert all(torch.equal(after[k], v) for k, v in norm.state_dict().items()), name
        assert float(out["value_clip_fraction"]) == 0.0, name
        assert float(out["clip_fraction"]) == 0.0  # nothing updated: the ratios are 1


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["algo=mat", "algo.loss_critic_type=l1"], "Key 'loss_critic_type' not in 'MATConfig'"),
        (["algo=mappo", "algo.huber_delta=5"], "Key 'huber_delta' not in 'MAPPOConfig'"),
        (["algo=ippo", "model.n_embd=32"], "Key 'n_embd' not in 'MLPModelConfig'"),
    ],
)
def test_a_key_of_another_algorithm_is_refused_at_composition(overrides, message):
    with pytest.raises(ConfigCompositionException) as err:
        compose_config("experiment=smoke", *overrides)
    assert message in str(err.value.__cause__ or err.value)


@pytest.mark.slow
def test_an_algorithm_refuses_a_model_it_does_not_build(tmp_path):
    cfg = compose_config("experiment=smoke", "algo=mat", "model=mlp")
    with pytest.raises(ValueError, match="algo=mat builds model=mat, got model=mlp"):
        train(cfg, tmp_path / "run")


@pytest.mark.slow
def test_a_run_resumes_only_with_its_own_algorithm(tmp_path):
    run_dir = tmp_path / "run"
    train(
        compose_config(
            "experiment=smoke", "experiment.eval_episodes=0", "experiment.progress=false"
        ),
        run_dir,
    )
    cfg = compose_config(
        "experiment=smoke", "algo=mappo", f"resume={run_dir}", "experiment.iterations=4"
    )
    with pytest.raises(
        ValueError, match=r"cannot resume checkpoint .*, a run of algo=mat, with algo=mappo"
    ):
        train(cfg, run_dir)


def test_every_registered_algorithm_has_its_schema_and_yaml_and_composes_with_every_experiment():
    repo = ConfigStore.instance().repo
    for name, schema in ALGORITHMS.items():
        assert repo["algo"][f"{name}_schema.yaml"].node._metadata.object_type is schema
        assert (Path(CONF_DIR) / "algo" / f"{name}.yaml").is_file()
        for experiment in ("smoke", "quick", "paper", "paper_mpe"):
            cfg = compose_config(f"experiment={experiment}", f"algo={name}")
            assert type(cfg.algo) is schema and isinstance(cfg.model, schema.model_type)
    # The update schedule is shared: only each algorithm's own keys differ from MAT's.
    mat, mappo = compose_config("algo=mat").algo, compose_config("algo=mappo").algo
    shared = ("gamma", "lmbda", "epochs", "minibatches", "value_norm", "value_norm_beta")
    assert all(getattr(mat, k) == getattr(mappo, k) for k in shared)
    assert (mappo.clip_epsilon, mat.clip_epsilon) == (0.2, 0.05)
    assert isinstance(mappo, MAPPOConfig)


@pytest.mark.parametrize("name", sorted(ALGORITHMS))
def test_every_algorithms_loss_keeps_the_loops_contract(name):
    """The loop calls every loss through :class:`PPOLoss` only: a registered algorithm's loss
    has its members with their signatures, and one update through them on a real rollout
    writes the advantage, moves the value normaliser once and trains on the declared keys."""
    algo = ALGORITHMS[name](epochs=1)
    model = algo.model_type()
    if hasattr(model, "n_embd"):
        model.n_embd = 16
    env = make_env(EnvConfig(n_uavs=3, max_steps=8), algo, model, num_envs=4, device=CPU, seed=0)
    loss = make_loss(algo, model, obs_dim=env.base_env.obs_dim, n_agents=3, device=CPU)
    assert isinstance(loss, PPOLoss)
    for member in ("compute_advantage", "update_value_norm"):
        params = list(inspect.signature(getattr(loss, member)).parameters)
        expected = inspect.signature(getattr(PPOLoss, member)).parameters
        assert params[: len(expected) - 1] == [p for p in expected if p != "self"], member
    with torch.no_grad():  # as the collector rolls out
        data = env.rollout(8, loss.actor_network, break_when_any_done=False)
    loss.compute_advantage(data, normalize=True)
    assert data.get("advantage").shape == (4, 8, 3, 1)
    assert all(key in data.keys(True) for key in loss.training_keys)
    before = [p.detach().clone() for p in loss.parameters()]
    optimizer = torch.optim.Adam(loss.parameters(), lr=1e-3)
    update = ppo_update(
        data, loss, make_gradient(loss, algo, CPU), optimizer, make_buffer(32, 1, CPU), algo
    )
    assert all(math.isfinite(v) for v in update.values())
    assert any(not torch.equal(a, b) for a, b in zip(before, loss.parameters(), strict=True))


def test_an_algorithm_declares_the_env_transforms_it_needs():
    """MAT with a random decoding order gets its order transform from its own config, and the
    checkpoint saves that transform's generator without knowing what it is; the others ask
    the env for nothing."""
    mat, model = ALGORITHMS["mat"](), MATModelConfig(random_order=True)
    (order,) = mat.env_transforms(model, n_agents=3, seed=4)
    assert isinstance(order, RandomAgentOrder) and isinstance(order, CarriesGenerator)
    assert mat.env_transforms(MATModelConfig(random_order=False), n_agents=3, seed=4) == []
    for name in ("mappo", "ippo"):
        assert ALGORITHMS[name]().env_transforms(MLPModelConfig(), n_agents=3, seed=4) == []
    env = make_env(EnvConfig(n_uavs=3), mat, model, num_envs=2, device=CPU, seed=4)
    env.reset()
    loss = make_loss(mat, model, obs_dim=env.base_env.obs_dim, n_agents=3, device=CPU)
    state = TrainingState(loss, torch.optim.Adam(loss.parameters()), env, compose_config())
    saved = state.state_dict()["rng"]
    assert torch.equal(saved[RandomAgentOrder.rng_key], env.transform[-1].get_rng_state())


def test_the_swarm_recipe_is_mat_made_shallower_beside_a_critic_of_its_own():
    """model=mat_swarm (issue 28's recipe for paper_mpe) is model=mat with attention-only
    blocks, one-Linear heads and the centralised MLP critic; every other key is MAT's
    default, so the attention across UAVs and the autoregressive decoder stay."""
    from uav_marl.builders import make_loss
    from uav_marl.modules import SeparateCritic

    recipe = compose_config("experiment=paper_mpe", "model=mat_swarm")
    plain = compose_config("experiment=paper_mpe")
    changed = {
        key for key in vars(plain.model) if getattr(recipe.model, key) != getattr(plain.model, key)
    }
    assert changed == {"block_mlp", "head_hidden", "critic"}
    assert recipe.model.autoregressive and recipe.model.encoder_attention
    loss = make_loss(recipe.algo, recipe.model, obs_dim=36, n_agents=6, device="cpu")
    mat = loss.actor_network.transformer
    assert mat.encoder_blocks[0].mlp is None and mat.decoder_blocks[0].mlp is None
    assert len(mat.logit_head) == 1 and mat.value_head is None
    assert isinstance(loss.critic_network, SeparateCritic)
