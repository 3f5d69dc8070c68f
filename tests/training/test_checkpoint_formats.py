"""Every checkpoint format main has written loads, evaluates and resumes with today's code,
through the safe path (PyTorch's restricted unpickler): formats 1, 2 and 4 as they are, a
format-3 file (its carried TensorDict) after ``uav-marl-upgrade-checkpoint``; a file that would
run code is refused."""

import shutil
from pathlib import Path

import pytest
import torch

from tests.helpers import compose_config
from uav_marl.cli import upgrade_checkpoint as upgrade_cli
from uav_marl.evaluation import run_episodes
from uav_marl.training.checkpoint import (
    FORMAT_3_GLOBALS,
    FORMAT_VERSION,
    load_checkpoint,
    load_policy,
    read_checkpoint_file,
    save_checkpoint,
    upgrade_checkpoint,
    upgrade_checkpoint_file,
)
from uav_marl.training.loop import train

OLD = sorted((Path(__file__).resolve().parents[1] / "data" / "checkpoints").glob("*.pt"))
PLAIN = [f for f in OLD if not f.name.startswith("v3_")]  # formats 1 and 2: plain data
FORMAT_3 = [f for f in OLD if f.name.startswith("v3_")]  # a TensorDict inside


def raw_checkpoint(file: Path) -> dict:
    """An old file as it is, read with the restricted unpickler (format 3's TensorDict allowed)."""
    return read_checkpoint_file(file, allowed=FORMAT_3_GLOBALS)


def loadable_copy(file: Path, tmp_path: Path) -> Path:
    """A copy of an old checkpoint that :func:`load_checkpoint` reads: a format-3 file is
    upgraded first, as its users are told to."""
    copy = tmp_path / file.name
    shutil.copy(file, copy)
    if file in FORMAT_3:
        upgrade_checkpoint_file(copy)
    return copy


def test_there_is_a_checkpoint_of_every_earlier_format():
    versions = {raw_checkpoint(f).get("format_version", 1) for f in OLD}
    assert versions == set(range(1, FORMAT_VERSION))


def test_a_checkpoint_that_would_run_code_is_refused_and_runs_none(tmp_path):
    """A crafted pickle whose ``__reduce__`` writes a file: ``load_checkpoint`` (behind
    ``uav-marl-eval checkpoint=`` and ``resume=``), ``resume=auto``'s scan and the upgrade
    command refuse it, naming the file, and the file is never written."""
    target = tmp_path / "pwned.txt"

    class Payload:
        def __reduce__(self):
            return (Path.write_text, (target, "code ran"))

    path = tmp_path / "evil.pt"
    torch.save({**raw_checkpoint(PLAIN[0]), "format_version": 4, "extra": Payload()}, path)
    with pytest.raises(ValueError, match=r"refusing to load checkpoint .*evil\.pt.*asks for"):
        load_checkpoint(path)
    with pytest.raises(ValueError, match=r"refusing to load checkpoint .*evil\.pt"):
        upgrade_checkpoint_file(path)
    from uav_marl.training.resume import checkpoint_iteration

    with pytest.raises(ValueError, match=r"refusing to load checkpoint .*evil\.pt"):
        checkpoint_iteration(path)
    with pytest.raises(SystemExit) as exit_code:
        upgrade_cli.main([str(path)])
    assert exit_code.value.code == 2
    assert not target.exists()


@pytest.mark.parametrize("file", FORMAT_3, ids=lambda f: f.stem)
def test_a_format_3_checkpoint_is_upgraded_explicitly(file, tmp_path, capsys):
    copy = tmp_path / "checkpoint.pt"
    shutil.copy(file, copy)
    with pytest.raises(ValueError, match=r"uav-marl-upgrade-checkpoint .*checkpoint\.pt"):
        load_checkpoint(copy)
    upgrade_cli.main([str(copy)])
    assert "format 4" in capsys.readouterr().out
    assert (tmp_path / "checkpoint.pt.bak").read_bytes() == file.read_bytes()
    safe = torch.load(copy, weights_only=True)  # no allow-list needed any more
    raw = raw_checkpoint(file)
    assert safe["format_version"] == FORMAT_VERSION and safe["iteration"] == raw["iteration"]
    carried, before = safe["carried"]["next"], raw["carried"]["next"]
    assert isinstance(carried, dict)
    rebuilt = type(before).from_dict(carried, batch_size=before.batch_size)
    assert set(rebuilt.keys(True, True)) == set(before.keys(True, True))
    for key in before.keys(True, True):
        assert torch.equal(rebuilt.get(key), before.get(key)), key
    for key, value in raw["loss"].items():
        assert torch.equal(safe["loss"][key], value)
    out = tmp_path / "elsewhere.pt"  # --out: the input stays as it is
    upgrade_cli.main([str(file), "--out", str(out)])
    assert load_checkpoint(out)["iteration"] == raw["iteration"]
    actor, cfg = load_policy(load_checkpoint(copy), torch.device("cpu"))  # and it acts
    metrics, _ = run_episodes(actor, cfg, episodes=2, seed=3, device=torch.device("cpu"))
    assert metrics["episode_reward_mean"] < 0 and 0 <= metrics["coverage_final"] <= 1


@pytest.mark.parametrize("file", PLAIN, ids=lambda f: f.stem)
def test_old_checkpoint_loads_in_the_current_format_and_acts(file):
    raw = raw_checkpoint(file)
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
    shutil.copy(loadable_copy(file, tmp_path), run_dir / "checkpoints" / "checkpoint.pt")
    raw = raw_checkpoint(file)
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
    written = torch.load(run_dir / "checkpoints" / "checkpoint.pt", weights_only=True)
    assert written["format_version"] == FORMAT_VERSION


def test_save_stamps_the_current_format(tmp_path):
    path = save_checkpoint(tmp_path / "c.pt", {"iteration": 1})
    assert torch.load(path, weights_only=True)["format_version"] == FORMAT_VERSION


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ({"iteration": 1}, "is not a uav-marl checkpoint: no transformer"),
        ([1, 2, 3], "is not a uav-marl checkpoint"),
        ("newer", "has format_version 99; this uav-marl reads 1..4"),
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


def test_the_collectors_carried_state_has_one_accessor():
    """``collector_carrier`` reads TorchRL's private ``Collector._carrier`` (the TensorDict it
    steps next); none once shut down; a collector without that API fails naming TorchRL's
    version instead of resuming on fresh episodes without a word."""
    import torchrl
    from torchrl.collectors import Collector

    from uav_marl.builders import make_env
    from uav_marl.config import EnvConfig
    from uav_marl.envs import RandomPolicy
    from uav_marl.training.checkpoint import collector_carrier

    env = make_env(EnvConfig(n_uavs=2, n_landmarks=1), num_envs=2, device="cpu", seed=0)
    collector = Collector(
        env, RandomPolicy(env), frames_per_batch=4, total_frames=8,
        auto_register_policy_transforms=False,
    )  # fmt: skip
    carrier = collector_carrier(collector)
    assert carrier is collector._carrier and carrier.batch_size == (2,)
    collector.shutdown()
    assert collector_carrier(collector) is None and collector_carrier(None) is None

    class Renamed:  # a TorchRL that keeps it elsewhere
        _rollout_state = None

    with pytest.raises(RuntimeError, match=rf"torchrl {torchrl.__version__}.*_carrier"):
        collector_carrier(Renamed())


SHIPPED = sorted(
    p
    for folder in ("pretrained", "docs")
    for p in (Path(__file__).resolve().parents[2] / folder).rglob("checkpoint.pt")
)


@pytest.mark.parametrize(
    "file",
    SHIPPED,
    ids=lambda f: f.parents[1].name if f.parent.name == "checkpoints" else f.parent.name,
)
def test_every_checkpoint_shipped_beside_the_docs_loads_safely_and_acts(file):
    """``pretrained/`` and the results' run folders under ``docs/`` hold only the safe
    format: plain ``weights_only=True`` opens each, and its policy acts."""
    assert torch.load(file, weights_only=True)["format_version"] == FORMAT_VERSION
    actor, cfg = load_policy(load_checkpoint(file), torch.device("cpu"))
    metrics, _ = run_episodes(actor, cfg, episodes=2, seed=3, device=torch.device("cpu"))
    assert 0 <= metrics["coverage_final"] <= 1 and metrics["episodes"] == 2
