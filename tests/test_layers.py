"""The layers of DESIGN.md: the pieces other TorchRL projects import pull in neither Hydra nor
matplotlib, and the env knows nothing of the learning code. Above them the house reads
upwards only: metrics -> analysis (files in, figures out) -> evaluation -> training -> cli."""

import subprocess
import sys
from pathlib import Path

import pytest


@pytest.mark.slow
@pytest.mark.parametrize(
    ("package", "absent"),
    [
        ("uav_marl.envs", ("hydra", "omegaconf", "matplotlib", "uav_marl.modules")),
        ("uav_marl.modules", ("hydra", "omegaconf", "matplotlib", "uav_marl.envs")),
        ("uav_marl.objectives", ("hydra", "omegaconf", "matplotlib", "uav_marl.envs")),
        ("uav_marl.algorithms", ("hydra", "omegaconf", "matplotlib", "uav_marl.envs")),
        ("uav_marl.metrics", ("hydra", "matplotlib", "uav_marl.evaluation", "uav_marl.training")),
        ("uav_marl.analysis.report", ("uav_marl.evaluation", "uav_marl.training", "uav_marl.cli")),
        ("uav_marl.evaluation", ("uav_marl.training", "uav_marl.cli")),
        ("uav_marl.training", ("uav_marl.cli",)),
    ],
)
def test_importing_a_piece_pulls_in_nothing_it_should_not(package, absent):
    code = (
        f"import sys, {package}; "
        f"found = [m for m in {absent!r} if m in sys.modules]; "
        "assert not found, found"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


@pytest.mark.parametrize("module", ["builders.py", "training/checkpoint.py", "training/loop.py"])
def test_the_plumbing_names_no_algorithm(module):
    """Building the env, the loop and the checkpoint treat every algorithm alike: what MAT
    needs of the env (its decoding order) it declares itself (``env_transforms``), and the
    checkpoint saves any transform's generator through ``CarriesGenerator``."""
    source = (Path(__file__).parents[1] / "uav_marl" / module).read_text()
    for name in ("uav_marl.algorithms.mat", "RandomAgentOrder", "ORDER_KEY", "MATConfig"):
        assert name not in source, f"{module} names {name}"
