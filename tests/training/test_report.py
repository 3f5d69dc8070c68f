"""uav-marl-report: IQM and bootstrap CIs as rliable computes them, rows per algorithm from a
real multirun with learning curves from experiment.eval_every, and bad input."""

import csv
import json

import numpy as np
import pytest
from scipy import stats

from tests.helpers import assert_image, run
from uav_marl.analysis.report import find_runs, iqm_with_ci, table_rows

rliable = pytest.importorskip("rliable")


def test_iqm_and_ci_match_rliable_on_a_hand_made_score_matrix():
    from rliable import library as rly
    from rliable import metrics

    scores = np.array([[1.0], [2.0], [3.0], [4.0], [5.0], [6.0], [7.0], [100.0]])
    iqm, low, high = iqm_with_ci(scores, reps=5000, seed=3)
    assert iqm == pytest.approx(4.5)  # the mean of the middle half: 3, 4, 5, 6
    assert iqm == pytest.approx(stats.trim_mean(scores, 0.25, axis=None))
    np.random.seed(3)  # rliable resamples from NumPy's global generator
    point, interval = rly.get_interval_estimates(
        {"m": scores},
        lambda x: np.array([metrics.aggregate_iqm(x)]),
        reps=5000,
        random_state=np.random.RandomState(3),
    )
    assert (iqm, low, high) == pytest.approx((point["m"][0], *interval["m"][:, 0]))
    assert low < iqm < high
    # The outlier (100) barely moves the IQM; the interval is reproducible from its seed.
    assert iqm_with_ci(scores, reps=5000, seed=3) == (iqm, low, high)


@pytest.mark.slow
def test_report_of_a_multirun_has_one_row_per_algorithm_with_ci_and_curves(tmp_path):
    """A 2 x 2 multirun (MAT and MAPPO, two seeds each) gives one row per algorithm."""
    sweep = tmp_path / "sweep"
    run(
        "uav_marl.cli.train",
        "-m",
        "experiment=smoke",
        "algo=mat,mappo",
        "experiment.progress=false",
        "experiment.gif=false",
        "experiment.eval_every=1",
        "experiment.seed=0,1",
        f"hydra.sweep.dir={sweep}",
    )
    proc = run("uav_marl.cli.report", str(sweep), "--reps", "500")
    assert "| mat |" in proc.stdout and "| mappo |" in proc.stdout
    assert "stay (scripted)" in proc.stdout
    with open(sweep / "report.csv") as f:
        rows = list(csv.DictReader(f))
    for name in ("mat", "mappo"):
        (row,) = [r for r in rows if r["algorithm"] == name]
        assert row["runs"] == "2"
        low, iqm, high = (float(row[k]) for k in ("return_ci_low", "return_iqm", "return_ci_high"))
        assert low <= iqm <= high and float(row["return_ci_width"]) == pytest.approx(high - low)
    assert {r["algorithm"] for r in rows} == {"mat", "mappo", "stay (scripted)", "relay (scripted)"}
    assert_image(sweep / "report.png", "PNG")
    # The learning curve came from the greedy evaluations of every iteration.
    curve = sweep / "0_algo=mat,experiment.eval_every=1,experiment.seed=0,experiment=smoke" / "logs"
    steps = (curve / "scalars" / "eval" / "team_return_mean.csv").read_text().split()
    assert [s.split(",")[0] for s in steps] == ["1", "2", "3", "3"]  # + the final evaluation


@pytest.mark.slow
def test_report_of_a_folder_without_runs_says_so(tmp_path):
    proc = run("uav_marl.cli.report", str(tmp_path), check=False)
    assert proc.returncode != 0 and "no finished runs under" in proc.stderr


def test_pooled_keys_join_runs_in_one_row(tmp_path):
    """``--pool KEY``: runs that differ in KEY (and the seed) share a row; without it they
    are rows of their own."""

    def fake_run(name, overrides, seed, score):
        run_dir = tmp_path / name
        (run_dir / ".hydra").mkdir(parents=True)
        cfg = {"experiment": {"name": "quick", "seed": seed}, "algo": {"name": "mat"}}
        cfg["env"] = {"n_uavs": 3, "n_landmarks": 1, "limit": 6.0, "accel": 5.0}
        (run_dir / ".hydra" / "config.yaml").write_text(json.dumps(cfg))
        (run_dir / ".hydra" / "overrides.yaml").write_text(json.dumps(overrides))
        metrics = {"team_return_mean": -500.0 - score, "score": score, "coverage_final": 0.5}
        metrics.update({"connected_rate": 1.0, "n_flying_mean": 1.0, "episodes": 4})
        (run_dir / "eval_metrics.json").write_text(json.dumps(metrics))
        return run_dir

    runs = [
        fake_run("a", ["experiment.iterations=10", "experiment.seed=0"], 0, 0.5),
        fake_run("b", ["experiment.iterations=20", "experiment.seed=1"], 1, 0.7),
    ]
    assert len({r.group for r in find_runs(runs)}) == 2
    pooled = find_runs(runs, pool=("experiment.iterations",))
    assert {r.group for r in pooled} == {""}
    rows = [r for r in table_rows(pooled, reps=200) if r["runs"] != "-"]
    assert len(rows) == 1 and rows[0]["runs"] == 2


def test_the_yardstick_scores_every_run_against_the_best_known_returns(tmp_path):
    """``--yardstick``: score_best = (R - R_stay) / (R_best - R_stay) with the best-known
    returns of the run's own evaluation episodes; a run scored at evaluation keeps its figure;
    the planner's reference row is never above 1 and the relay's below the planner's."""
    from uav_marl.analysis.report import add_yardstick
    from uav_marl.config import config_from_container
    from uav_marl.planning import PlannerConfig
    from uav_marl.planning.yardstick import best_returns

    env = {"n_uavs": 3, "n_landmarks": 1, "limit": 4.0, "accel": 5.0, "max_steps": 30}
    planner = PlannerConfig(population=16, elites=4, iterations=3)

    def fake_run(name, team_return, extra=None):
        run_dir = tmp_path / name
        (run_dir / ".hydra").mkdir(parents=True)
        cfg = {"experiment": {"name": "quick", "seed": 0}, "algo": {"name": "mat"}, "env": env}
        (run_dir / ".hydra" / "config.yaml").write_text(json.dumps(cfg))
        (run_dir / ".hydra" / "overrides.yaml").write_text("[]")
        metrics = {"team_return_mean": team_return, "score": 0.5, "episodes": 3, "seed": 7}
        (run_dir / "eval_metrics.json").write_text(json.dumps({**metrics, **(extra or {})}))
        return run_dir

    runs = find_runs([fake_run("a", -300.0), fake_run("b", -250.0, {"score_best": 0.25})])
    known = add_yardstick(runs, planner)
    truth = best_returns(config_from_container({"env": env}).env, episodes=3, seed=7,
                         config=planner)  # fmt: skip
    assert truth["cached"]  # planned once, by add_yardstick
    stay, best = np.mean(truth["stay"]), np.mean(truth["best"])
    assert runs[0].metrics["score_best"] == pytest.approx((-300.0 - stay) / (best - stay))
    assert runs[1].metrics["score_best"] == 0.25
    rows = {r["algorithm"]: r for r in table_rows(runs, reps=200, yardstick=known)}
    planner_row, relay_row = rows["planner (yardstick)"], rows["relay (scripted)"]
    assert planner_row["score_best_iqm"] <= 1.0 + 1e-9
    assert relay_row["score_best_iqm"] <= planner_row["score_best_iqm"] + 1e-9
    assert planner_row["score_iqm"] >= 1.0 - 1e-9  # from the relay, never below it
    assert rows["mat"]["score_best_iqm"] == pytest.approx(
        np.mean([runs[0].metrics["score_best"], 0.25])  # IQM of two: their mean
    )
