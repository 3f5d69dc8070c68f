"""Many episodes replayed in ns-3, in worker processes (ns-3 has one simulator per process):
:func:`replay_all`, with a progress bar over episodes.

Each worker imports ns-3 once (seconds) and replays the episodes it is handed in turn. An
episode that ns-3 cannot finish, or a worker that dies (ns-3 aborts the process on a fatal
error), stops the whole replay with a :class:`~uav_marl.netsim.ns3_replay.NetsimError` naming
the episode: nothing is returned as if complete.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import FIRST_EXCEPTION, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from tqdm.auto import tqdm

from uav_marl.netsim.ns3_replay import NetsimError, simulate
from uav_marl.netsim.options import NetsimOptions
from uav_marl.netsim.scenario import Scenario


def _replay_one(scenario: Scenario, options: NetsimOptions, index: int, record: bool) -> dict:
    try:
        return simulate(scenario, options, run=index + 1, record_positions=record)
    except NetsimError as error:
        raise NetsimError(f"episode {index}: {error}") from None


def replay_all(
    scenarios: list[Scenario],
    options: NetsimOptions,
    *,
    workers: int = 1,
    progress: bool = True,
    record_positions: bool = False,
) -> list[dict]:
    """:func:`~uav_marl.netsim.ns3_replay.simulate` of every scenario (episode ``i`` with ns-3
    run ``i + 1``), in episode order; ``workers`` processes (1: in this one)."""
    options = options.simulation_options()
    bar = tqdm(total=len(scenarios), desc=f"ns-3 {options.routing}", disable=not progress)
    try:
        if workers <= 1 or len(scenarios) == 1:
            results = []
            for i, scenario in enumerate(scenarios):
                results.append(_replay_one(scenario, options, i, record_positions))
                bar.update()
            return results
        return _in_workers(scenarios, options, workers, record_positions, bar)
    finally:
        bar.close()


def _in_workers(scenarios, options, workers, record, bar) -> list[dict]:
    results: list[dict | None] = [None] * len(scenarios)
    context = multiprocessing.get_context("spawn")  # no fork of a process torch has threaded
    with ProcessPoolExecutor(max_workers=min(workers, len(scenarios)), mp_context=context) as pool:
        pending = {
            pool.submit(_replay_one, scenario, options, i, record): i
            for i, scenario in enumerate(scenarios)
        }
        try:
            while pending:
                done, _ = wait(pending, return_when=FIRST_EXCEPTION)
                for future in done:
                    index = pending.pop(future)
                    try:
                        results[index] = future.result()
                    except BrokenProcessPool:
                        raise NetsimError(
                            f"episode {index}: the ns-3 worker process died (ns-3 aborts on a "
                            "fatal error: its message is on stderr above)"
                        ) from None
                    bar.update()
        except BaseException:
            for future in pending:
                future.cancel()
            raise
    return results
