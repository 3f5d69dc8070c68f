"""The shipped paper-swarm policies (``pretrained/paper_mpe``, pure RL, and
``pretrained/paper_mpe_taught``, taught by the relay): each is the paper's task, loads, and
its greedy evaluation reproduces the figures shipped beside it; the taught one says so."""

import json
import shutil
from pathlib import Path

import pytest
import torch

from uav_marl.analysis.plotting import read_scalar
from uav_marl.evaluation import run_episodes
from uav_marl.training.checkpoint import FORMAT_VERSION, load_checkpoint, load_policy

ROOT = Path(__file__).resolve().parents[2] / "pretrained"


@pytest.fixture(scope="module", params=["paper_mpe", "paper_mpe_taught"])
def shipped(request):
    folder = ROOT / request.param
    checkpoint = load_checkpoint(folder)
    actor, cfg = load_policy(checkpoint, torch.device("cpu"))
    metrics = json.loads((folder / "eval_metrics.json").read_text())
    return checkpoint, actor, cfg, metrics, folder


def test_it_is_the_paper_swarm_with_table_two_weights(shipped):
    checkpoint, _, cfg, _, folder = shipped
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
    _, actor, cfg, shipped_metrics, _ = shipped
    metrics, _ = run_episodes(
        actor, cfg, episodes=8, seed=shipped_metrics["seed"], device=torch.device("cpu")
    )
    for key in ("team_return", "coverage_final", "connected_rate"):
        ours = metrics[f"per_episode/{key}"]
        theirs = shipped_metrics[f"per_episode/{key}"][:8]
        assert ours == pytest.approx(theirs, rel=1e-4, abs=1e-3), key
    assert shipped_metrics["policy"] == "checkpoint"
    assert shipped_metrics["episodes"] == len(shipped_metrics["per_episode/team_return"])


def test_the_logs_cover_every_iteration_so_the_figures_can_be_redrawn(shipped):
    checkpoint, *_, folder = shipped
    steps, values = read_scalar(folder, "train/episode_reward_mean")
    assert steps.tolist() == list(range(1, checkpoint["iteration"] + 1))
    assert bool(torch.isfinite(torch.as_tensor(values)).all())


def test_the_taught_policy_says_it_was_taught_and_the_pure_rl_one_does_not(shipped):
    checkpoint, _, cfg, metrics, folder = shipped
    if folder.name == "paper_mpe":
        assert cfg.warm_start.teacher is None and metrics.get("teacher") is None
        return
    assert checkpoint["warm_start"]["teacher"] == "relay" == metrics["teacher"]
    assert cfg.warm_start.teacher == "relay" and metrics["teacher_coeff"] > 0
    summary = json.loads((folder / "warm_start.json").read_text())
    assert metrics["warm_start"]["frames"] == summary["frames"] == checkpoint["warm_start_frames"]


RESUME = {
    "paper_mpe": ["experiment=paper_mpe"],
    "paper_mpe_taught": ["experiment=paper_mpe_taught", "algo=mappo", "model.num_cells=128"],
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(RESUME))
def test_a_shipped_checkpoint_resumes_through_the_safe_path(name, tmp_path):
    """The README's "continue it": the shipped file (format 4) resumes one more iteration and
    writes a checkpoint that plain ``torch.load(..., weights_only=True)`` opens."""
    from tests.helpers import run

    run_dir = tmp_path / name
    (run_dir / "checkpoints").mkdir(parents=True)
    shutil.copy(ROOT / name / "checkpoint.pt", run_dir / "checkpoints" / "checkpoint.pt")
    start = load_checkpoint(run_dir)["iteration"]
    run(
        "uav_marl.cli.train", *RESUME[name], f"resume={run_dir}",
        f"experiment.iterations={start + 1}", "experiment.eval_episodes=0",
        "experiment.eval_every=0", "experiment.figures=false", "experiment.progress=false",
        f"hydra.run.dir={run_dir}",
    )  # fmt: skip
    written = torch.load(run_dir / "checkpoints" / "checkpoint.pt", weights_only=True)
    assert written["iteration"] == start + 1 and written["format_version"] == FORMAT_VERSION
