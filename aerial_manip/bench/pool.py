"""The bench's k_v sweep on a process pool (``run_bench``). A module of its own: a pool
worker imports the module of the function it runs, and this one imports only the sweep."""

from __future__ import annotations

import os
import time

import numpy as np

from aerial_manip.core.config import Scenario
from aerial_manip.core.parallel import make_executor
from aerial_manip.core.timing import stats as _stats
from aerial_manip.core.timing import timed as _timed
from aerial_manip.studies.sweeps import kv_eigenvalues


def _worker_pid() -> int:
    """A pool worker's process id. Running it imports this module in the worker, and with
    it the sweep (Drake, the hover loop: what a cold worker spends its seconds on)."""
    return os.getpid()


def pooled_kv_sweep(values, repeat: int, *, warm: bool) -> tuple[dict, float | None]:
    """(wall time stats, s, of ``kv_eigenvalues`` over ``values`` split between the 2 workers
    of a process pool; the pool's start, s, or None). Not ``warm`` (the full bench): each
    run starts its own pool, so the figure includes spawning the workers (Drake's import).
    ``warm`` (--quick): one pool, started and warmed first (until both workers have
    imported the sweep; that time is ``pool start``), then timed ``repeat`` times: three
    spawns would be most of the quick bench."""

    def sweep_on(executor):
        return [
            f.result()
            for f in [executor.submit(kv_eigenvalues, Scenario(), chunk) for chunk in np.array_split(values, 2)]
        ]

    def fresh_pool():
        with make_executor("process", max_workers=2) as executor:
            return sweep_on(executor)

    if not warm:
        times, _ = _timed(fresh_pool, repeat)
        return _stats(times), None
    start = time.perf_counter()
    with make_executor("process", max_workers=2) as executor:
        ready: set[int] = set()
        while len(ready) < 2:  # a worker still importing takes no task; the other one takes both
            ready |= {f.result() for f in [executor.submit(_worker_pid) for _ in range(2)]}
            time.sleep(0.05 if len(ready) < 2 else 0.0)
        pool_start_s = time.perf_counter() - start
        times, _ = _timed(lambda: sweep_on(executor), repeat)
    return _stats(times), pool_start_s
