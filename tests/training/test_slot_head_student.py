"""The student on the paper's observation (issue 49, ``experiment=mission_taught``): its slot
head learns the relay's allocation at training time, and the policy reads nothing but the
paper's observation when it flies."""

import json

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

import uav_marl.envs.heuristics as heuristics
from tests.helpers import SMALL, compose_config
from uav_marl.builders import make_env, make_loss
from uav_marl.evaluation.rollout import run_episodes
from uav_marl.modules import AirSlotHead, SlotHead, find_slot_head
from uav_marl.objectives import TEACHER_SLOT_CLASS_KEY, TeacherRegularisedLoss
from uav_marl.training.checkpoint import load_checkpoint, load_policy
from uav_marl.training.teaching import check_warm_start, taught_by
from uav_marl.training.teaching.dagger import TeacherLabels
from uav_marl.training.teaching.fresh_states import fresh_states

CPU = torch.device("cpu")
OBSERVATION = ("agents", "observation")
TINY_WARM_START = ("warm_start.teacher_frames=320", "warm_start.rounds=1",
                   "warm_start.round_frames=160", "warm_start.critic_rounds=0",
                   "warm_start.steps=3", "warm_start.minibatch=64",
                   "warm_start.eval_episodes=2", "warm_start.slot_steps=5",
                   "warm_start.slot_batch=16")  # fmt: skip
MODELS = {"mat": ("model=mat_swarm",), "mappo": ("algo=mappo",)}
# The students on the paper's observation: in the plane (mission_taught, 36 features) and in
# the air (paper3d_taught, 50 features, the air relay's tree: issue 51).
STUDENTS = {
    "mat": ("mission_taught", "mat", SlotHead, 36),
    "mappo": ("mission_taught", "mappo", SlotHead, 36),
    "mat_in_the_air": ("paper3d_taught", "mat", AirSlotHead, 50),
}


def student(*overrides, preset="mission_taught"):
    """``(cfg, env, loss)`` of ``experiment=<preset>`` with ``overrides``."""
    cfg = compose_config(f"experiment={preset}", *overrides)
    env = make_env(cfg.env, cfg.algo, cfg.model, num_envs=8, device=CPU, seed=0)
    swarm = env.base_env
    loss = make_loss(
        cfg.algo, cfg.model, obs_dim=swarm.obs_dim, n_agents=6, device=CPU,
        n_landmarks=2, dims=swarm.dims, n_actions=swarm.n_actions, swarm=swarm,
    )  # fmt: skip
    return cfg, env, loss


@pytest.mark.parametrize("name", sorted(STUDENTS))
def test_the_students_policy_reads_the_papers_observation_alone(name, monkeypatch):
    """The policy's only input is the paper's observation (36 features in the plane, 50 in
    the air; no slot key): its greedy actions on a TensorDict holding the observation alone
    are those on the env's whole TensorDict, and it flies an evaluation with the relay's code
    broken."""
    preset, algo, head_class, obs_dim = STUDENTS[name]
    cfg, env, loss = student(*MODELS[algo], preset=preset)
    policy = loss.actor_network
    assert cfg.env.relay_slot_feature is False and env.base_env.obs_dim == obs_dim
    assert list(policy.in_keys) == [OBSERVATION]
    assert isinstance(find_slot_head(policy), head_class)
    with torch.no_grad():
        full = env.rollout(5, policy)  # the env's state keys beside the observation
    alone = full.select(OBSERVATION).clone()
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        a = policy(full.clone())["agents", "action"]
        b = policy(alone)["agents", "action"]
    assert torch.equal(a, b)

    def no_relay(*args, **kwargs):
        raise AssertionError("the relay was asked at run time")

    monkeypatch.setattr(heuristics, "relay_allocation", no_relay)
    monkeypatch.setattr(heuristics, "air_tree_allocation", no_relay)
    monkeypatch.setattr(heuristics.RelayPolicy, "forward", no_relay)
    metrics, _ = run_episodes(policy, cfg, episodes=2, seed=1, device=CPU)
    assert "coverage_final" in metrics


@pytest.mark.parametrize("name", sorted(STUDENTS))
def test_the_student_flies_through_the_gymnasium_and_pettingzoo_doors_without_the_relay(
    name, monkeypatch
):
    """The doors hand a user the paper's observation (numpy); the student acts on it alone,
    every relay function broken."""
    pytest.importorskip("pettingzoo")
    from uav_marl.builders import env_keywords
    from uav_marl.envs import UavSwarmGymEnv
    from uav_marl.envs.pettingzoo import parallel_env

    preset, algo, *_ = STUDENTS[name]
    cfg, _, loss = student(*MODELS[algo], preset=preset)
    policy = loss.actor_network

    def no_relay(*args, **kwargs):
        raise AssertionError("the relay was asked at run time")

    monkeypatch.setattr(heuristics, "relay_allocation", no_relay)
    monkeypatch.setattr(heuristics, "air_tree_allocation", no_relay)
    monkeypatch.setattr(heuristics, "relay_slots", no_relay)
    kwargs = {k: v for k, v in env_keywords(cfg.env).items() if k not in ("num_envs", "device")}

    def act(obs):  # [n, O] numpy -> [n] actions
        td = TensorDict({OBSERVATION: torch.as_tensor(obs).unsqueeze(0)}, batch_size=[1])
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            return policy(td)["agents", "action"][0].numpy()

    gym_env = UavSwarmGymEnv(**kwargs)
    obs, _ = gym_env.reset(seed=3)
    for _ in range(5):
        obs, *_ = gym_env.step(act(obs))
    par = parallel_env(**kwargs)
    obs, _ = par.reset(seed=3)
    for _ in range(5):
        actions = act(np.stack([obs[a] for a in par.agents]))
        obs, *_ = par.step(dict(zip(par.agents, actions.tolist(), strict=True)))
    assert len(obs) == cfg.env.n_uavs


def test_the_slot_head_term_is_the_heads_cross_entropy_to_the_relays_allocation():
    _, env, loss = student("algo=mappo")
    head = find_slot_head(loss.actor_network)
    with torch.no_grad():
        data = env.rollout(10, loss.actor_network)
    TeacherLabels("relay", env, slots=True)(data)
    objective = TeacherRegularisedLoss(loss, 0.0, slot_head=head, slot_coeff=2.0)
    loss.compute_advantage(data, normalize=False)
    out = objective(data.reshape(-1))
    logits = head.predict(data[OBSERVATION]).detach()
    expected = torch.nn.functional.cross_entropy(
        logits.flatten(0, -2), data[TEACHER_SLOT_CLASS_KEY].flatten()
    )
    assert float(out["loss_slot"].detach()) == pytest.approx(2.0 * float(expected), rel=1e-5)
    hit = (logits.argmax(-1) == data[TEACHER_SLOT_CLASS_KEY]).float().mean()
    assert float(out["slot_accuracy"]) == pytest.approx(float(hit))
    # algo.slot_fresh: the term averages the frames' with that of states of fresh layouts.
    label = TeacherLabels("relay", env, slots=True)
    drawn = fresh_states(label, 32, generator=torch.Generator().manual_seed(0))
    objective = TeacherRegularisedLoss(
        loss, 0.0, slot_head=head, slot_coeff=2.0, slot_fresh=lambda count: drawn[:count],
        slot_fresh_count=32,
    )  # fmt: skip
    fresh_logits = head.predict(drawn[OBSERVATION]).detach()
    fresh_term = torch.nn.functional.cross_entropy(
        fresh_logits.flatten(0, -2), drawn[TEACHER_SLOT_CLASS_KEY].flatten()
    )
    out = objective(data.reshape(-1))
    assert float(out["loss_slot"].detach()) == pytest.approx(float(expected + fresh_term), rel=1e-5)
    with pytest.raises(ValueError, match="slot_fresh"):
        TeacherRegularisedLoss(loss, 0.0, slot_head=head, slot_fresh=lambda c: drawn)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (("warm_start=none", "algo.teacher_coeff=0"), "model.slot_head=choice .* warm_start=relay"),
        (("env.agent_id=false",), "env.agent_id=true"),
        (("env.dims=3",), "in the air .* env/link=a2g"),
        (("model.slot_head=attention",), "model.slot_head must be one of"),
        (("env.dims=3", "env/link=a2g", "model.slot_head=pointer"), "must be 'choice'"),
        (("algo.slot_coeff=-1",), "algo.slot_coeff"),
        (("env.relay_slot_feature=true",), "env.relay_slot_feature=true .* choose one"),
        (("algo.slot_fresh=-1",), "algo.slot_fresh"),
        (("warm_start.slot_batch=0",), "warm_start.slot_batch"),
    ],
)
def test_a_slot_head_without_the_relay_or_its_tree_is_refused_by_name(overrides, message):
    cfg = compose_config("experiment=mission_taught", *overrides)
    with pytest.raises(ValueError, match=message):
        check_warm_start(cfg)


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("model.slot_head=coordinate", "in the air .* 'choice'"),
        ("model.slot_inputs=geometry", "in the air .* 'choice'"),
        ("env.link.activity=0.5", "env.link.activity=0"),
    ],
)
def test_a_slot_head_in_the_air_is_the_air_relays_choice_or_refused_by_name(override, message):
    cfg = compose_config("experiment=paper3d_taught", override)
    with pytest.raises(ValueError, match=message):
        check_warm_start(cfg)


def test_the_slot_presets_keep_their_labels():
    """mission_taught: taught on the paper's observation; mission_slots: taught, observing the
    relay's slots (a scripted input)."""
    taught, slots = (
        compose_config("experiment=mission_taught"),
        compose_config("experiment=mission_slots"),
    )
    assert taught.model.slot_head == "choice" and not taught.env.relay_slot_feature
    assert slots.model.slot_head == "none" and slots.env.relay_slot_feature
    assert taught_by(taught) == "taught by the relay"
    assert taught_by(slots) == "taught by the relay, observing the relay's slots"


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:score is NaN")  # 20-step episodes: the relay cannot pay
@pytest.mark.parametrize("algo", sorted(MODELS))
def test_the_taught_mission_smoke_trains_its_head_and_says_it_was_taught_everywhere(algo, tmp_path):
    """``experiment=mission_taught`` trains MAT and MAPPO with the head's term in PPO, is
    labelled taught (not observing the relay's slots) in train.log, the checkpoint,
    eval_metrics.json and the report, and its checkpoint's policy reads the paper's
    observation alone."""
    from tests.helpers import run
    from uav_marl.analysis.report import find_runs, table_rows

    run_dir = tmp_path / "run"
    run("uav_marl.cli.train", "experiment=mission_taught", *MODELS[algo], *SMALL,
        *TINY_WARM_START, f"hydra.run.dir={run_dir}")  # fmt: skip
    log = (run_dir / "train.log").read_text()
    assert "taught by the relay" in log and "observing the relay's slots" not in log
    assert "slot_accuracy" in log  # the warm start's held-out figures of the head
    assert "the policy reads the paper's observation alone" in log
    assert "states of fresh layouts" in log  # the head fitted on fresh layouts first
    checkpoint = load_checkpoint(run_dir)
    assert checkpoint["warm_start"]["teacher"] == "relay"
    assert checkpoint["warm_start"]["slot_head"] == "choice"
    assert checkpoint["obs_dim"] == 36  # the paper's observation
    policy, cfg = load_policy(checkpoint, CPU)
    assert list(policy.in_keys) == [OBSERVATION] and cfg.model.slot_head == "choice"
    slot_log = run_dir / "logs" / "scalars" / "loss" / "loss_slot.csv"
    assert len(slot_log.read_text().split()) == 3  # the head's term in every PPO iteration
    metrics = json.loads((run_dir / "eval_metrics.json").read_text())
    assert metrics["teacher"] == "relay" and "relay_slot_feature" not in metrics
    rows = table_rows(find_runs([run_dir]), reps=10)
    assert {r["teacher"] for r in rows if r["runs"] != "-"} == {"relay (taught)"}
