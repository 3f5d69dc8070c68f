"""The entry points, and nothing else: ``uav-marl-train`` (:mod:`~uav_marl.cli.train`),
``uav-marl-eval`` (:mod:`~uav_marl.cli.evaluate`), ``uav-marl-plot``, ``uav-marl-report`` and
``uav-marl-sweep-summary``; each also runs as ``python -m uav_marl.cli.<name>``.

Importing this package (which every entry point does before torch) chooses OpenMP's wait
policy: on a machine whose cores other processes keep busy when the command starts, it sets
``OMP_WAIT_POLICY=PASSIVE`` (a thread that waits at the end of a parallel region sleeps
instead of spinning on a core another process needs: twice the speed of a 2-thread job
beside a busy core on the 2-core CPU); on a quiet machine it leaves OpenMP's default spin,
which is ~7% faster there (``docs/sweeps.md``, "Threads"). GNU OpenMP reads the policy once,
when torch loads it, so it is chosen before torch is imported; a value already in the
environment (``OMP_WAIT_POLICY`` or ``GOMP_SPINCOUNT``) is left as it is.
"""

import os
import sys

WAIT_POLICY = "PASSIVE"
_USER_KEYS = ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT")
# Cores other processes keep busy, from which the machine counts as shared (as for threads).
SHARED_FROM_CORES = 0.75
LOAD_WINDOW_S = 0.2


def set_openmp_wait_policy(environ=os.environ, other_load: float | None = None) -> bool:
    """Set ``OMP_WAIT_POLICY=PASSIVE`` in ``environ`` when other processes keep at least
    :data:`SHARED_FROM_CORES` of this process's cores busy (``other_load``, cores; None:
    measured over :data:`LOAD_WINDOW_S`), unless the user set a wait policy or spin count;
    True if it was set here."""
    if any(key in environ for key in _USER_KEYS):
        return False
    if other_load is None:
        from uav_marl.cpus import CpuLoad  # no torch: safe before it loads

        other_load = CpuLoad().other(LOAD_WINDOW_S)
    if other_load is None or other_load < SHARED_FROM_CORES:
        return False
    environ["OMP_WAIT_POLICY"] = WAIT_POLICY
    return True


# Whether this import set it, and whether torch was still unloaded then (it has effect only so).
SET_BEFORE_TORCH = "torch" not in sys.modules
WAIT_POLICY_SET = set_openmp_wait_policy()
