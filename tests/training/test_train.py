"""The Hydra entry points end to end: smoke training, resume, figures, evaluation, bad input."""

import json
import math
import signal
from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf
from PIL import Image

from tests.helpers import assert_image, compose_config, run, start, trained_run, wait_for
from uav_marl.analysis.plotting import read_scalar
from uav_marl.builders import make_loss
from uav_marl.evaluation import run_episodes
from uav_marl.training.checkpoint import load_checkpoint, load_policy
from uav_marl.training.loop import train


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory) -> Path:
    return trained_run(tmp_path_factory, "smoke", "experiment=smoke", "experiment.progress=false")


@pytest.mark.slow
def test_smoke_run_leaves_logs_checkpoint_and_figures(smoke_run):
    steps, reward = read_scalar(smoke_run, "train/episode_reward_mean")
    assert steps.tolist() == [1, 2, 3] and all(r < 0 for r in reward)
    for name in (
        "loss/loss_objective",
        "loss/loss_critic",
        "loss/entropy",
        "loss/clip_fraction",
        "train/connected_rate",
        "train/coverage_final",
        "train/n_flying_mean",
        "train/term_per_step/connectivity",
        "time/fps",
        "train/uav_5/episode_reward",
    ):
        assert len(read_scalar(smoke_run, name)[0]) == 3, name
    checkpoint = load_checkpoint(smoke_run)
    assert checkpoint["iteration"] == 3
    assert set(checkpoint) >= {"loss", "optimizer", "rng", "config", "obs_dim"}
    for fig in (
        "fig4_episode_reward.png",
        "fig5_individual_rewards.png",
        "fig6_snapshots.png",
        "training_metrics.png",
    ):
        assert_image(smoke_run / fig, "PNG")
    assert_image(smoke_run / "episode.gif", "GIF")
    with Image.open(smoke_run / "episode.gif") as gif:
        assert gif.n_frames == 21  # reset state + 20 steps
    metrics = json.loads((smoke_run / "eval_metrics.json").read_text())
    assert metrics["episodes"] == 2 and len(metrics["episode_reward_per_uav"]) == 6
    for key in ("score", "sampled/score", "stay/team_return_mean", "relay/team_return_mean"):
        assert key in metrics, key
    stay, relay = metrics["stay/team_return_mean"], metrics["relay/team_return_mean"]
    expected = (metrics["team_return_mean"] - stay) / (relay - stay) if relay > stay else math.nan
    assert metrics["score"] == pytest.approx(expected, nan_ok=True)
    assert (smoke_run / ".hydra" / "config.yaml").is_file()


@pytest.mark.slow
def test_resume_continues_the_iteration_count(smoke_run, tmp_path):
    before = load_checkpoint(smoke_run)
    run(
        "uav_marl.cli.train",
        "experiment=smoke",
        f"resume={smoke_run}",
        "experiment.iterations=5",
        f"hydra.run.dir={tmp_path / 'resumed'}",
        "experiment.progress=false",
        "experiment.eval_episodes=0",
    )
    after = load_checkpoint(smoke_run)
    assert after["iteration"] == 5
    steps, _ = read_scalar(smoke_run, "train/episode_reward_mean")
    assert steps.tolist() == [1, 2, 3, 4, 5]
    assert any(not torch.equal(before["loss"][k], after["loss"][k]) for k in after["loss"])
    assert after["optimizer"]["state"][0]["step"] > before["optimizer"]["state"][0]["step"]


@pytest.mark.slow
def test_evaluation_reproduces_its_metrics(smoke_run, tmp_path):
    checkpoint = load_checkpoint(smoke_run)
    actor, cfg = load_policy(checkpoint, torch.device("cpu"))
    first, _ = run_episodes(actor, cfg, episodes=4, seed=7, device=torch.device("cpu"))
    second, _ = run_episodes(actor, cfg, episodes=4, seed=7, device=torch.device("cpu"))
    assert first == second
    # The CLI writes the same numbers.
    out = tmp_path / "eval"
    run(
        "uav_marl.cli.evaluate",
        f"checkpoint={smoke_run}",
        "episodes=4",
        "seed=7",
        "gif=false",
        f"hydra.run.dir={out}",
    )
    assert json.loads((out / "eval_metrics.json").read_text())[
        "episode_reward_mean"
    ] == pytest.approx(first["episode_reward_mean"])
    assert_image(out / "fig6_snapshots.png", "PNG")


@pytest.mark.slow
def test_scripted_policies_are_evaluated_without_a_checkpoint(tmp_path):
    out = tmp_path / "relay"
    run(
        "uav_marl.cli.evaluate",
        "policy=relay",
        "env=mpe",
        "env.n_uavs=4",
        "env.n_landmarks=1",
        "env.limit=6",
        "episodes=4",
        "gif=false",
        f"hydra.run.dir={out}",
    )
    metrics = json.loads((out / "eval_metrics.json").read_text())
    assert metrics["policy"] == "relay" and metrics["score"] == 1.0
    assert len(metrics["episode_reward_per_uav"]) == 4
    assert_image(out / "fig6_snapshots.png", "PNG")


@pytest.mark.slow
def test_the_planner_and_a_presets_env_are_evaluated_like_a_scripted_policy(tmp_path):
    """policy=planner on the env of uav-marl-train experiment=quick (preset=quick, one key
    changed on the command line): scored like any policy, and on no episode below the relay
    it starts from (the relay's per-episode returns are in the same file)."""
    common = ["preset=quick", "env.limit=5", "episodes=3", "gif=false", "figures=false"]
    relay_dir, plan_dir = tmp_path / "relay", tmp_path / "planner"
    run("uav_marl.cli.evaluate", "policy=relay", *common, f"hydra.run.dir={relay_dir}")
    run(
        "uav_marl.cli.evaluate", "policy=planner", "planner.population=32",
        "planner.iterations=4", *common, f"hydra.run.dir={plan_dir}",
    )  # fmt: skip
    relay = json.loads((relay_dir / "eval_metrics.json").read_text())
    plan = json.loads((plan_dir / "eval_metrics.json").read_text())
    assert relay["score"] == 1.0 and plan["policy"] == "planner"
    assert len(plan["episode_reward_per_uav"]) == 3  # quick's 3 UAVs
    returns = zip(plan["per_episode/team_return"], relay["per_episode/team_return"], strict=True)
    assert all(p >= r - 1e-3 for p, r in returns)
    assert plan["score"] >= 1.0 and "excess_uavs" in plan


@pytest.mark.slow
@pytest.mark.parametrize(
    "overrides,message",
    [
        (
            ["policy=teleport"],
            "policy must be one of ['random', 'relay', 'scout', 'stay', 'planner']",
        ),
        (["policy=relay", "preset=nowhere"], "preset='nowhere' is not a training preset"),
        (["checkpoint={run}", "preset=quick"], "preset=quick is for policy="),
        (["policy=planner", "planner.elites=0"], "planner.elites must be"),
        (["policy=relay", "checkpoint=somewhere"], "either policy= (a scripted policy) or"),
        ([], "pass checkpoint=<run dir or checkpoint.pt>, or policy="),
        (["checkpoint={run}", "env.l_wave=4"], "change env keys with +overrides.<key>"),
    ],
)
def test_bad_evaluation_requests_are_reported(overrides, message, smoke_run, tmp_path):
    overrides = [o.format(run=smoke_run) for o in overrides]
    proc = run("uav_marl.cli.evaluate", *overrides, f"hydra.run.dir={tmp_path}", check=False)
    assert proc.returncode != 0
    assert message in proc.stderr + proc.stdout


@pytest.mark.slow
def test_plot_command_redraws_curves(smoke_run, tmp_path):
    proc = run("uav_marl.cli.plot", str(smoke_run), "--out", str(tmp_path))
    assert "fig4_episode_reward.png" in proc.stdout
    assert_image(tmp_path / "fig4_episode_reward.png", "PNG")
    assert_image(tmp_path / "fig5_individual_rewards.png", "PNG")
    assert_image(tmp_path / "training_metrics.png", "PNG")


@pytest.mark.slow
@pytest.mark.parametrize(
    "override,message",
    [
        ("env.l_wave=abc", "l_wave"),
        ("env.l_wav=4", "l_wav"),
        ("env.n_uavs=0", "n_uavs must be an integer >= 1"),
        ("env.velocity_decay=1.5", "velocity_decay must be in (0, 1]"),
        ("algo.minibatches=7", "algo.minibatches"),
        ("algo.gradient_workers=-1", "algo.gradient_workers must be an integer >= 0"),
        ("algo.chunk_frames=-1", "algo.chunk_frames must be null (the device's default) or an"),
        ("collector.num_envs=0", "collector.num_envs"),
    ],
)
def test_bad_overrides_fail_with_a_clear_message(override, message, tmp_path):
    proc = run(
        "uav_marl.cli.train", "experiment=smoke", override, f"hydra.run.dir={tmp_path}", check=False
    )
    assert proc.returncode != 0
    assert message in proc.stderr + proc.stdout


def test_presets_compose():
    paper = compose_config("experiment=paper")
    assert (
        paper.collector.num_envs,
        paper.collector.steps_per_env,
        paper.experiment.iterations,
    ) == (256, 100, 5000)
    assert (
        paper.collector.num_envs * paper.collector.steps_per_env * paper.experiment.iterations
        == 128_000_000
    )
    assert (
        paper.env.n_uavs,
        paper.env.n_landmarks,
        paper.env.l_wave,
        paper.env.accel,
        paper.env.limit,
        paper.env.max_steps,
    ) == (6, 2, 5.0, 0.5, 13.0, 100)
    assert compose_config("env=mpe").env.accel == 5.0
    # paper_mpe changes training settings only: Table II's swarm and weights, MPE actuation.
    shipped = compose_config("experiment=paper_mpe").env
    mpe = compose_config("experiment=paper", "env=mpe").env
    for key in ("n_uavs", "n_landmarks", "l_wave", "limit", "accel", "velocity_decay", "dt"):
        assert getattr(shipped, key) == getattr(mpe, key), key
    for key in ("max_steps", "w_landmark", "w_separation", "w_connectivity", "w_base"):
        assert getattr(shipped, key) == getattr(mpe, key), key
    assert shipped.shared_reward and shipped.normalize_observations
    sweep = compose_config("env.n_uavs=8", "env.l_wave=4", "env.w_connectivity=20")
    assert (sweep.env.n_uavs, sweep.env.l_wave, sweep.env.w_connectivity) == (8, 4.0, 20.0)


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:score is NaN")  # landmarks too near for flying to pay
def test_training_beats_the_untrained_policy_on_the_same_seeds(tmp_path):
    cfg = compose_config(
        "env.n_uavs=2",
        "env.n_landmarks=1",
        "env.accel=5.0",
        "env.limit=3.0",
        "env.max_steps=20",
        "collector.num_envs=32",
        "collector.steps_per_env=20",
        "model.n_embd=32",
        "experiment.iterations=30",
        "experiment.eval_episodes=32",
        "experiment.figures=false",
        "experiment.progress=false",
    )
    trained = train(cfg, tmp_path)
    torch.manual_seed(cfg.experiment.seed)  # the same initial weights as the run
    untrained_actor = make_loss(
        cfg.algo, cfg.model, obs_dim=4 + 3 + 4 + 2, n_agents=2, device=torch.device("cpu")
    ).actor_network
    untrained, _ = run_episodes(
        untrained_actor, cfg, episodes=32, seed=cfg.experiment.eval_seed, device=torch.device("cpu")
    )
    gap = trained["episode_reward_mean"] - untrained["episode_reward_mean"]
    assert gap > 0.3 * abs(untrained["episode_reward_mean"]), (trained, untrained)


@pytest.mark.slow
def test_training_learns_to_fly_where_flying_pays(tmp_path):
    """A small flying-pays task (one UAV, a landmark within 4.2 units, w_b = 1: the relay
    beats hovering by about a third of its return): after training, the greedy policy
    leaves the BS and beats hovering on held-out seeds."""
    cfg = compose_config(
        "env=mpe",
        "env.n_uavs=1",
        "env.n_landmarks=1",
        "env.limit=3.0",
        "env.max_steps=30",
        "env.w_base=1.0",
        "collector.num_envs=64",
        "collector.steps_per_env=30",
        "model.n_embd=32",
        "algo.epochs=5",
        "experiment.iterations=100",
        "experiment.eval_episodes=64",
        "experiment.figures=false",
        "experiment.progress=false",
    )
    result = train(cfg, tmp_path)
    stay = result["stay/team_return_mean"]
    assert result["relay/team_return_mean"] - stay >= 0.2 * abs(stay)  # flying pays
    assert result["n_flying_mean"] > 0, result
    assert result["team_return_mean"] > stay, result
    assert result["score"] > 0.3 and result["coverage_final"] > 0.3, result


@pytest.mark.slow
def test_resume_refuses_a_different_network_or_a_finished_run(smoke_run, tmp_path):
    proc = run(
        "uav_marl.cli.train",
        "experiment=smoke",
        f"resume={smoke_run}",
        "env.n_uavs=4",
        "experiment.iterations=9",
        f"hydra.run.dir={tmp_path}",
        check=False,
    )
    assert proc.returncode != 0
    assert "env.n_uavs: 6 in the checkpoint, 4 now" in proc.stderr
    proc = run(
        "uav_marl.cli.train",
        "experiment=smoke",
        f"resume={smoke_run}",
        "experiment.iterations=1",
        f"hydra.run.dir={tmp_path}",
        check=False,
    )
    assert proc.returncode != 0
    assert "must exceed the checkpoint's iteration" in proc.stderr


@pytest.mark.slow
def test_multirun_sweep_over_reward_weights(tmp_path):
    run(
        "uav_marl.cli.train",
        "-m",
        "experiment=smoke",
        "env.w_base=2.5,10",
        "experiment.eval_episodes=0",
        "experiment.progress=false",
        f"hydra.sweep.dir={tmp_path}",
    )
    runs = sorted(p for p in tmp_path.iterdir() if p.is_dir() and not p.name.startswith("."))
    assert len(runs) == 2
    weights = []
    for run_dir in runs:
        assert load_checkpoint(run_dir)["iteration"] == 3
        weights.append(OmegaConf.load(run_dir / ".hydra" / "config.yaml").env.w_base)
        assert_image(run_dir / "fig4_episode_reward.png", "PNG")
    assert sorted(weights) == [2.5, 10.0]


@pytest.mark.slow
def test_tensorboard_backend_logs_next_to_the_csv(tmp_path):
    pytest.importorskip("tensorboard")  # in the dev extra, so CI runs this
    run(
        "uav_marl.cli.train",
        "experiment=smoke",
        "logger=tensorboard",
        "experiment.eval_episodes=0",
        "experiment.progress=false",
        f"hydra.run.dir={tmp_path}",
    )
    events = list((tmp_path / "logs" / "tensorboard").rglob("events.out.tfevents.*"))
    assert events and events[0].stat().st_size > 0
    assert len(read_scalar(tmp_path, "train/episode_reward_mean")[0]) == 3  # CSV still there
    assert_image(tmp_path / "fig4_episode_reward.png", "PNG")


def test_missing_logger_package_is_reported(tmp_path, monkeypatch):
    import importlib.util

    from uav_marl.training import run_log as train_module

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "wandb" else real(name, *a)
    )
    cfg = compose_config("experiment=smoke", "logger=wandb")
    with pytest.raises(ValueError, match=r"logger.backend=wandb needs the wandb package"):
        train_module.make_loggers(cfg, tmp_path)


@pytest.mark.slow
def test_ctrl_c_saves_a_checkpoint_that_resumes(tmp_path):
    """An interrupted run loses nothing: SIGINT writes the last finished iteration."""

    proc = start(
        f"hydra.run.dir={tmp_path}",
        "experiment=smoke",
        "experiment.iterations=500",
        "experiment.checkpoint_every=1000",
        "experiment.eval_episodes=0",
        "experiment.progress=false",
    )
    wait_for(tmp_path / "train.log", "iter 3 ", proc)
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=120)
    assert proc.returncode != 0
    stopped = load_checkpoint(tmp_path)["iteration"]  # checkpoint_every=1000: from the handler
    assert 3 <= stopped < 500
    steps, _ = read_scalar(tmp_path, "train/episode_reward_mean")
    assert steps.tolist() == list(range(1, stopped + 1))
    run(
        "uav_marl.cli.train",
        "experiment=smoke",
        f"resume={tmp_path}",
        f"experiment.iterations={stopped + 2}",
        "experiment.eval_episodes=0",
        "experiment.progress=false",
        f"hydra.run.dir={tmp_path / 'resumed'}",
    )
    assert load_checkpoint(tmp_path)["iteration"] == stopped + 2


@pytest.mark.parametrize(
    "device,message", [("gpu", "must be 'auto', 'cpu'"), ("cuda:0", "CUDA is not available")]
)
def test_bad_device_is_reported(device, message):
    from uav_marl.builders import resolve_device

    if device.startswith("cuda") and torch.cuda.is_available():
        pytest.skip("this machine has CUDA")
    with pytest.raises(ValueError, match=message):
        resolve_device(device)
    assert resolve_device("cpu") == torch.device("cpu")


@pytest.mark.slow
@pytest.mark.parametrize("old", ["train", "evaluate", "plot", "report", "sweep_summary"])
def test_the_old_module_spellings_still_run(old):
    """``python -m uav_marl.<name>`` from before the entry points moved to ``uav_marl.cli``."""
    proc = run(f"uav_marl.{old}", "--help")
    assert "usage" in proc.stdout.lower() or "powered by hydra" in proc.stdout.lower()


def test_a_staggered_collector_batch_holds_every_phase_of_the_episode(tmp_path):
    """collector.stagger=true: the training envs start out of phase, so a batch of half an
    episode holds steps from all of it (synchronised, the first batch holds steps 0-9 only),
    and the run trains on it."""
    from uav_marl.training.loop import build_run

    phases = {}
    for stagger in (False, True):
        cfg = compose_config(
            "experiment=smoke", "env.time_feature=true", "collector.steps_per_env=10",
            f"collector.stagger={str(stagger).lower()}",
        )  # fmt: skip
        run_ = build_run(cfg, torch.device("cpu"), None, tmp_path / str(stagger))
        batch = next(iter(run_.collector))
        steps = batch["agents", "observation"][..., 0, -1] * cfg.env.max_steps  # [env, t]
        phases[stagger] = set(steps.round().long().flatten().tolist())
        run_.collector.shutdown()
    assert phases[False] == set(range(10))
    assert phases[True] == set(range(20))  # 8 envs started at steps 0, 2, ..., 18
    out = tmp_path / "trained"
    run("uav_marl.cli.train", "experiment=smoke", "collector.stagger=true",
        "env.time_feature=true", "experiment.iterations=2", "experiment.eval_episodes=0",
        "experiment.figures=false", "experiment.gif=false", f"hydra.run.dir={out}")  # fmt: skip
    assert load_checkpoint(out / "checkpoints" / "checkpoint.pt")["iteration"] == 2
