"""Multiruns on real Hydra launchers (joblib, submitit_local), the Optuna reward-weight search,
the sweep summary, and the objective measured under Table II's weights."""

import json
import math

import pytest
import torch
import yaml

from tests.helpers import assert_image, run
from uav_marl.analysis.sweep_heatmap import HEATMAP_NAME, sweep_grid, write_heatmap
from uav_marl.analysis.sweep_jobs import group_name, job_dirs
from uav_marl.analysis.sweep_summary import summarise
from uav_marl.config import Config
from uav_marl.envs import RelayPolicy, StayPolicy
from uav_marl.evaluation import scored_metrics, table_two_metrics
from uav_marl.training.threads import launcher_share

SMOKE = ("experiment=smoke", "experiment.progress=false", "experiment.gif=false")


def two_seed_multirun(sweep_dir, *launcher):
    """A smoke multirun over seeds 0 and 1 on ``launcher``; returns its two finished jobs."""
    run(
        "uav_marl.cli.train",
        "-m",
        *SMOKE,
        *launcher,
        "experiment.seed=0,1",
        f"hydra.sweep.dir={sweep_dir}",
    )
    return assert_two_finished_jobs(sweep_dir)


def assert_two_finished_jobs(sweep_dir):
    jobs = job_dirs(sweep_dir)
    assert len(jobs) == 2, list(sweep_dir.iterdir())
    for job in jobs:
        assert (job / "checkpoints" / "checkpoint.pt").is_file()
        metrics = json.loads((job / "eval_metrics.json").read_text())
        assert "table2/score" in metrics
    summary = (sweep_dir / "sweep_summary.md").read_text()
    rows = [line for line in summary.splitlines() if line.startswith("| `")]
    assert len(rows) == 1 and "| 0, 1 |" in rows[0]  # the two seeds pooled in one group
    return jobs


@pytest.mark.slow
def test_joblib_multirun_runs_two_jobs_with_one_thread_each(tmp_path):
    jobs = two_seed_multirun(
        tmp_path / "joblib", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2"
    )
    for job in jobs:  # 2 jobs on this 2-core machine: a share of 1 each, workers included
        said = (job / "train.log").read_text()
        assert "torch threads 1 (" in said and "a share of 1 per multirun job" in said
        assert "gradient workers 1," in said


@pytest.mark.slow
def test_submitit_local_multirun_runs_two_jobs(tmp_path):
    two_seed_multirun(
        tmp_path / "submitit", "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=10"
    )


@pytest.mark.slow
def test_ray_multirun_on_a_local_ray_instance(tmp_path):
    """hydra/launcher=ray starts a local Ray instance (no address) and runs both jobs on it;
    needs the [ray] extra (not in [dev]: Ray is heavy), skipped without it."""
    pytest.importorskip("hydra_plugins.hydra_ray_launcher")
    for job in two_seed_multirun(tmp_path / "ray", "hydra/launcher=ray"):
        assert "a share of 1 per multirun job" in (job / "train.log").read_text()


@pytest.mark.slow
def test_a_requeued_submitit_job_continues_its_run(tmp_path):
    """submitit reruns a preempted job in the same directory: the rerun finds the job's
    checkpoint and continues from it. Preemption is simulated by winding the finished job's
    checkpoint back to iteration 2 (where a job killed after its iteration-2 save would be)."""
    sweep = tmp_path / "requeue"
    args = (
        *SMOKE,
        "hydra/launcher=submitit_local",
        "experiment.seed=0",
        f"hydra.sweep.dir={sweep}",
    )
    run("uav_marl.cli.train", "-m", *args)
    (job,) = job_dirs(sweep)
    path = job / "checkpoints" / "checkpoint.pt"
    checkpoint = torch.load(path, weights_only=True)
    assert checkpoint["iteration"] == 3
    torch.save({**checkpoint, "iteration": 2}, path)
    run("uav_marl.cli.train", "-m", *args)
    assert job_dirs(sweep) == [job]
    assert torch.load(path, weights_only=True)["iteration"] == 3
    log = (job / "train.log").read_text()
    assert "requeued job: continuing from" in log and "at iteration 2" in log


@pytest.mark.slow
def test_optuna_reward_weight_search_writes_its_best_weights(tmp_path):
    sweep = tmp_path / "optuna"
    run(
        "uav_marl.cli.train",
        "-m",
        *SMOKE,
        "search=reward_weights",
        "hydra.sweeper.n_trials=3",
        # Smoke episodes are too short for the relay to beat hovering (the score is NaN).
        "experiment.objective=table2/coverage_final",
        f"hydra.sweep.dir={sweep}",
    )
    results = yaml.safe_load((sweep / "optimization_results.yaml").read_text())
    assert set(results["best_params"]) == {"env.w_connectivity", "env.w_base", "env.w_separation"}
    assert 0.0 <= results["best_value"] <= 1.0
    jobs = job_dirs(sweep)
    assert len(jobs) == 3
    trial_weights = {
        json.dumps(yaml.safe_load((j / ".hydra" / "config.yaml").read_text())["env"]["w_base"])
        for j in jobs
    }
    assert len(trial_weights) == 3  # three different trials
    best = max(
        json.loads((j / "eval_metrics.json").read_text())["table2/coverage_final"] for j in jobs
    )
    assert results["best_value"] == pytest.approx(best)


def test_launchers_share_the_cores():
    joblib = "hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher"
    assert launcher_share({"_target_": joblib, "n_jobs": -1}, cores=2) == 1
    assert launcher_share({"_target_": joblib, "n_jobs": 1}, cores=2) is None
    assert launcher_share({"_target_": joblib, "n_jobs": 2}, cores=2) == 1
    assert launcher_share({"_target_": joblib, "n_jobs": 2}, cores=8) == 4
    assert launcher_share({"_target_": joblib, "n_jobs": 3}, cores=2) == 1
    local = "hydra_plugins.hydra_submitit_launcher.submitit_launcher.LocalLauncher"
    assert launcher_share({"_target_": local, "cpus_per_task": None}, cores=2) == 1
    assert launcher_share({"_target_": local, "cpus_per_task": 4}, cores=8) == 4
    ray = "hydra_plugins.hydra_ray_launcher.ray_launcher.RayLauncher"
    assert launcher_share({"_target_": ray, "ray": {"init": {}, "remote": {}}}, cores=2) == 1
    assert launcher_share({"_target_": ray, "ray": {"remote": {"num_cpus": 2}}}, cores=4) == 2
    basic = "hydra._internal.core_plugins.basic_launcher.BasicLauncher"
    assert launcher_share({"_target_": basic}, cores=2) is None


def fake_job(root, num, overrides, metrics):
    """A finished (``metrics`` given) or running multirun job folder under ``root``."""
    d = root / f"{num}_job"
    (d / ".hydra").mkdir(parents=True)
    (d / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(overrides))
    if metrics is not None:
        (d / "eval_metrics.json").write_text(json.dumps(metrics))


def test_sweep_summary_groups_jobs_by_overrides_and_pools_seeds(tmp_path):
    def job(num, overrides, score):
        finished = score is not None
        metrics = (
            {"score": score, "table2/score": score / 2, "coverage_final": 0.5} if finished else None
        )
        fake_job(tmp_path, num, overrides, metrics)

    job(0, ["env.w_base=1", "experiment.seed=0", "experiment.progress=false"], 0.2)
    job(1, ["env.w_base=1", "experiment.seed=1"], 0.4)
    job(2, ["env.w_base=5", "experiment.seed=0"], 0.9)
    job(3, ["env.w_base=5", "experiment.seed=1"], None)  # still running
    rows = [line for line in summarise(tmp_path).splitlines() if line.startswith("| `")]
    assert len(rows) == 2
    first, second = rows
    assert first.startswith("| `env.w_base=1` | 0, 1 | 0.30 ± 0.14 | 0.15 ± 0.07 | 0.50 ± 0.00")
    assert first.endswith("| 0 |")
    assert second.startswith("| `env.w_base=5` | 0 | 0.90 | 0.45 |") and second.endswith("| 1 |")
    assert group_name(["experiment.seed=3", "hydra.launcher.n_jobs=2"]) == "(no overrides)"


def test_a_two_key_sweep_is_drawn_as_a_grid_of_its_means(tmp_path):
    """Cells hold the mean over a setting's seeds, rows and columns ascend numerically (300
    after 30, not before), a missing setting is NaN, and the relay's figure is averaged."""
    num = 0
    for visit in ("0", "300", "30"):
        for delivery in ("0", "10"):
            for seed in (0, 1):
                cov = float(visit) / 1000 + float(delivery) / 100 + seed / 10
                if (visit, delivery) == ("30", "10"):
                    continue  # never finished
                fake_job(
                    tmp_path,
                    num,
                    [
                        f"env.w_visit={visit}",
                        f"env.w_delivery={delivery}",
                        f"experiment.seed={seed}",
                        "experiment.torch_threads=1",
                    ],
                    {"coverage_final": cov, "relay/coverage_final": 0.9 + seed / 100},
                )
                num += 1
    grid = sweep_grid(tmp_path)
    assert (grid.x_key, grid.y_key) == ("env.w_visit", "env.w_delivery")
    assert grid.x_values == [0.0, 30.0, 300.0] and grid.y_values == [0.0, 10.0]
    cov = grid.values["coverage_final"]
    assert cov.shape == (2, 3)
    assert cov[0, 2] == pytest.approx(0.3 + 0.05) and cov[1, 0] == pytest.approx(0.1 + 0.05)
    assert math.isnan(cov[1, 1]) and math.isnan(grid.values["score"][0, 0])
    assert grid.relay == {"coverage_final": pytest.approx(0.905)}
    assert_image(write_heatmap(tmp_path), "PNG")
    assert (tmp_path / HEATMAP_NAME).is_file()


def test_a_sweep_over_one_key_or_a_word_has_no_heatmap(tmp_path):
    one, word = tmp_path / "one", tmp_path / "word"
    for i, w in enumerate((1, 5)):
        fake_job(one, i, [f"env.w_base={w}", "experiment.seed=0"], {"coverage_final": 0.5})
    for i, (w, link) in enumerate(((1, "sinr"), (5, "unit_disc"))):
        fake_job(word, i, [f"env.w_base={w}", f"env/link={link}"], {"coverage_final": 0.5})
    assert sweep_grid(one) is None and write_heatmap(one) is None
    assert sweep_grid(word) is None and not (word / HEATMAP_NAME).exists()


@pytest.mark.parametrize(
    "weights",
    [{"w_base": 0.5, "w_connectivity": 3.0}, {"w_visit": 300.0, "w_delivery": 10.0}],
    ids=["table2-weights", "mission-terms"],
)
def test_the_objective_is_measured_with_table_two_weights(weights):
    """A run trained (and scored) with other weights, or with terms the paper does not have,
    is ranked under the paper's: the relay stays at score 1 and hovering at 0 under any
    weights, and table2/team_return_mean is what an evaluation with Table II's weights gives."""
    cfg = Config()
    cfg.env.accel = 5.0
    for key, value in weights.items():
        setattr(cfg.env, key, value)
    kwargs = dict(episodes=8, seed=4, device=torch.device("cpu"))
    paper = Config()
    paper.env.accel = 5.0
    for policy, score in ((RelayPolicy, 1.0), (StayPolicy, 0.0)):
        own, _ = scored_metrics(policy, cfg, sampled=False, **kwargs)
        ranked = table_two_metrics(policy, cfg, own, **kwargs)
        assert ranked["table2/score"] == pytest.approx(score, abs=1e-6)
        reference, _ = scored_metrics(policy, paper, sampled=False, **kwargs)
        assert ranked["table2/team_return_mean"] == pytest.approx(reference["team_return_mean"])
        if policy is RelayPolicy:  # it flies: the weights change its return
            assert not math.isclose(own["team_return_mean"], reference["team_return_mean"])


@pytest.mark.slow
def test_time_to_score_search_minimises_the_censored_seconds(tmp_path):
    sweep = tmp_path / "tts"
    run(
        "uav_marl.cli.train",
        "-m",
        *SMOKE,
        "search=time_to_score",
        "hydra.sweeper.n_trials=2",
        "experiment.eval_every=1",
        # Smoke episodes: the relay does not beat hovering, no trial reaches a score, so each
        # counts twice its budget in frames and the cheapest trial wins.
        "experiment.objective=frames_to_score_0.5",
        f"hydra.sweep.dir={sweep}",
    )
    results = yaml.safe_load((sweep / "optimization_results.yaml").read_text())
    assert set(results["best_params"]) == {
        "algo.epochs", "algo.minibatches", "collector.num_envs", "algo.lr"
    }  # fmt: skip
    budgets = [
        json.loads((j / "eval_metrics.json").read_text())["time_to_score"]["total_frames"]
        for j in job_dirs(sweep)
    ]
    assert len(budgets) == 2 and results["best_value"] == pytest.approx(2 * min(budgets))
