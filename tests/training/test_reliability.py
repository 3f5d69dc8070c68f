"""Runs that survive kill -9, stop cleanly on NaN and on SIGTERM, repeat bit for bit, resume
by themselves (resume=auto) and name what is wrong with a bad checkpoint."""

import signal
from pathlib import Path

import pytest
import torch

from tests.helpers import (
    RUN,
    compose_config,
    kill_when_logged,
    logged_rows,
    run,
    start,
    trained_run,
    wait_for,
)
from uav_marl.training.checkpoint import load_checkpoint
from uav_marl.training.loop import train
from uav_marl.training.run_log import drop_rows_after


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    return trained_run(tmp_path_factory, "reference", *RUN)


@pytest.mark.slow
def test_two_runs_of_the_same_config_and_seed_log_the_same_numbers(reference, tmp_path):
    run("uav_marl.cli.train", *RUN, f"hydra.run.dir={tmp_path / 'again'}")
    rows = logged_rows(tmp_path / "again")
    assert len(rows) > 20 and rows == logged_rows(reference)


@pytest.mark.slow
def test_a_run_killed_with_sigkill_resumes_to_the_numbers_of_the_uninterrupted_run(
    reference, tmp_path
):
    run_dir = tmp_path / "killed"
    # Iteration 3 is logged (after the checkpoint of iteration 2): kill it during iteration 4.
    proc = kill_when_logged(run_dir, "iter 3 ", *RUN)
    assert proc.returncode == -signal.SIGKILL
    assert load_checkpoint(run_dir)["iteration"] == 2  # checkpoint_every=2: 1 iteration lost
    run("uav_marl.cli.train", *RUN, f"resume={run_dir}", f"hydra.run.dir={tmp_path / 'resumed'}")
    assert load_checkpoint(run_dir)["iteration"] == 6
    # Rows 3.. the killed process wrote are dropped and written again, identically.
    assert logged_rows(run_dir) == logged_rows(reference)


@pytest.mark.slow
def test_sigterm_stops_at_the_end_of_the_iteration_and_resume_auto_continues_it(tmp_path):
    root = tmp_path / "outputs"
    overrides = ["experiment=smoke", "experiment.iterations=12", "experiment.checkpoint_every=100"]
    overrides += ["experiment.eval_episodes=0", "experiment.figures=false"]
    first = root / "day" / "first"
    proc = start(*overrides, "experiment.progress=false", f"hydra.run.dir={first}")
    wait_for(first / "train.log", "iter 2 ", proc)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, err
    stopped = load_checkpoint(first)["iteration"]  # checkpoint_every=100: the handler's save
    assert 2 <= stopped < 12 and f"saved iteration {stopped}" in err
    steps = (first / "logs" / "scalars" / "loss" / "loss_critic.csv").read_text().split()
    assert [s.split(",")[0] for s in steps] == [str(i) for i in range(1, stopped + 1)]
    # resume=auto with the same overrides finds it, says so, and leaves no new run directory.
    second = root / "day" / "second"
    out = run(
        "uav_marl.cli.train", *overrides, "experiment.progress=false", "resume=auto",
        f"hydra.run.dir={second}",
    )  # fmt: skip
    assert f"resume=auto: continuing {first}" in out.stdout
    assert load_checkpoint(first)["iteration"] == 12 and not second.exists()
    assert "iter 12 " in (first / "train.log").read_text()  # the log goes on in one file
    # The first run is finished now: nothing to continue, so a new run, and it says so.
    third = root / "day" / "third"
    out = run(
        "uav_marl.cli.train", *overrides, "experiment.progress=false", "resume=auto",
        f"hydra.run.dir={third}",
    )  # fmt: skip
    assert "starting a new run" in out.stdout and load_checkpoint(third)["iteration"] == 12


@pytest.mark.slow
def test_a_non_finite_update_stops_the_run_and_keeps_the_last_good_checkpoint(tmp_path):
    run_dir = tmp_path / "nan"
    common = ["experiment=smoke", "experiment.progress=false", "experiment.eval_episodes=0"]
    run("uav_marl.cli.train", *common, "experiment.iterations=2", f"hydra.run.dir={run_dir}")
    good = load_checkpoint(run_dir)
    proc = run(
        "uav_marl.cli.train", *common, "algo.lr=1e30", f"resume={run_dir}",
        "experiment.iterations=20", "experiment.checkpoint_every=1",
        f"hydra.run.dir={tmp_path / 'resumed'}", check=False,
    )  # fmt: skip
    assert proc.returncode != 0
    message = proc.stderr + proc.stdout
    assert "NonFiniteUpdate" in message and "iteration 3: epoch " in message, message
    said = "The failing step was not applied and nothing of this iteration was saved; "
    assert said + "the last good checkpoint is" in message
    # An lr of 1e30 leaves finite (huge) weights after its first step; the next loss is NaN.
    checkpoint = load_checkpoint(run_dir)
    assert checkpoint["iteration"] == 2
    assert all(torch.equal(good["loss"][k], v) for k, v in checkpoint["loss"].items())
    assert all(
        torch.isfinite(v).all() for v in checkpoint["loss"].values() if v.is_floating_point()
    )


@pytest.mark.slow
def test_resume_names_a_run_directory_without_a_checkpoint(tmp_path):
    (tmp_path / "empty").mkdir()
    cfg = compose_config("experiment=smoke", f"resume={tmp_path / 'empty'}")
    with pytest.raises(FileNotFoundError, match=r"no checkpoint at .*empty"):
        train(cfg, tmp_path / "new")


@pytest.mark.slow
def test_resume_names_the_checkpoint_of_another_env_size(reference, tmp_path):
    cfg = compose_config(*RUN, "env.n_uavs=4", f"resume={reference}", "experiment.iterations=8")
    with pytest.raises(ValueError) as err:
        train(cfg, tmp_path / "new")
    message = str(err.value)
    assert str(reference / "checkpoints" / "checkpoint.pt") in message
    assert "env.n_uavs: 6 in the checkpoint, 4 now" in message


@pytest.mark.slow
def test_resume_with_another_block_lr_scale_names_the_key(reference, tmp_path):
    """algo.block_lr_scale != 1 gives the optimiser a second parameter group: resuming a
    one-group checkpoint with it is refused by name, not by torch's optimiser."""
    cfg = compose_config(
        *RUN, "algo.block_lr_scale=0.5", f"resume={reference}", "experiment.iterations=8"
    )
    with pytest.raises(ValueError, match="resume with the algo.block_lr_scale it was trained"):
        train(cfg, tmp_path / "new")


def test_drop_rows_after_keeps_earlier_rows_and_drops_a_line_cut_short(tmp_path):
    path = tmp_path / "x.csv"
    path.write_text("1,0.5\n2,0.25\n3,0.125\n4,1")
    drop_rows_after(path, 2)
    assert path.read_text() == "1,0.5\n2,0.25\n"
    path.write_text("1,0.5\n2,")  # killed mid-write
    drop_rows_after(path, 5)
    assert path.read_text() == "1,0.5\n"


@pytest.mark.slow
def test_a_resume_drops_what_was_logged_after_the_checkpoint_in_csv_and_tensorboard(tmp_path):
    """Iteration 3 was logged but its checkpoint was not written (the run was killed): after
    the resume every iteration appears once, in the CSV and in TensorBoard."""
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from uav_marl.training.checkpoint import save_checkpoint

    run_dir = tmp_path / "run"
    common = ["experiment=smoke", "logger=tensorboard", "experiment.eval_episodes=0"]
    common += ["experiment.figures=false", "experiment.progress=false"]
    run("uav_marl.cli.train", *common, "experiment.iterations=3", f"hydra.run.dir={run_dir}")
    path = run_dir / "checkpoints" / "checkpoint.pt"
    wound_back = {**torch.load(path, weights_only=True), "iteration": 2}
    wound_back.pop("carried")  # the state after iteration 2 is not known any more
    save_checkpoint(path, wound_back)
    run(
        "uav_marl.cli.train", *common, "experiment.iterations=4", f"resume={run_dir}",
        f"hydra.run.dir={tmp_path / 'resumed'}",
    )  # fmt: skip
    csv_steps = (run_dir / "logs" / "scalars" / "loss" / "loss_critic.csv").read_text().split()
    assert [s.split(",")[0] for s in csv_steps] == ["1", "2", "3", "4"]
    events = EventAccumulator(str(run_dir / "logs" / "tensorboard"))
    events.Reload()
    assert [e.step for e in events.Scalars("loss/loss_critic")] == [1, 2, 3, 4]


@pytest.mark.slow
def test_resume_auto_continues_a_multirun_job_with_the_same_overrides(tmp_path):
    """A multirun job stopped by SIGTERM is found by its override directory from a new sweep,
    and a job with other overrides starts afresh."""
    root = tmp_path / "outputs" / "multirun" / "day"
    overrides = ["experiment=smoke", "experiment.iterations=12", "experiment.checkpoint_every=100"]
    overrides += ["experiment.eval_episodes=0", "experiment.figures=false"]
    overrides += ["experiment.progress=false"]
    first = root / "first"
    proc = start("-m", *overrides, "experiment.seed=0", f"hydra.sweep.dir={first}")
    job = first / (
        "0_experiment.checkpoint_every=100,experiment.eval_episodes=0,"
        "experiment.iterations=12,experiment.seed=0,experiment=smoke"
    )
    wait_for(job / "train.log", "iter 2 ", proc)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=120)
    stopped = load_checkpoint(job)["iteration"]
    assert 2 <= stopped < 12
    second = root / "second"
    out = run(
        "uav_marl.cli.train", "-m", *overrides, "experiment.seed=0,1", "resume=auto",
        f"hydra.sweep.dir={second}",
    )  # fmt: skip
    assert f"resume=auto: continuing {job}" in out.stdout
    assert load_checkpoint(job)["iteration"] == 12
    # Seed 1 had no run to continue: it ran in its own job directory of the new sweep.
    (seed_1,) = second.glob("1_*experiment.seed=1*")
    assert load_checkpoint(seed_1)["iteration"] == 12
    assert not list(second.glob("0_*"))  # the continued job left no empty directory


def test_only_errors_about_nan_or_inf_count_as_non_finite():
    from uav_marl.training.update import mentions_non_finite

    assert mentions_non_finite(RuntimeError("probability tensor contains either `inf`, `nan`"))
    assert mentions_non_finite(ValueError("Expected parameter logits ... found invalid values"))
    assert not mentions_non_finite(RuntimeError("Inference tensors cannot be saved for backward"))
    assert not mentions_non_finite(RuntimeError("mat1 and mat2 shapes cannot be multiplied"))
