"""Timing helpers shared by the benchmarks: repeated runs, median and spread, machine facts."""

from __future__ import annotations

import argparse
import logging
import os
import platform
import resource
import statistics
import time
from collections.abc import Callable

import torch


def measure(fn: Callable[[], object], *, repeats: int, warmup: int = 1) -> list[float]:
    """Wall-clock seconds of ``repeats`` calls of ``fn`` after ``warmup`` untimed calls."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        if torch.cuda.is_available():
            torch.cuda.synchronize()
        start = time.perf_counter()
        fn()
        if torch.cuda.is_available():
            torch.cuda.synchronize()
        times.append(time.perf_counter() - start)
    return times


def measure_interleaved(
    fns: dict[str, Callable[[], object]], *, repeats: int, warmup: int = 1
) -> dict[str, list[float]]:
    """Like :func:`measure` for several functions, alternating them run by run, so that a
    slow drift of the machine (other load, thermal) hits all of them alike: the ratios
    between them are what these benchmarks report."""
    for fn in fns.values():
        for _ in range(warmup):
            fn()
    times: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            times[name] += measure(fn, repeats=1, warmup=0)
    return times


def rate(work: float, times: list[float]) -> tuple[float, float]:
    """``(median, spread)`` of ``work / t``; spread = (max - min) / 2 of the rates."""
    rates = [work / t for t in times]
    return statistics.median(rates), (max(rates) - min(rates)) / 2


def peak_rss_mb() -> float:
    """Peak resident memory of this process so far, in MB (Linux reports KB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def machine() -> str:
    import tensordict
    import torchrl

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    gpu = torch.cuda.get_device_name(0) if torch.cuda.is_available() else "no GPU"
    return (
        f"{cpu}, {os.cpu_count()} cores, torch threads {torch.get_num_threads()}, {gpu}; "
        f"python {platform.python_version()}, torch {torch.__version__}, "
        f"torchrl {torchrl.__version__}, tensordict {tensordict.__version__}"
    )


def row(name: str, median: float, spread: float, unit: str) -> str:
    return f"| {name} | {median:,.0f} | ±{spread:,.0f} | {unit} |"


TABLE_HEADER = "| benchmark | median | spread | unit |\n|---|---:|---:|---|"


def print_header(blank_line: bool = False) -> None:
    """Print the machine line and the table header; keep TorchRL's INFO lines (buffer set-up)
    out of the table that follows."""
    logging.getLogger("torchrl").setLevel(logging.WARNING)
    print(machine())
    if blank_line:
        print()
    print(TABLE_HEADER)


def grid_arguments(
    description: str,
    argv=None,
    compile_flag: bool = False,
    envs: tuple[int, ...] = (256, 4096),
    links: bool = False,
) -> argparse.Namespace:
    """``--envs`` (default ``envs``), ``--uavs``, ``--repeats`` (and ``--compile``, and with
    ``links`` ``--links``, the link models, default every one): the grid a benchmark sweeps."""
    from uav_marl.envs.links import LINK_MODELS

    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--envs", type=int, nargs="+", default=list(envs))
    parser.add_argument("--uavs", type=int, nargs="+", default=[6])
    parser.add_argument("--repeats", type=int, default=5)
    if compile_flag:
        parser.add_argument("--compile", action="store_true", help="add torch.compile rows")
    if links:
        parser.add_argument(
            "--links", nargs="+", choices=sorted(LINK_MODELS), default=list(LINK_MODELS)
        )
    return parser.parse_args(argv)


def compose_config(overrides: list[str]):
    """The typed ``Config`` that ``uav-marl-train *overrides`` runs with."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from uav_marl.config import CONF_DIR, register_configs

    register_configs()
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        return OmegaConf.to_object(compose("config", overrides=list(overrides)))


def make_setup(
    num_envs: int,
    n_uavs: int,
    *,
    max_steps: int = 100,
    algo=None,
    device: torch.device | str = "cpu",
    seed: int = 0,
    compile: bool = False,
):
    """``(env, actor, loss)`` as ``uav-marl-train`` builds them for ``algo`` (default: MAT)
    with its default model (``compile``: the config's ``compile=true``, env step and MAT
    forward compiled)."""
    from uav_marl.algorithms import MATConfig
    from uav_marl.builders import make_env, make_loss
    from uav_marl.config import EnvConfig

    device = torch.device(device)
    algo = algo or MATConfig()
    model = algo.model_type()
    env = make_env(
        EnvConfig(n_uavs=n_uavs, max_steps=max_steps),
        algo,
        model,
        num_envs=num_envs,
        device=device,
        seed=seed,
        compile=compile,
    )
    loss = make_loss(
        algo, model, obs_dim=env.base_env.obs_dim, n_agents=n_uavs, device=device, compile=compile
    )
    return env, loss.actor_network, loss
