"""Growing the swarm (issue 49, item 5): a size-free student (model.encoder=entity with the
pointer slot head) trained on the paper's 6 UAVs and 2 landmarks flies 12 UAVs and 4
landmarks with the same weights (``load_policy(..., n_uavs=, n_landmarks=)``,
``uav-marl-eval +overrides.n_uavs=12``), and starts a fine-tuning run there
(``experiment.init_policy``); a policy tied to its swarm is refused by name, and so is a
pure-RL label on a run that starts from a taught policy."""

import json

import pytest
import torch

from tests.helpers import SMALL, compose_config, run, trained_run
from uav_marl.builders import make_env
from uav_marl.evaluation.rollout import run_episodes
from uav_marl.modules import PointerSlotHead, find_slot_head
from uav_marl.training.checkpoint import (
    build_loss,
    load_checkpoint,
    load_policy,
    start_from_policy,
)

pytestmark = pytest.mark.slow  # every test here trains or evaluates in a subprocess
CPU = torch.device("cpu")
SIZE_FREE = ("model=mat_swarm", "model.encoder=entity", "model.slot_head=pointer",
             "model.slot_max_chain=6", "model.slot_cells=32", "model.slot_depth=1")  # fmt: skip
TINY_WARM_START = ("warm_start.teacher_frames=320", "warm_start.rounds=1",
                   "warm_start.round_frames=160", "warm_start.critic_rounds=0",
                   "warm_start.steps=3", "warm_start.minibatch=64",
                   "warm_start.eval_episodes=0", "warm_start.slot_steps=5",
                   "warm_start.slot_batch=16")  # fmt: skip


@pytest.fixture(scope="module")
def student(tmp_path_factory):
    """A tiny size-free student of experiment=mission_taught on the paper's swarm."""
    return trained_run(
        tmp_path_factory, "student", "experiment=mission_taught", *SIZE_FREE, *SMALL,
        *TINY_WARM_START,
    )  # fmt: skip


def actor_state(policy_or_loss) -> dict[str, torch.Tensor]:
    module = getattr(policy_or_loss, "actor_network", policy_or_loss)
    return {k: v for k, v in module.state_dict().items()}


def test_the_same_weights_fly_twelve_uavs_and_four_landmarks(student):
    """load_policy on 12 UAVs and 4 landmarks: every weight is the checkpoint's, the slot head
    reads the 12-UAV observation, and the policy flies episodes of that swarm."""
    checkpoint = load_checkpoint(student)
    small, _ = load_policy(checkpoint, CPU)
    grown, cfg = load_policy(checkpoint, CPU, n_uavs=12, n_landmarks=4)
    assert (cfg.env.n_uavs, cfg.env.n_landmarks) == (12, 4)
    same = actor_state(small)
    for key, value in actor_state(grown).items():
        assert torch.equal(value, same[key]), key
    head = find_slot_head(grown)
    assert isinstance(head, PointerSlotHead) and head.n_agents == 12
    metrics, _ = run_episodes(grown, cfg, episodes=2, seed=3, device=CPU)
    assert 0.0 <= metrics["coverage_final"] <= 1.0


def test_uav_marl_eval_runs_it_on_the_grown_swarm(student, tmp_path):
    """uav-marl-eval +overrides.n_uavs=12 +overrides.n_landmarks=4 evaluates the checkpoint on
    the grown swarm against the relay there."""
    out = tmp_path / "eval"
    run(
        "uav_marl.cli.evaluate", f"checkpoint={student}", "episodes=2", "+overrides.n_uavs=12",
        "+overrides.n_landmarks=4", "+overrides.max_steps=20", "figures=false",
        f"hydra.run.dir={out}", "write_to_run=false",
    )  # fmt: skip
    found = list(out.rglob("eval_metrics.json"))
    metrics = json.loads(found[0].read_text())
    assert metrics["swarm"] == {"n_uavs": 12, "n_landmarks": 4}
    assert len(metrics["per_episode/landmark_position"][0]) == 4


def test_a_policy_tied_to_its_swarm_is_refused_by_name(tmp_path_factory):
    """A flat-encoder policy cannot run on another swarm: the error names model.encoder."""
    flat = trained_run(
        tmp_path_factory, "flat", "experiment=mission_taught", "model=mat_swarm", *SMALL,
        *TINY_WARM_START,
    )  # fmt: skip
    with pytest.raises(ValueError, match="model.encoder=flat"):
        load_policy(load_checkpoint(flat), CPU, n_uavs=12, n_landmarks=4)


def test_init_policy_starts_a_grown_run_from_the_students_weights(student):
    """experiment.init_policy on 12 UAVs / 4 landmarks loads the student's actor (the MLP
    critic, which reads every UAV, starts fresh there; on the same swarm it is loaded too)."""
    source = load_checkpoint(student)["loss"]
    for size, critic in [((12, 4), False), ((6, 2), True)]:
        cfg = compose_config(
            "experiment=mission_taught", *SIZE_FREE, f"env.n_uavs={size[0]}",
            f"env.n_landmarks={size[1]}", f"experiment.init_policy={student}",
        )  # fmt: skip
        swarm = make_env(cfg.env, num_envs=1, device=CPU, seed=0).base_env
        loss = build_loss(cfg, swarm.obs_dim, CPU, swarm)
        loaded = start_from_policy(loss, cfg, str(student))
        assert loaded["swarm"] == (6, 2) and loaded["critic"] is critic
        for key, value in loss.state_dict().items():
            if key.startswith("actor_network.") or (critic and key.startswith("critic_network.")):
                assert torch.equal(value, source[key]), key


def test_a_run_from_a_taught_policy_is_taught(student, tmp_path):
    """Starting a run without a teacher from a taught policy is refused (its label would read
    pure RL); with the relay's terms (no clone, no rounds) it trains on the grown swarm."""
    with pytest.raises(ValueError, match="taught"):
        cfg = compose_config(
            "experiment=mission", *SIZE_FREE[:2], f"experiment.init_policy={student}"
        )
        swarm = make_env(cfg.env, num_envs=1, device=CPU, seed=0).base_env
        start_from_policy(build_loss(cfg, swarm.obs_dim, CPU, swarm), cfg, str(student))
    run_dir = tmp_path / "grown"
    run(
        "uav_marl.cli.train", "experiment=mission_taught", *SIZE_FREE, *SMALL,
        "env.n_uavs=12", "env.n_landmarks=4", f"experiment.init_policy={student}",
        "warm_start.teacher_frames=0", "warm_start.rounds=0", "warm_start.critic_rounds=1",
        "warm_start.round_frames=160", "warm_start.steps=3", "warm_start.slot_steps=0",
        "warm_start.eval_episodes=0", f"hydra.run.dir={run_dir}",
    )  # fmt: skip
    log = (run_dir / "train.log").read_text()
    assert "experiment.init_policy" in log and "n=6, m=2" in log
    metrics = json.loads((run_dir / "eval_metrics.json").read_text())
    assert metrics["swarm"] == {"n_uavs": 12, "n_landmarks": 4}
    assert metrics["teacher"] == "relay"  # a taught run, whatever it started from
