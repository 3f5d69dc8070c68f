"""algo.lr_schedule: the learning rate of PPO iteration k is the schedule's (in the optimiser
the update steps with, in the log), every parameter group keeps its ratio to algo.lr, bad
keys are refused by name, and a killed run resumes the schedule bit for bit."""

import signal

import pytest

from tests.helpers import (
    RUN,
    compose_config,
    kill_when_logged,
    logged_rows,
    run,
    trained_run,
)
from uav_marl.analysis.plotting import read_scalar
from uav_marl.builders import make_loss
from uav_marl.training import loop
from uav_marl.training.checkpoint import load_checkpoint
from uav_marl.training.loop import Learner, train
from uav_marl.training.lr_schedule import lr_at
from uav_marl.training.validate import validate

LINEAR = ["algo.lr_schedule=linear", "algo.lr=1e-3", "algo.lr_final=2e-4"]


def test_the_linear_schedule_goes_from_lr_to_lr_final_over_its_iterations_then_holds():
    cfg = compose_config("experiment=smoke", *LINEAR)
    lrs = [lr_at(cfg.algo, k, 4) for k in range(1, 8)]
    assert lrs == pytest.approx([1e-3, 8e-4, 6e-4, 4e-4, 2e-4, 2e-4, 2e-4])
    constant = compose_config("experiment=smoke", "algo.lr=1e-3")
    assert {lr_at(constant.algo, k, 4) for k in range(1, 8)} == {1e-3}


@pytest.mark.parametrize("block_lr_scale", [1.0, 0.25])
def test_each_update_steps_at_the_schedules_lr_in_every_group(monkeypatch, block_lr_scale):
    """The optimiser ppo_update steps with holds lr_at(k) (times its group's scale: MAT's
    blocks at block_lr_scale) in iteration k; K is experiment.iterations unless
    algo.lr_decay_iterations names it."""
    cfg = compose_config(
        "experiment=quick", *LINEAR, f"algo.block_lr_scale={block_lr_scale}",
        "algo.lr_decay_iterations=3",
    )  # fmt: skip
    loss = make_loss(cfg.algo, cfg.model, obs_dim=10, n_agents=3, device="cpu")
    learner = Learner.build(loss, cfg.algo, "cpu", frames=64, iterations=100)
    seen = []
    monkeypatch.setattr(
        loop, "ppo_update", lambda data, loss, gradient, optimizer, *rest: seen.append(
            sorted(g["lr"] for g in optimizer.param_groups)
        ) or {},
    )  # fmt: skip
    for k in range(1, 6):
        learner.update(None, k)
    for k, groups in enumerate(seen, start=1):
        wanted = lr_at(cfg.algo, k, 3)
        expected = sorted({wanted * block_lr_scale, wanted}) if block_lr_scale != 1 else [wanted]
        assert groups == pytest.approx(expected), k
    assert seen[-1][-1] == pytest.approx(2e-4)  # K = 3: held from iteration 4


@pytest.mark.parametrize(
    "override, message",
    [
        ("algo.lr_schedule=cosine", r"algo.lr_schedule must be one of \['constant', 'linear'\]"),
        ("algo.lr_final=0.01", r"algo.lr_final must be .*0.*0.001"),
        ("algo.lr_final=-1e-4", "algo.lr_final must be"),
        ("algo.lr_decay_iterations=0", "algo.lr_decay_iterations must be"),
    ],
)
def test_bad_schedule_keys_are_refused_by_name(override, message):
    cfg = compose_config("experiment=smoke", "algo.lr=1e-3", "algo.lr_schedule=linear", override)
    with pytest.raises(ValueError, match=message):
        validate(cfg)


def test_a_smoke_run_logs_the_lr_each_iteration_trained_at(tmp_path):
    cfg = compose_config(
        "experiment=smoke", *LINEAR, "experiment.iterations=4", "experiment.eval_episodes=0",
        "experiment.figures=false", "experiment.progress=false",
    )  # fmt: skip
    train(cfg, tmp_path / "run")
    steps, lrs = read_scalar(tmp_path / "run", "loss/lr")
    assert steps.tolist() == [1, 2, 3, 4]
    assert lrs.tolist() == pytest.approx([1e-3, 8e-4, 6e-4, 4e-4])  # K = experiment.iterations


@pytest.mark.slow
def test_a_killed_run_resumes_the_schedule_bit_for_bit(tmp_path_factory, tmp_path):
    overrides = [*RUN, *LINEAR]
    reference = trained_run(tmp_path_factory, "lr_reference", *overrides)
    run_dir = tmp_path / "killed"
    proc = kill_when_logged(run_dir, "iter 3 ", *overrides)
    assert proc.returncode == -signal.SIGKILL
    assert load_checkpoint(run_dir)["iteration"] == 2
    run("uav_marl.cli.train", *overrides, f"resume={run_dir}", f"hydra.run.dir={tmp_path / 'r'}")
    rows = logged_rows(run_dir)
    assert "loss/lr.csv" in rows and rows == logged_rows(reference)
    _, lrs = read_scalar(run_dir, "loss/lr")
    assert lrs[-1] == pytest.approx(lr_at(compose_config(*overrides).algo, 6, 6))
