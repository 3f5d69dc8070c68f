"""How many CPU threads a training job runs, and a watch that says when the machine is
oversubscribed.

Torch's CPU ops run on an OpenMP team whose threads wait for each other at the end of every
parallel region; with more threads than free cores a region waits for a thread the OS has
descheduled, and a job beside one busy core trains at a quarter of its speed. So a job with
``experiment.torch_threads=0`` (auto) takes its threads from the cores it may use, not from
the machine's count:

- the cores of its CPU affinity (``os.sched_getaffinity``: a container's cpuset, Slurm's
  allocation, ``taskset``), bounded by a cgroup CPU quota (``cpu.max``) where one is set;
- in a multirun whose jobs share the machine, the launcher's share of them
  (:func:`launcher_share`);
- less the cores other processes keep busy when the job starts
  (:class:`~uav_marl.cpus.CpuLoad`, from ``/proc/stat``), so that a run started beside a
  busy core runs one thread fewer.

The choice is said in ``train.log``, stored in the checkpoint's config and reused by a resume
(the thread count changes float summation order: a resume on the same count repeats the
uninterrupted run bit for bit). ``experiment.torch_threads=N`` pins it. The gradient workers
(``algo.gradient_workers=0``) follow the torch threads, so they fit the same budget.

:class:`SpeedWatch` warns once in ``train.log`` when the iterations fall well below the
speed of the run's own first ones, or other processes keep the cores busy beside its threads.
"""

from __future__ import annotations

import logging
import math
import statistics
from dataclasses import dataclass

from uav_marl.cpus import CpuLoad

log = logging.getLogger("uav_marl.train")

# The start's load is measured over at least this long (training's own set-up overlaps it).
START_WINDOW_S = 0.25


def launcher_share(launcher, cores: int) -> int | None:
    """Threads for one job of a multirun whose jobs share ``cores``, or None when one job runs
    at a time (the basic launcher).

    ``launcher`` is the Hydra launcher config: joblib runs ``n_jobs`` jobs at once (-1: one per
    core), so each gets ``cores // n_jobs`` threads; submitit (local or Slurm) gives each job
    ``cpus_per_task`` cores (1 when unset: Slurm's default, and submitit_local starts every job
    at once); Ray reserves ``ray.remote.num_cpus`` per job (Ray's default: 1).
    """
    target = str(launcher.get("_target_", "")) if launcher is not None else ""
    if target.endswith("JoblibLauncher"):
        n_jobs = launcher.get("n_jobs", -1)
        n_jobs = cores if n_jobs is None or n_jobs < 1 else n_jobs
        return max(1, cores // n_jobs) if n_jobs > 1 else None
    if "submitit_launcher" in target:
        return launcher.get("cpus_per_task") or 1
    if target.endswith("RayLauncher"):
        remote = (launcher.get("ray") or {}).get("remote") or {}
        return int(remote.get("num_cpus") or 1)
    return None


@dataclass
class ThreadChoice:
    """The torch thread count of a run and why, as said in ``train.log``."""

    threads: int
    reason: str


def choose_threads(
    requested: int,
    *,
    cores: int,
    share: int | None = None,
    other_load: float | None = None,
    resumed: int | None = None,
) -> ThreadChoice:
    """Torch threads for a job.

    Args:
        requested: ``experiment.torch_threads`` (>= 1 pins it; 0: auto).
        cores: :func:`usable_cores`.
        share: the multirun launcher's share (:func:`launcher_share`), or None.
        other_load: cores other processes keep busy at the start (:class:`CpuLoad`), or None.
        resumed: the count the resumed checkpoint's run chose (reused for an exact resume).
    """
    if requested < 0:
        raise ValueError(f"experiment.torch_threads must be an integer >= 0, got {requested}")
    if requested:
        note = f" (more than the {cores} usable cores)" if requested > cores else ""
        return ThreadChoice(requested, f"experiment.torch_threads={requested}{note}")
    if resumed:
        threads = min(resumed, cores)
        why = "the resumed run's count" if threads == resumed else f"{cores} usable cores"
        return ThreadChoice(threads, f"auto: {why} (resumed run chose {resumed})")
    budget = min(share, cores) if share else cores
    # A core counts as busy from 0.75 of one: a short burst of another process is not.
    busy = int(other_load + 0.25) if other_load is not None else 0
    threads = max(1, min(budget, cores - busy))
    parts = [f"{cores} usable core(s)"]
    if share:
        parts.append(f"a share of {share} per multirun job")
    if other_load is not None:
        parts.append(f"~{other_load:.1f} busy with other processes at the start")
    return ThreadChoice(threads, "auto: " + ", ".join(parts))


class SpeedWatch:
    """Warns once when a run is oversubscribed.

    Each :meth:`observe` takes an iteration's frames per second. The reference is the median
    of the run's iterations ``2 .. 1 + reference_iterations`` (the first one warms up); later,
    a median of the last ``window`` iterations below ``slow_ratio`` of it, or ``window``
    iterations in a row in which other processes (:class:`CpuLoad`) keep more cores busy than
    this run's threads leave free, gives one warning naming the setting to change.
    """

    def __init__(
        self,
        threads: int,
        cores: int,
        *,
        load: CpuLoad | None = None,
        reference_iterations: int = 5,
        window: int = 5,
        slow_ratio: float = 0.6,
    ):
        self.threads, self.cores = threads, cores
        self.load = load if load is not None else CpuLoad()
        self.reference_iterations, self.window, self.slow_ratio = (
            reference_iterations,
            window,
            slow_ratio,
        )
        self.seen: list[float] = []
        self.crowded = 0
        self.warned = False

    def observe(self, fps: float) -> str | None:
        """Record one iteration; returns the warning when this call gives it."""
        other = self.load.other()
        self.seen.append(fps)
        if self.warned:
            return None
        free = self.cores - (other or 0.0)
        self.crowded = self.crowded + 1 if other is not None and self.threads > free + 0.5 else 0
        message = None
        if self.crowded >= self.window:
            message = (
                f"the cores are oversubscribed: other processes keep ~{other:.1f} of "
                f"{self.cores} usable core(s) busy beside this run's {self.threads} torch "
                "thread(s)"
            )
        reference = self.seen[1 : 1 + self.reference_iterations]
        if message is None and len(self.seen) >= 1 + self.reference_iterations + self.window:
            ratio = statistics.median(self.seen[-self.window :]) / statistics.median(reference)
            if ratio < self.slow_ratio:
                load = f"; other processes keep ~{other:.1f} core(s) busy" if other else ""
                message = f"iterations run at {ratio:.2f}x the speed of this run's first{load}"
        if message is None:
            return None
        self.warned = True
        if self.threads > 1:
            fewer = max(1, min(self.threads - 1, math.floor(free + 0.5)))
            advice = f"experiment.torch_threads={fewer} (or fewer jobs beside it) keeps the speed"
        else:
            advice = "this run has one thread already: fewer jobs beside it keep the speed"
        text = f"{message}: {advice} (the count is never changed during a run)"
        log.warning(text)
        return text
