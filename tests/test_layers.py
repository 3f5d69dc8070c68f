"""The layers of DESIGN.md: the pieces other TorchRL projects import pull in neither Hydra nor
matplotlib, and the env knows nothing of the learning code."""

import subprocess
import sys

import pytest


@pytest.mark.parametrize(
    ("package", "absent"),
    [
        ("uav_marl.envs", ("hydra", "omegaconf", "matplotlib", "uav_marl.modules")),
        ("uav_marl.modules", ("hydra", "omegaconf", "matplotlib", "uav_marl.envs")),
        ("uav_marl.objectives", ("hydra", "omegaconf", "matplotlib", "uav_marl.envs")),
        ("uav_marl.algorithms", ("hydra", "omegaconf", "matplotlib", "uav_marl.envs")),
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
