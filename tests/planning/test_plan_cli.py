"""``uav-marl-plan``: the planner swept over reward weights with Hydra's multirun."""

import json

import pytest
from omegaconf import OmegaConf

from tests.helpers import run

TINY = ["preset=quick", "episodes=2", "planner.population=16", "planner.elites=4"]


@pytest.mark.slow
def test_a_reward_weight_multirun_plans_each_setting_and_summarises_it(tmp_path):
    run(
        "uav_marl.cli.plan", "-m", *TINY, "planner.iterations=3", "env.w_base=1,5",
        "figures=false", f"hydra.sweep.dir={tmp_path}",
    )  # fmt: skip
    jobs = sorted(p for p in tmp_path.iterdir() if (p / "eval_metrics.json").is_file())
    assert len(jobs) == 2
    returns = {}
    for job in jobs:
        weight = OmegaConf.load(job / ".hydra" / "config.yaml").env.w_base
        metrics = json.loads((job / "eval_metrics.json").read_text())
        assert metrics["policy"] == "planner" and metrics["score"] >= 1.0 - 1e-6  # never below
        for key in ("coverage_final", "connected_rate", "landmark_approach", "excess_uavs"):
            assert key in metrics, key
        returns[weight] = metrics["team_return_mean"]
    assert set(returns) == {1, 5} and returns[5] < returns[1]  # the weight reached the reward
    summary = (tmp_path / "sweep_summary.md").read_text()
    rows = [line for line in summary.splitlines() if line.startswith("| `")]
    assert len(rows) == 2 and "env.w_base=1 " in rows[0] and "env.w_base=5 " in rows[1]
    assert all("figures" not in row for row in rows)  # output keys do not name a setting


@pytest.mark.slow
@pytest.mark.parametrize(
    "overrides", [["checkpoint=somewhere"], ["policy=relay"]], ids=["checkpoint", "policy"]
)
def test_plan_refuses_what_is_not_a_plan(tmp_path, overrides):
    proc = run("uav_marl.cli.plan", *TINY, *overrides, f"hydra.run.dir={tmp_path}", check=False)
    assert proc.returncode != 0 and "uav-marl-plan plans (policy=planner)" in proc.stderr
