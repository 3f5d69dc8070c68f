"""Helpers the test modules share: entry points run as subprocesses (and killed), configs
composed as the entry points compose them, run logs read back, images checked."""

import signal
import subprocess
import sys
import time
from pathlib import Path

from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf
from PIL import Image

from uav_marl.config import CONF_DIR, Config, register_configs

REPO = Path(__file__).resolve().parents[1]
register_configs()  # the typed schemas compose_config composes against, as the entry points do

# A smoke run whose episodes (20 steps) end on every iteration boundary, with the random
# decoding order: every generator and the carried env state matter for an exact resume. One
# torch thread, pinned: runs compared number for number are made at different moments, and
# the automatic thread count follows the machine's load (two runs made beside different
# work could sum floats in another order).
RUN = [
    "experiment=smoke",
    "experiment.torch_threads=1",
    "model.random_order=true",
    "experiment.iterations=6",
    "experiment.checkpoint_every=2",
    "experiment.eval_episodes=0",
    "experiment.figures=false",
    "experiment.progress=false",
]

# A preset shrunk to a 3-iteration smoke run of 20-step episodes (on top of its own keys):
# the presets' smoke-training tests.
SMALL = (
    "collector.num_envs=8",
    "collector.steps_per_env=20",
    "env.max_steps=20",
    "experiment.iterations=3",
    "experiment.eval_episodes=2",
    "algo.epochs=2",
    "algo.minibatches=2",
    "experiment.figures=false",
    "experiment.progress=false",
    "experiment.gif=false",
    "experiment.torch_threads=1",
)


def run(module: str, *overrides: str, check: bool = True) -> subprocess.CompletedProcess:
    """``python -m <module> *overrides`` from the repository root; raises with its output if
    it fails and ``check``."""
    proc = subprocess.run(
        [sys.executable, "-m", module, *overrides],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
    )
    if check and proc.returncode != 0:
        raise AssertionError(f"{module} {overrides} failed:\n{proc.stdout}\n{proc.stderr}")
    return proc


def trained_run(tmp_path_factory, name: str, *overrides: str) -> Path:
    """The run directory of ``uav-marl-train *overrides`` in a fresh temporary folder (for a
    module-scoped fixture: one training that several tests read)."""
    run_dir = tmp_path_factory.mktemp(name) / "run"
    run("uav_marl.cli.train", *overrides, f"hydra.run.dir={run_dir}")
    return run_dir


def start(*args: str) -> subprocess.Popen:
    """``python -m uav_marl.cli.train *args`` in the background (to be signalled or killed)."""
    cmd = [sys.executable, "-m", "uav_marl.cli.train", *args]
    return subprocess.Popen(
        cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def wait_for(path: Path, text: str, proc: subprocess.Popen, timeout: float = 300) -> None:
    """Wait until ``path`` holds ``text`` (failing if ``proc`` ends first)."""
    deadline = time.time() + timeout
    while text not in (path.read_text() if path.exists() else ""):
        assert proc.poll() is None, f"the run ended before {text!r}: {proc.communicate()}"
        assert time.time() < deadline, f"no {text!r} in {path}"
        time.sleep(0.05)


def kill_when_logged(run_dir: Path, text: str, *overrides: str) -> subprocess.Popen:
    """Start a training into ``run_dir``, SIGKILL it once ``train.log`` shows ``text``, and
    return the finished process."""
    proc = start(*overrides, f"hydra.run.dir={run_dir}")
    wait_for(run_dir / "train.log", text, proc)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=60)
    return proc


def assert_image(path: Path, fmt: str) -> None:
    """``path`` is a readable image of format ``fmt``, larger than 100 x 100 pixels."""
    assert path.is_file(), path
    with Image.open(path) as img:
        assert img.format == fmt and img.size[0] > 100 and img.size[1] > 100
        img.verify()


def compose_config(*overrides: str) -> Config:
    """The training config ``uav-marl-train *overrides`` composes, as a typed ``Config``."""
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        return OmegaConf.to_object(compose("config", overrides=list(overrides)))


def logged_rows(run_dir: Path) -> dict[str, str]:
    """Every CSV log of a run but the timings (``time/*``): name -> its rows."""
    scalars = run_dir / "logs" / "scalars"
    return {
        str(f.relative_to(scalars)): f.read_text()
        for f in sorted(scalars.rglob("*.csv"))
        if not str(f.relative_to(scalars)).startswith("time")
    }
