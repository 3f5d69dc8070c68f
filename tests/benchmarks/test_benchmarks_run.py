"""The benchmark scripts run and print well-formed rows (tiny sizes; no timing is asserted)."""

import re

import pytest
import torch

from benchmarks import (
    air_cost,
    env_throughput,
    gym_vector_throughput,
    policy_throughput,
    train_throughput,
)
from uav_marl.algorithms import MATConfig

ROW = re.compile(r"^\| .+? \| [\d,.]+ \| (±[\d,.]+ )?\| .*\|$")


def numbers(rows):
    assert rows and all(ROW.match(r) for r in rows), rows
    return [float(r.split("|")[2].replace(",", "")) for r in rows]


@pytest.mark.parametrize("link", ["unit_disc", "sinr"])
def test_env_benchmark_rows(link):
    rows = env_throughput.report(16, 3, repeats=1, steps=3, link=link)
    values = numbers(rows)
    assert len(values) == 3 and all(v > 0 for v in values) and all(link in r for r in rows)


def test_air_cost_benchmark_rows():
    rows = air_cost.report(8, 3, repeats=1, steps=3)
    values = numbers(rows)
    assert len(values) == 3 and all(v > 0 for v in values)
    names = list(air_cost.SETTINGS)
    assert all(r.startswith(f"| {name}, 8 envs") for r, name in zip(rows, names, strict=True))


def test_gym_vector_benchmark_rows():
    values = numbers(gym_vector_throughput.report(4, 3, repeats=1, steps=3))
    assert len(values) == 3 and all(v > 0 for v in values)


def test_policy_benchmark_rows():
    values = numbers(policy_throughput.sampling_report(16, 3, repeats=1))
    assert len(values) == 3 and all(v > 0 for v in values)
    # The naive reference sampler returns valid actions of the right shape.
    mat = policy_throughput.MultiAgentTransformer(10, 5, 3)
    action = policy_throughput.naive_sample(mat, torch.randn(4, 3, 10))
    assert action.shape == (4, 3) and ((action >= 0) & (action < 5)).all()


def test_train_benchmark_rows():
    algo = MATConfig(epochs=1, chunk_frames=8)
    values = numbers(train_throughput.report(4, 5, 2, 1, algo, torch.device("cpu")))
    fps, collect_fps, update_s, hours = values
    assert fps > 0 and collect_fps > fps and update_s > 0 and hours >= 0


def test_scaling_figure_reads_the_rows_the_benchmarks_print(tmp_path):
    from benchmarks import plot_table

    algo = MATConfig(epochs=1, chunk_frames=8)
    rows = [
        *train_throughput.report(4, 5, 2, 1, algo, torch.device("cpu")),
        *train_throughput.report(4, 5, 3, 1, algo, torch.device("cpu")),
        *env_throughput.report(8, 2, repeats=1, steps=2),
        *env_throughput.report(16, 2, repeats=1, steps=2),
        *policy_throughput.sampling_report(8, 2, repeats=1),
    ]
    table = tmp_path / "table.md"
    table.write_text("machine line\n| benchmark | median | spread | unit |\n|---|---:|---:|---|\n")
    table.write_text(table.read_text() + "\n".join(rows) + "\n")
    parsed = plot_table.read_table(table)
    assert len(parsed) == len(rows)
    whole = plot_table.series(parsed, "whole iteration (collect + GAE + PPO), 4 envs", by="n")
    assert [n for n, _ in whole[0]] == [2, 3]
    env = plot_table.series(parsed, "env step, TorchRL API", by="envs")
    assert list(env) == [2] and [b for b, _ in env[2]] == [8, 16]
    first = next(r for r in rows if r.startswith("| env step, TorchRL API, 8 envs"))
    assert env[2][0][1] == float(first.split("|")[2].replace(",", ""))
    out = plot_table.plot(parsed, tmp_path / "fig.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_scaling_figure_rejects_a_file_without_a_table(tmp_path):
    from benchmarks import plot_table

    path = tmp_path / "empty.md"
    path.write_text("no table here\n")
    with pytest.raises(ValueError, match="no benchmark table rows"):
        plot_table.read_table(path)


def test_planner_benchmark_rows():
    from benchmarks import planner
    from uav_marl.planning import PlannerConfig

    rows = planner.report("smoke", 2, PlannerConfig(population=8, elites=2, iterations=3))
    assert len(rows) == 5  # iterations 0 and 3, within 1%, candidates/s, env steps/s
    assert rows[0].startswith("| smoke, 2 episodes, iteration 0 |")
    first, last = (float(r.split("|")[2].replace(",", "")) for r in rows[:2])
    assert last >= first  # the best return never falls
    assert rows[2].startswith("| first iteration within 1% of iteration 3's return |")
    assert 0 <= int(rows[2].split("|")[2]) <= 3
    assert float(rows[3].split("|")[2].replace(",", "")) > 0


@pytest.mark.slow
def test_shared_machine_benchmark_rows(tmp_path):
    from benchmarks import shared_machine

    rows = shared_machine.job_rows("smoke", 3, tmp_path)
    assert len(rows) == 4 and all(r.startswith("| one job, ") for r in rows)
    assert all(float(r.split("|")[2].replace(",", "")) > 0 for r in rows)
    assert "torch threads" in rows[0]


def test_preset_cost_rows_are_relative_to_the_first_variant(capsys):
    from benchmarks import preset_cost

    preset_cost.main([
        "--base", "experiment=smoke", "collector.num_envs=4", "collector.steps_per_env=5",
        "--iterations", "1", "--variant", "mappo=algo=mappo", "--variant", "mat=",
    ])  # fmt: skip
    rows = [r for r in capsys.readouterr().out.splitlines() if r.startswith("| mappo") or
            r.startswith("| mat")]  # fmt: skip
    assert [r.split("|")[1].strip() for r in rows] == ["mappo", "mat"]
    cells = [[c.strip() for c in r.split("|")[2:-1]] for r in rows]
    assert cells[0][3] == "1.00x" and cells[1][3].endswith("x")
    assert all(float(c[0].replace(",", "")) > 0 and float(c[1]) > 0 for c in cells)


def test_preset_cost_refuses_bad_arguments_by_name():
    import argparse

    from benchmarks import preset_cost

    assert preset_cost.parse_variant("a=algo=mappo,model.num_cells=8") == (
        "a",
        ["algo=mappo", "model.num_cells=8"],
    )
    with pytest.raises(argparse.ArgumentTypeError, match="NAME=OVERRIDE"):
        preset_cost.parse_variant("no_equals_sign")
    with pytest.raises(SystemExit):
        preset_cost.main(["--iterations", "0"])
