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
