"""The benchmark scripts run and print well-formed rows (tiny sizes; no timing is asserted)."""

import re

import torch

from benchmarks import env_throughput, policy_throughput, train_throughput
from uav_marl.config import AlgoConfig

ROW = re.compile(r"^\| .+? \| [\d,.]+ \| (±[\d,.]+ )?\| .*\|$")


def numbers(rows):
    assert rows and all(ROW.match(r) for r in rows), rows
    return [float(r.split("|")[2].replace(",", "")) for r in rows]


def test_env_benchmark_rows():
    values = numbers(env_throughput.report(16, 3, repeats=1, steps=3))
    assert len(values) == 3 and all(v > 0 for v in values)


def test_policy_benchmark_rows():
    values = numbers(policy_throughput.sampling_report(16, 3, repeats=1))
    assert len(values) == 3 and all(v > 0 for v in values)
    # The naive reference sampler returns valid actions of the right shape.
    mat = policy_throughput.MultiAgentTransformer(10, 5, 3)
    action = policy_throughput.naive_sample(mat, torch.randn(4, 3, 10))
    assert action.shape == (4, 3) and ((action >= 0) & (action < 5)).all()


def test_train_benchmark_rows():
    algo = AlgoConfig(epochs=1, chunk_frames=8)
    values = numbers(train_throughput.report(4, 5, 2, 1, algo, torch.device("cpu")))
    fps, collect_fps, update_s, hours = values
    assert fps > 0 and collect_fps > fps and update_s > 0 and hours >= 0
