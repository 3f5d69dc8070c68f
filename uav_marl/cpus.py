"""The CPUs this process may use and how busy other processes keep them, without torch.

Torch-free on purpose: the console scripts read the load before torch (and its OpenMP
runtime) is imported (:mod:`uav_marl.cli`), and the training's thread choice reads it again
(:mod:`uav_marl.training.threads`).
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

PROC_STAT = Path("/proc/stat")
CGROUP_CPU_MAX = Path("/sys/fs/cgroup/cpu.max")


def affinity_cpus() -> list[int]:
    """The CPU ids this process may run on (its affinity; all of ``os.cpu_count()`` where the
    platform has no affinity call)."""
    if hasattr(os, "sched_getaffinity"):
        return sorted(os.sched_getaffinity(0))
    return list(range(os.cpu_count() or 1))


def cgroup_quota_cores(cpu_max: Path = CGROUP_CPU_MAX) -> int | None:
    """Cores a cgroup v2 CPU quota allows (``"<quota> <period>"``, rounded up), or None when
    there is no quota (``"max ..."``) or no such file."""
    try:
        quota, period = cpu_max.read_text().split()[:2]
    except (OSError, ValueError):
        return None
    if quota == "max":
        return None
    return max(1, math.ceil(int(quota) / int(period)))


def usable_cores() -> int:
    """Cores this process may use: its affinity, bounded by a cgroup quota."""
    cores = len(affinity_cpus())
    quota = cgroup_quota_cores()
    return min(cores, quota) if quota else cores


class CpuLoad:
    """Cores that *other* processes keep busy on this process's CPUs, between two calls.

    Reads the busy time of the affinity's CPUs from ``/proc/stat`` and subtracts this
    process's own CPU time (all its threads); ``other()`` is the difference over the wall time
    since the previous call, in cores. Where ``/proc/stat`` cannot be read (not Linux) it is
    None and nothing is inferred from it.
    """

    def __init__(self, cpus: list[int] | None = None, proc_stat: Path = PROC_STAT):
        self.cpus = set(affinity_cpus() if cpus is None else cpus)
        self.proc_stat = proc_stat
        self.tick = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
        self._last = self._sample()

    def _busy_seconds(self) -> float | None:
        try:
            lines = self.proc_stat.read_text().splitlines()
        except OSError:
            return None
        busy = 0
        for line in lines:
            name, *fields = line.split()
            if not name.startswith("cpu") or name == "cpu" or int(name[3:]) not in self.cpus:
                continue
            values = [int(v) for v in fields]
            idle = values[3] + (values[4] if len(values) > 4 else 0)  # idle + iowait
            busy += sum(values[:8]) - idle  # user nice system idle iowait irq softirq steal
        return busy / self.tick

    def _sample(self) -> tuple[float, float | None, float]:
        return time.monotonic(), self._busy_seconds(), time.process_time()

    def other(self, min_window_s: float = 0.0) -> float | None:
        """Cores busy with other processes since the previous call (or construction); waits
        until at least ``min_window_s`` have passed since then."""
        time.sleep(max(0.0, min_window_s - (time.monotonic() - self._last[0])))
        now = self._sample()
        (t0, busy0, own0), (t1, busy1, own1) = self._last, now
        self._last = now
        if busy0 is None or busy1 is None or t1 - t0 < 0.05:
            return None
        return max(0.0, ((busy1 - busy0) - (own1 - own0)) / (t1 - t0))
