"""Training speed on a shared machine: one job alone and beside a busy core, and a sweep of
two seeds under the basic launcher against joblib with two jobs, before and after the thread
policy of ``uav_marl.training.threads`` (issue 29).

``python -m benchmarks.shared_machine [--iterations 20] [--sweep-iterations 40]``

*before* reproduces the policy that was there: torch's default thread count (every core of
the machine; a multirun job got ``cores // n_jobs``) and GNU OpenMP's default wait (the
spin count it uses when no policy is set, ``GOMP_SPINCOUNT=300000``). *after* is the
console script as it is now (``experiment.torch_threads=0``: threads from the usable cores
less the busy ones; ``OMP_WAIT_POLICY=PASSIVE``). The busy core is a Python busy loop
started before the job and killed after it. A job's speed is the median of its logged
frames per second (iterations 2 on); ratios are against the same mode's quiet job, measured
in the same run. Prints markdown rows.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

from benchmarks.common import machine

FPS = re.compile(r" - iter (\d+) .* fps (\d+)")
SCRIPT = Path(sys.executable).with_name("uav-marl-train")
SPEED_KEYS = ["experiment.progress=false", "experiment.gif=false", "experiment.figures=false"]


# OpenMP settings of the wait-policy study (--wait-policies), each given to the job alone.
WAIT_POLICIES = {
    "libgomp's default spin (GOMP_SPINCOUNT=300000)": {"GOMP_SPINCOUNT": "300000"},
    "OMP_WAIT_POLICY=PASSIVE": {"OMP_WAIT_POLICY": "PASSIVE"},
    "GOMP_SPINCOUNT=10000": {"GOMP_SPINCOUNT": "10000"},
}


def environment(mode: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT")}
    if mode == "before":
        env["GOMP_SPINCOUNT"] = "300000"  # libgomp's spin without a policy (left alone now)
    elif mode in WAIT_POLICIES:
        env.update(WAIT_POLICIES[mode])
    return env


@contextmanager
def busy_core(on: bool):
    """A process that keeps one core busy while the block runs (when ``on``)."""
    spin = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if on else None
    try:
        time.sleep(0.5 if on else 0)
        yield
    finally:
        if spin is not None:
            spin.kill()
            spin.wait()


def train(args: list[str], mode: str, multirun: bool = False) -> float:
    """Wall seconds of one ``uav-marl-train`` call."""
    start = time.perf_counter()
    subprocess.run(
        [str(SCRIPT), *(["-m"] if multirun else []), *args, *SPEED_KEYS],
        env=environment(mode),
        check=True,
        capture_output=True,
    )
    return time.perf_counter() - start


def median_fps(run_dir: Path) -> float:
    rows = [FPS.search(line) for line in (run_dir / "train.log").read_text().splitlines()]
    return statistics.median(float(m.group(2)) for m in rows if m and int(m.group(1)) > 1)


def job_rows(experiment: str, iterations: int, root: Path) -> list[str]:
    cores = len(os.sched_getaffinity(0))
    rows, quiet = [], {}
    for busy in (False, True):
        for mode in ("before", "after"):
            run_dir = root / f"job_{mode}_{'busy' if busy else 'quiet'}"
            threads = [f"experiment.torch_threads={cores}"] if mode == "before" else []
            with busy_core(busy):
                wall = train(
                    [f"experiment={experiment}", f"experiment.iterations={iterations}",
                     "experiment.eval_episodes=0", *threads, f"hydra.run.dir={run_dir}"],
                    mode,
                )  # fmt: skip
            fps = median_fps(run_dir)
            quiet.setdefault(mode, fps)
            said = next(
                line.split(" - ", 1)[1]
                for line in (run_dir / "train.log").read_text().splitlines()
                if "torch threads" in line
            )
            rows.append(
                f"| one job, {'one other core busy' if busy else 'quiet'}, {mode} | {fps:,.0f} "
                f"| {fps / quiet[mode]:.2f} | {wall:.0f} | {said[:60]} |"
            )
    return rows


def wait_policy_rows(experiment: str, iterations: int, root: Path) -> list[str]:
    """Each OpenMP wait setting with the machine's cores as torch threads (pinned), quiet
    and beside a busy core: what the setting alone does."""
    cores = len(os.sched_getaffinity(0))
    rows, quiet = [], {}
    for busy in (False, True):
        for k, mode in enumerate(WAIT_POLICIES):
            run_dir = root / f"wait_{k}_{'busy' if busy else 'quiet'}"
            with busy_core(busy):
                train(
                    [f"experiment={experiment}", f"experiment.iterations={iterations}",
                     "experiment.eval_episodes=0", f"experiment.torch_threads={cores}",
                     f"hydra.run.dir={run_dir}"],
                    mode,
                )  # fmt: skip
            fps = median_fps(run_dir)
            quiet.setdefault(mode, fps)
            first = quiet[next(iter(WAIT_POLICIES))]
            rows.append(
                f"| {cores} threads, {mode}, {'one other core busy' if busy else 'quiet'} "
                f"| {fps:,.0f} | {fps / quiet[mode]:.2f} | | {fps / first:.2f} of the default "
                "spin, quiet |"
            )
    return rows


def sweep_rows(experiment: str, iterations: int, root: Path) -> list[str]:
    cores = len(os.sched_getaffinity(0))
    rows, serial = [], {}
    for mode in ("before", "after"):
        for launcher in ("basic", "joblib"):
            jobs = (
                ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2"] if launcher == "joblib" else []
            )
            per_job = cores // 2 if launcher == "joblib" else cores
            threads = [f"experiment.torch_threads={max(1, per_job)}"] if mode == "before" else []
            wall = train(
                [f"experiment={experiment}", f"experiment.iterations={iterations}",
                 "experiment.seed=0,1", *jobs, *threads,
                 f"hydra.sweep.dir={root / f'sweep_{mode}_{launcher}'}"],
                mode, multirun=True,
            )  # fmt: skip
            serial.setdefault(mode, wall)
            rows.append(
                f"| sweep of 2 seeds x {iterations} it, {launcher}, {mode} | {wall:.0f} "
                f"| {serial[mode] / wall:.2f} | | |"
            )
    return rows


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--experiment", default="quick")
    parser.add_argument("--iterations", type=int, default=20, help="of each single job")
    parser.add_argument("--sweep-iterations", type=int, default=40, help="of each sweep job")
    parser.add_argument("--no-sweep", action="store_true", help="only the single jobs")
    parser.add_argument(
        "--wait-policies", action="store_true", help="only the OpenMP wait-setting study"
    )
    args = parser.parse_args(argv)
    if args.wait_policies:
        header = "| case | frames/s | of quiet | | |\n|---|---:|---:|---|---|"
        studies = [(wait_policy_rows, args.iterations)]
    else:
        header = (
            "| case | frames/s (job) or wall s (sweep) | of quiet / speed-up | wall s | threads |"
            "\n|---|---:|---:|---:|---|"
        )
        studies = [(job_rows, args.iterations)]
        if not args.no_sweep:
            studies.append((sweep_rows, args.sweep_iterations))
    print(machine())
    print(header)
    with tempfile.TemporaryDirectory() as tmp:
        for study, iterations in studies:
            for row in study(args.experiment, iterations, Path(tmp)):
                print(row, flush=True)


if __name__ == "__main__":
    main()
