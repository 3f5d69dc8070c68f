"""Every checkpoint format main has written loads, evaluates and resumes with today's code."""

import shutil
from pathlib import Path

import pytest
import torch

from tests.helpers import compose_config
from uav_marl.evaluation import run_episodes
from uav_marl.training.checkpoint import (
    FORMAT_VERSION,
    load_checkpoint,
    load_policy,
    save_checkpoint,
    upgrade_checkpoint,
)
from uav_marl.training.loop import train

OLD = sorted((Path(__file__).resolve().parents[1] / "data" / "checkpoints").glob("*.pt"))


def test_there_is_a_checkpoint_of_every_earlier_format():
    versions = {torch.load(f, weights_only=False).get("format_version", 1) for f in OLD}
    assert versions == set(range(1, FORMAT_VERSION))


@pytest.mark.parametrize("file", OLD, ids=lambda f: f.stem)
def test_old_checkpoint_loads_in_the_current_format_and_acts(file):
    raw = torch.load(file, weights_only=False)
    checkpoint = load_checkpoint(file)
    assert checkpoint["format_version"] == FORMAT_VERSION and "run_dir" not in checkpoint
    assert checkpoint["iteration"] == raw["iteration"]
    # Format 1 had no value_norm_beta: its normaliser decayed with PopArtValueNorm's 0.99999.
    beta = (
        0.99999 if raw.get("format_version", 1) == 1 else raw["config"]["algo"]["value_norm_beta"]
    )
    assert checkpoint["config"]["algo"]["value_norm_beta"] == beta
    # Formats 1 and 2 were MAT's alone ("ppo"), its transformer saved apart from the loss.
    assert checkpoint["config"]["algo"]["name"] == "mat" and "transformer" not in checkpoint
    actor, cfg = load_policy(checkpoint, torch.device("cpu"))
    assert cfg.algo.value_norm_beta == beta and not cfg.env.shared_reward
    for key, value in raw["transformer"].items():
        assert torch.equal(actor.transformer.state_dict()[key], value)
    metrics, _ = run_episodes(actor, cfg, episodes=2, seed=3, device=torch.device("cpu"))
    assert metrics["episode_reward_mean"] < 0 and 0 <= metrics["coverage_final"] <= 1


@pytest.mark.slow
@pytest.mark.parametrize("file", OLD, ids=lambda f: f.stem)
def test_old_checkpoint_resumes(file, tmp_path):
    run_dir = tmp_path / "run"
    (run_dir / "checkpoints").mkdir(parents=True)
    shutil.copy(file, run_dir / "checkpoints" / "checkpoint.pt")
    raw = torch.load(file, weights_only=False)
    start = raw["iteration"]
    cfg = compose_config(
        "experiment=smoke",
        f"model.n_embd={raw['config']['model']['n_embd']}",  # smoke's size when it was written
        f"resume={run_dir}",
        f"experiment.iterations={start + 1}",
        "experiment.progress=false",
        "experiment.eval_episodes=0",
    )
    train(cfg, run_dir)
    resumed = load_checkpoint(run_dir)
    assert resumed["iteration"] == start + 1
    assert (
        torch.load(run_dir / "checkpoints" / "checkpoint.pt", weights_only=False)["format_version"]
        == FORMAT_VERSION
    )


def test_save_stamps_the_current_format(tmp_path):
    path = save_checkpoint(tmp_path / "c.pt", {"iteration": 1})
    assert torch.load(path, weights_only=False)["format_version"] == FORMAT_VERSION


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ({"iteration": 1}, "is not a uav-marl checkpoint: no transformer"),
        ([1, 2, 3], "is not a uav-marl checkpoint"),
        ("newer", "has format_version 99; this uav-marl reads 1..3"),
    ],
)
def test_files_that_are_not_checkpoints_of_a_known_format_are_named(content, message, tmp_path):
    if content == "newer":
        content = {**load_checkpoint(OLD[0]), "format_version": 99}
    path = tmp_path / "bad.pt"
    torch.save(content, path)
    with pytest.raises(ValueError, match=message) as err:
        load_checkpoint(path)
    assert str(path) in str(err.value)


def test_a_truncated_checkpoint_is_named(tmp_path):
    path = tmp_path / "cut.pt"
    path.write_bytes(OLD[0].read_bytes()[:1000])
    with pytest.raises(ValueError, match=r"cannot read checkpoint .*cut\.pt"):
        load_checkpoint(path)


def test_upgrade_leaves_current_checkpoints_alone():
    current = load_checkpoint(OLD[0])
    assert upgrade_checkpoint(current) == current
