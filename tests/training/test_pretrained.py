"""The shipped paper-swarm policies: ``pretrained/paper_mpe`` (MAT's recipe ``model=mat_swarm``,
pure RL), ``pretrained/paper_mpe_mat_taught`` (the same, taught by the relay),
``pretrained/paper_mpe_taught`` (MAPPO 2 x 128, taught) and the 2-hour run of MAT's preset
that ``pretrained/paper_mpe`` was until issue 28 (``docs/mat_paper_mpe/mat_2h_preset``, which
the docs' tables were measured on), ``pretrained/mission_slots`` (MAT on the mission, taught by
the relay and observing its slots, issue 42), ``pretrained/mission`` (MAT on the mission,
taught, on the paper's own observation, issue 49) and ``pretrained/paper3d_slots`` (MAT on the
paper's swarm in the air, taught by the air relay and observing its slots, issue 51): each is
the paper's swarm, loads, and its
greedy evaluation reproduces the figures shipped beside it; the taught ones say so."""

import json
import shutil
from pathlib import Path

import pytest
import torch

from uav_marl.analysis.plotting import read_scalar
from uav_marl.evaluation import run_episodes
from uav_marl.training.checkpoint import FORMAT_VERSION, load_checkpoint, load_policy

ROOT = Path(__file__).resolve().parents[2]
# name: (folder, its teacher or None for pure RL)
SHIPPED = {
    "paper_mpe": (ROOT / "pretrained" / "paper_mpe", None),
    "paper_mpe_mat_taught": (ROOT / "pretrained" / "paper_mpe_mat_taught", "relay"),
    "paper_mpe_taught": (ROOT / "pretrained" / "paper_mpe_taught", "relay"),
    "mat_2h_preset": (ROOT / "docs" / "mat_paper_mpe" / "mat_2h_preset", None),
    "mission_slots": (ROOT / "pretrained" / "mission_slots", "relay"),
    "mission": (ROOT / "pretrained" / "mission", "relay"),
    "paper3d_slots": (ROOT / "pretrained" / "paper3d_slots", "relay"),
    "paper3d": (ROOT / "pretrained" / "paper3d", "relay"),
}


@pytest.fixture(scope="module", params=sorted(SHIPPED))
def shipped(request):
    folder, teacher = SHIPPED[request.param]
    checkpoint = load_checkpoint(folder)
    actor, cfg = load_policy(checkpoint, torch.device("cpu"))
    metrics = json.loads((folder / "eval_metrics.json").read_text())
    return checkpoint, actor, cfg, metrics, folder, teacher


def test_it_is_the_paper_swarm_with_table_two_weights(shipped):
    checkpoint, _, cfg, _, folder, _ = shipped
    assert checkpoint["format_version"] == FORMAT_VERSION
    # Shipped in the safe format: plain PyTorch opens it with the restricted unpickler.
    assert torch.load(folder / "checkpoint.pt", weights_only=True)["format_version"] == 4
    env = cfg.env
    assert (env.n_uavs, env.n_landmarks, env.l_wave, env.limit) == (6, 2, 5.0, 13.0)
    assert (env.accel, env.velocity_decay, env.dt, env.max_steps) == (5.0, 0.75, 0.1, 100)
    assert (env.w_landmark, env.w_separation, env.w_connectivity, env.w_base) == (
        1.0,
        1.0,
        None,  # limit (n + 1) / 2
        None,  # L_wave
    )


def test_greedy_evaluation_on_eight_episodes_reproduces_the_shipped_figures(shipped):
    _, actor, cfg, shipped_metrics, *_ = shipped
    metrics, _ = run_episodes(
        actor, cfg, episodes=8, seed=shipped_metrics["seed"], device=torch.device("cpu")
    )
    for key in ("team_return", "coverage_final", "connected_rate"):
        ours = metrics[f"per_episode/{key}"]
        theirs = shipped_metrics[f"per_episode/{key}"][:8]
        assert ours == pytest.approx(theirs, rel=1e-4, abs=1e-3), key
    assert shipped_metrics["policy"] == "checkpoint"
    assert shipped_metrics["episodes"] == len(shipped_metrics["per_episode/team_return"])


def test_the_mission_policy_is_mat_on_the_mission_observing_the_relays_slots():
    """``pretrained/mission_slots``: MAT (``model=mat_swarm``) on ``experiment=mission_slots`` (R_v
    at 3000, the relay's slot in the observation), 45 minutes of training, and on its 64
    held-out episodes it covers what the relay covers with every UAV connected."""
    folder, _ = SHIPPED["mission_slots"]
    checkpoint = load_checkpoint(folder)
    _, cfg = load_policy(checkpoint, torch.device("cpu"))
    assert cfg.algo.name == "mat" and cfg.model.critic == "mlp"
    assert cfg.env.w_visit == 3000.0 and cfg.env.relay_slot_feature
    assert cfg.experiment.time_budget_s == 2700 <= checkpoint["elapsed_s"] < 2700 + 60
    metrics = json.loads((folder / "eval_metrics.json").read_text())
    assert metrics["episodes"] == 64 and metrics["coverage_final"] >= 0.85
    assert metrics["connected_rate"] >= 0.95


def test_the_logs_cover_every_iteration_so_the_figures_can_be_redrawn(shipped):
    checkpoint, *_, folder, _ = shipped
    steps, values = read_scalar(folder, "train/episode_reward_mean")
    assert steps.tolist() == list(range(1, checkpoint["iteration"] + 1))
    assert bool(torch.isfinite(torch.as_tensor(values)).all())


def test_the_taught_policies_say_they_were_taught_and_the_pure_rl_ones_do_not(shipped):
    checkpoint, _, cfg, metrics, folder, teacher = shipped
    if teacher is None:
        assert cfg.warm_start.teacher is None and metrics.get("teacher") is None
        assert checkpoint.get("warm_start") is None and not metrics.get("teacher_coeff")
        return
    assert checkpoint["warm_start"]["teacher"] == teacher == metrics["teacher"]
    assert cfg.warm_start.teacher == teacher and metrics["teacher_coeff"] > 0
    # A policy that reads the relay's slots says so too (issue 42's pretrained/mission_slots).
    assert metrics.get("relay_slot_feature", False) == cfg.env.relay_slot_feature
    summary = json.loads((folder / "warm_start.json").read_text())
    assert metrics["warm_start"]["frames"] == summary["frames"] == checkpoint["warm_start_frames"]


def test_the_mission_policy_is_mat_on_the_papers_own_observation_with_a_slot_head():
    """``pretrained/mission`` (issue 49): MAT (``model=mat_swarm``) on
    ``experiment=mission_taught``, taught by the relay, reading the paper's observation alone
    (36 features, no relay slot; its slot head works the slot out), 45 minutes of training; on
    its 64 held-out episodes it flies the mission, below the relay."""
    folder, _ = SHIPPED["mission"]
    checkpoint = load_checkpoint(folder)
    policy, cfg = load_policy(checkpoint, torch.device("cpu"))
    assert cfg.algo.name == "mat" and cfg.model.critic == "mlp"
    assert cfg.model.slot_head == "choice" and not cfg.env.relay_slot_feature
    assert list(policy.in_keys) == [("agents", "observation")] and checkpoint["obs_dim"] == 36
    assert cfg.env.w_visit == 3000.0 and cfg.warm_start.teacher == "relay"
    assert cfg.experiment.time_budget_s == 2700 <= checkpoint["elapsed_s"] < 2700 + 60
    metrics = json.loads((folder / "eval_metrics.json").read_text())
    assert metrics["episodes"] == 64 and "relay_slot_feature" not in metrics
    # Shipped at 0.898 / 0.943 (the relay's term held, seed 1): the mission on the paper's
    # observation, just below the relay's 0.906 / 1.00 (issue 49's connected >= 0.95 not met).
    assert cfg.algo.teacher_decay == 1.0
    assert metrics["coverage_final"] >= 0.85 and metrics["connected_rate"] >= 0.9


def test_the_air_policy_on_the_papers_observation_works_out_the_air_relays_tree():
    """``pretrained/paper3d`` (issue 51 item 3): MAT (``model=mat_swarm``) on
    ``experiment=paper3d_taught``, taught by the air relay, reading the paper's observation
    alone in the air (50 features; its AirSlotHead works out each UAV's place in the relay's
    tree), 45 minutes; on its 64 held-out episodes it flies the mission in the air."""
    from uav_marl.modules import AirSlotHead, find_slot_head

    folder, _ = SHIPPED["paper3d"]
    checkpoint = load_checkpoint(folder)
    policy, cfg = load_policy(checkpoint, torch.device("cpu"))
    assert cfg.algo.name == "mat" and cfg.model.critic == "mlp" and cfg.env.dims == 3
    assert cfg.model.slot_head == "choice" and not cfg.env.relay_slot_feature
    assert isinstance(find_slot_head(policy), AirSlotHead)
    assert list(policy.in_keys) == [("agents", "observation")] and checkpoint["obs_dim"] == 50
    assert cfg.warm_start.teacher == "relay" and cfg.algo.teacher_decay == 1.0
    assert cfg.experiment.time_budget_s == 2700 <= checkpoint["elapsed_s"] < 2700 + 60
    metrics = json.loads((folder / "eval_metrics.json").read_text())
    assert metrics["episodes"] == 64 and "relay_slot_feature" not in metrics
    # Taught by the air relay at spacing 0.85 (a margin for the student's slot errors), held
    # out: issue 51's target for a learned MAT on paper3d, coverage >= 0.75, connected >= 0.95.
    assert cfg.warm_start.teacher_kwargs == {"spacing": 0.85}
    assert metrics["coverage_final"] >= 0.75 and metrics["connected_rate"] >= 0.95


@pytest.mark.parametrize("name", ["paper_mpe", "paper_mpe_mat_taught"])
def test_the_shipped_mat_policies_are_the_recipe(name):
    """``pretrained/paper_mpe`` and ``_mat_taught`` are MAT with ``model=mat_swarm``'s network
    (attention-only blocks, one-Linear heads, a centralised MLP critic of its own), trained on
    the 60-minute budget of issue 28."""
    folder, _ = SHIPPED[name]
    checkpoint = load_checkpoint(folder)
    _, cfg = load_policy(checkpoint, torch.device("cpu"))
    assert cfg.algo.name == "mat"
    assert (cfg.model.block_mlp, cfg.model.head_hidden, cfg.model.critic) == (False, False, "mlp")
    assert cfg.experiment.time_budget_s == 3600
    assert 3600 <= checkpoint["elapsed_s"] < 3600 + 60


RESUME = {
    "paper_mpe": ["experiment=paper_mpe", "model=mat_swarm"],
    "paper_mpe_mat_taught": ["experiment=paper_mpe_taught", "model=mat_swarm"],
    "paper_mpe_taught": ["experiment=paper_mpe_taught", "algo=mappo", "model.num_cells=128"],
    "mission_slots": ["experiment=mission_slots", "model=mat_swarm"],
    "mission": [
        "experiment=mission_taught",
        "model=mat_swarm",
        "warm_start=relay_short",
        "algo.teacher_decay=1.0",
    ],
    # The preset has a slot head now; off, its sizes (256 x 3 there, 128 x 2 saved) do not
    # stop the resume.
    "paper3d": [
        "experiment=paper3d_taught",
        "model=mat_swarm",
        "warm_start=relay_short",
        "+warm_start.teacher_kwargs.spacing=0.85",
    ],
    "paper3d_slots": [
        "experiment=paper3d_taught",
        "model=mat_swarm",
        "warm_start=relay_short",
        "model.slot_head=none",
        "env.relay_slot_feature=true",
    ],
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(RESUME))
def test_a_shipped_checkpoint_resumes_through_the_safe_path(name, tmp_path):
    """The README's "continue it": the shipped file (format 4) resumes one more iteration and
    writes a checkpoint that plain ``torch.load(..., weights_only=True)`` opens."""
    from tests.helpers import run

    run_dir = tmp_path / name
    (run_dir / "checkpoints").mkdir(parents=True)
    shutil.copy(SHIPPED[name][0] / "checkpoint.pt", run_dir / "checkpoints" / "checkpoint.pt")
    start = load_checkpoint(run_dir)["iteration"]
    run(
        "uav_marl.cli.train", *RESUME[name], f"resume={run_dir}",
        f"experiment.iterations={start + 1}", "experiment.eval_episodes=0",
        "experiment.eval_every=0", "experiment.figures=false", "experiment.progress=false",
        f"hydra.run.dir={run_dir}",
    )  # fmt: skip
    written = torch.load(run_dir / "checkpoints" / "checkpoint.pt", weights_only=True)
    assert written["iteration"] == start + 1 and written["format_version"] == FORMAT_VERSION


def test_the_air_policy_is_mat_in_the_air_taught_by_the_air_relay_observing_its_slots():
    """``pretrained/paper3d_slots`` (issue 51): MAT (``model=mat_swarm``) on
    ``experiment=paper3d_taught`` with the relay's 3-D slot in its observation (a scripted
    input, labelled), 45 minutes; on its 64 held-out episodes it flies the air relay's
    mission (coverage >= 0.85, connected >= 0.95) at 7 actions in 3-D."""
    folder, _ = SHIPPED["paper3d_slots"]
    checkpoint = load_checkpoint(folder)
    _, cfg = load_policy(checkpoint, torch.device("cpu"))
    assert cfg.algo.name == "mat" and cfg.model.critic == "mlp"
    assert cfg.env.dims == 3 and cfg.env.link.name == "a2g" and cfg.env.relay_slot_feature
    assert checkpoint["obs_dim"] == 50 + 3  # the paper's observation in the air, the slot
    assert cfg.warm_start.teacher == "relay" and cfg.algo.teacher_decay == 1.0
    assert cfg.experiment.time_budget_s == 2700 <= checkpoint["elapsed_s"] < 2700 + 60
    metrics = json.loads((folder / "eval_metrics.json").read_text())
    assert metrics["episodes"] == 64 and metrics["relay_slot_feature"]
    assert metrics["coverage_final"] >= 0.85 and metrics["connected_rate"] >= 0.95
