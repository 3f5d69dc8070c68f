"""Time-to-score from a run's logs: the first evaluation at a level, its frames and seconds
with the warm start counted, the censored objective, and the older logs' fallback; the
runs' two stopping rules besides the last iteration (a score, a training-time budget)."""

import json
import math

import pytest

from benchmarks.time_to_score import report
from tests.helpers import compose_config, run
from uav_marl.analysis.time_to_score import censored, plot_score_against_time, time_to_score
from uav_marl.training.checkpoint import load_checkpoint
from uav_marl.training.loop import reached_stop_score, train
from uav_marl.training.resume import spent_time_budget
from uav_marl.training.validate import validate


def write_log(run_dir, name, rows):
    path = run_dir / "logs" / "scalars" / f"{name}.csv"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(f"{step},{value}\n" for step, value in rows))


def test_the_first_evaluation_at_a_level_gives_its_frames_and_seconds(tmp_path):
    write_log(tmp_path, "eval/score", [(10, 0.2), (20, 0.55), (30, 0.4), (40, 1.02), (50, 1.1)])
    write_log(tmp_path, "time/total_frames", [(s, 1000 + 100 * s) for s in range(1, 51)])
    write_log(tmp_path, "time/elapsed_s", [(s, 60 + 2.0 * s) for s in range(1, 51)])
    times = time_to_score(tmp_path)
    assert times["frames_to_score_0.5"] == 3000 and times["seconds_to_score_0.5"] == 100
    assert times["frames_to_score_1.0"] == 5000 and times["seconds_to_score_1.0"] == 140
    assert times["total_frames"] == 6000 and times["total_seconds"] == 160
    assert censored(times, "seconds_to_score_1.0") == 140
    rows = report([tmp_path])
    assert len(rows) == 2 and "| 1.0 | 5,000 | 140 |" in rows[1]


def test_a_level_never_reached_is_nan_and_counts_twice_the_budget(tmp_path):
    write_log(tmp_path, "eval/score", [(5, 0.1), (10, 0.7)])
    write_log(tmp_path, "time/total_frames", [(s, 100 * s) for s in range(1, 11)])
    write_log(tmp_path, "time/elapsed_s", [(s, 3.0 * s) for s in range(1, 11)])
    times = time_to_score(tmp_path)
    assert times["seconds_to_score_0.5"] == 30 and math.isnan(times["seconds_to_score_1.0"])
    assert censored(times, "seconds_to_score_1.0") == 60
    assert censored(times, "frames_to_score_1.0") == 2000
    assert "| 1.0 | n/a | n/a | 1,000 | 30 |" in report([tmp_path])[1]


def test_older_logs_count_iteration_times_and_the_warm_start_from_its_summary(tmp_path):
    write_log(tmp_path, "eval/score", [(2, 0.6)])
    write_log(tmp_path, "time/frames", [(1, 100), (2, 200), (3, 300)])
    write_log(tmp_path, "time/fps", [(1, 50), (2, 25), (3, 100)])  # 2 s, 4 s, 1 s
    (tmp_path / "warm_start.json").write_text(json.dumps({"frames": 1000, "seconds": 30.0}))
    times = time_to_score(tmp_path)
    assert times["frames_to_score_0.5"] == 1200
    assert times["seconds_to_score_0.5"] == pytest.approx(36.0)
    assert times["total_seconds"] == pytest.approx(37.0)


def test_a_warm_start_that_reaches_a_level_by_itself_counts_at_its_own_cost(tmp_path):
    write_log(tmp_path, "eval/score", [(10, 1.2)])
    write_log(tmp_path, "time/total_frames", [(s, 5000 + 100 * s) for s in range(1, 11)])
    write_log(tmp_path, "time/elapsed_s", [(s, 40.0 + s) for s in range(1, 11)])
    summary = {"frames": 5000, "seconds": 40.0, "score": 0.7}
    (tmp_path / "warm_start.json").write_text(json.dumps(summary))
    times = time_to_score(tmp_path)
    assert (times["frames_to_score_0.5"], times["seconds_to_score_0.5"]) == (5000, 40.0)
    assert (times["frames_to_score_1.0"], times["seconds_to_score_1.0"]) == (6000, 50.0)
    out = plot_score_against_time({"taught": tmp_path}, tmp_path / "score.png")
    assert out.is_file() and out.stat().st_size > 1000


def test_a_run_stops_only_at_an_evaluation_that_reaches_the_stop_score():
    assert reached_stop_score({"eval/score": 1.02}, 1.0, 7)
    assert not reached_stop_score({"eval/score": 0.99}, 1.0, 7)
    assert not reached_stop_score({"eval/score": float("nan")}, -5.0, 7)  # no scale: never
    assert not reached_stop_score({}, 1.0, 7)  # no evaluation this iteration
    assert not reached_stop_score({"eval/score": 5.0}, None, 7)  # off
    for overrides, message in (
        (["experiment.stop_at_score=1.0"], "needs experiment.eval_every >= 1"),
        (["experiment.stop_at_score=inf", "experiment.eval_every=2"], "finite score or null"),
    ):
        with pytest.raises(ValueError, match=message):
            validate(compose_config(*overrides))
    assert compose_config("search=time_to_score").experiment.stop_at_score == 1.0


# A smoke-sized run of a task where the relay beats hovering (quick's swarm), so that its
# greedy evaluations have a score.
SCORED = ["experiment=smoke", "env=mpe", "env.n_uavs=3", "env.n_landmarks=1", "env.limit=6",
          "env.visit_radius=1.0", "env.max_steps=100", "env.shared_reward=true",
          "collector.steps_per_env=100", "experiment.eval_every=1", "experiment.figures=false",
          "experiment.gif=false", "experiment.progress=false"]  # fmt: skip


@pytest.mark.slow
def test_a_run_with_a_stop_score_ends_at_the_first_evaluation_that_reaches_it(tmp_path):
    # Any score passes -1000: the run ends after iteration 1, saved, then evaluated as usual.
    stop = tmp_path / "day" / "stop"
    stopping = [*SCORED, "experiment.iterations=4", "experiment.stop_at_score=-1000"]
    run("uav_marl.cli.train", *stopping, f"hydra.run.dir={stop}")
    checkpoint = load_checkpoint(stop)
    assert checkpoint["iteration"] == 1 and checkpoint["stopped_at_score"] >= -1000
    metrics = json.loads((stop / "eval_metrics.json").read_text())
    assert metrics["time_to_score"]["total_frames"] == 800  # 8 envs x 100 steps, once
    assert "reached experiment.stop_at_score=-1000" in (stop / "train.log").read_text()
    # It is finished: resume=auto does not continue it (iteration 1 of 4 notwithstanding).
    out = run("uav_marl.cli.train", *stopping, "resume=auto",
              f"hydra.run.dir={tmp_path / 'day' / 'again'}")  # fmt: skip
    assert "starting a new run" in out.stdout
    # None reaches 1000: every iteration runs.
    run("uav_marl.cli.train", *SCORED, "experiment.iterations=2",
        "experiment.stop_at_score=1000", f"hydra.run.dir={tmp_path / 'full'}")  # fmt: skip
    assert load_checkpoint(tmp_path / "full")["iteration"] == 2


def test_a_time_budget_is_a_positive_number_of_seconds():
    assert spent_time_budget(3600.0, 3600.0) and not spent_time_budget(3599.9, 3600.0)
    assert not spent_time_budget(1e9, None)  # off
    for bad in ("0", "-5", "inf"):
        with pytest.raises(ValueError, match="experiment.time_budget_s must be a number"):
            validate(compose_config(f"experiment.time_budget_s={bad}"))
    validate(compose_config("experiment.time_budget_s=3600"))


@pytest.mark.slow
def test_a_run_stops_at_its_time_budget_evaluates_and_is_not_resumed_past_it(tmp_path):
    """Any training time passes 1e-6 s: the run ends after iteration 1, saved and evaluated
    as at its last iteration; resume=auto does not continue it (its budget is spent), and an
    explicit resume is refused by name."""
    first = tmp_path / "day" / "first"
    budget = ["experiment=smoke", "experiment.iterations=4", "experiment.time_budget_s=1e-6",
              "experiment.figures=false", "experiment.gif=false"]  # fmt: skip
    run("uav_marl.cli.train", *budget, "experiment.progress=false", f"hydra.run.dir={first}")
    checkpoint = load_checkpoint(first)
    assert checkpoint["iteration"] == 1 and checkpoint["elapsed_s"] > 0
    assert (first / "eval_metrics.json").is_file()
    assert "reached experiment.time_budget_s=1e-06; stopping" in (first / "train.log").read_text()
    out = run("uav_marl.cli.train", *budget, "experiment.progress=false", "resume=auto",
              f"hydra.run.dir={tmp_path / 'day' / 'second'}")  # fmt: skip
    assert "starting a new run" in out.stdout
    cfg = compose_config(*budget, f"resume={first}")
    with pytest.raises(ValueError, match="already reached experiment.time_budget_s"):
        train(cfg, tmp_path / "third")
