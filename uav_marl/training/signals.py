"""Stopping a run cleanly: SIGINT (Ctrl-C) or SIGTERM (a scheduler's stop) ends the iteration
in progress, which the loop then saves."""

from __future__ import annotations

import logging
import signal
import sys
import threading
from pathlib import Path

log = logging.getLogger("uav_marl.train")


class StopAtIterationEnd:
    """SIGINT (Ctrl-C) or SIGTERM (a scheduler's stop) during training: the iteration in progress
    finishes, the loop saves it and exits with status 128 + the signal's number, so a
    checkpoint never holds a half-updated network. A second signal stops at once, without
    saving (the last periodic checkpoint stays). Installed in the main thread only."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.signal: int | None = None
        self._previous: dict[int, object] = {}

    def _handle(self, signum, frame) -> None:
        if self.signal is not None:
            raise KeyboardInterrupt
        self.signal = signum
        log.warning(
            "%s: finishing this iteration, then saving (again to stop at once, unsaved)",
            signal.Signals(signum).name,
        )

    def __enter__(self) -> StopAtIterationEnd:
        if threading.current_thread() is threading.main_thread():
            for signum in self.SIGNALS:
                self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)

    def exit_if_requested(self, iteration: int, run_dir: Path) -> None:
        if self.signal is not None:
            name = signal.Signals(self.signal).name
            log.warning("%s: saved iteration %d (resume=%s)", name, iteration, run_dir)
            print(f"{name}: saved iteration {iteration}; resume={run_dir}", file=sys.stderr)
            raise SystemExit(128 + self.signal)
