"""The one seam through which sweeps run their cases: any
``concurrent.futures.Executor``.

``map_ordered(fn, items)`` runs serially in this process;
``map_ordered(fn, items, make_executor("process", max_workers=2))`` on a
local process pool. A Dask cluster plugs in the same way without this
package depending on Dask: ``distributed.Client(...).get_executor()``
returns a ``concurrent.futures.Executor``, pass it as ``executor``.

For anything but the serial path ``fn`` and every item must be picklable:
``fn`` a module-level function, items plain data or dataclasses. Results
come back in item order whatever the order of completion, so a sweep gives
the same list serially and in parallel.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from typing import Callable, Iterable, Iterator, TypeVar

__all__ = ["EXECUTOR_KINDS", "SerialExecutor", "iterate_ordered", "make_executor",
           "map_ordered"]

Item = TypeVar("Item")
Result = TypeVar("Result")

# Kinds accepted by make_executor.
EXECUTOR_KINDS = ("serial", "process")


def map_ordered(fn: Callable[[Item], Result], items: Iterable[Item],
                executor: Executor | None = None) -> list[Result]:
    """``[fn(item) for item in items]``, on ``executor`` if given.

    With an executor the calls are submitted all at once and collected in
    item order; the first exception raised by a call is re-raised here (the
    remaining futures are cancelled where they have not started).
    """
    return list(iterate_ordered(fn, items, executor))


def iterate_ordered(fn: Callable[[Item], Result], items: Iterable[Item],
                    executor: Executor | None = None) -> Iterator[Result]:
    """``map_ordered`` as a generator: each result as soon as it and every one before it
    are done (a progress display), in item order."""
    items = list(items)
    if executor is None:
        for item in items:
            yield fn(item)
        return
    futures = [executor.submit(fn, item) for item in items]
    try:
        for future in futures:
            yield future.result()
    finally:
        for future in futures:
            future.cancel()


class SerialExecutor(Executor):
    """An Executor that runs each call in this process as it is submitted
    (the serial path, behind the same interface as a pool). An exception
    of the call is stored in its future and re-raised by ``result()``, as
    every Executor does."""

    def submit(self, fn, /, *args, **kwargs) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as error:  # re-raised by result(), not hidden
            future.set_exception(error)
        return future


def make_executor(kind: str = "serial", max_workers: int | None = None
                  ) -> Executor:
    """An executor for map_ordered.

    ``"serial"``: a SerialExecutor (runs in this process; ``max_workers``
    is ignored). ``"process"``: a ``ProcessPoolExecutor`` of
    ``max_workers`` (None: one per CPU) whose workers are *spawned*, not
    forked, so that no thread state of the parent (Drake, BLAS) is copied
    into them; as with any spawning pool, a script that creates one must
    do so under ``if __name__ == "__main__":``. Use it as a context
    manager (``with make_executor("process") as ex: ...``) so that the
    workers are shut down."""
    if kind not in EXECUTOR_KINDS:
        raise ValueError(
            f"make_executor.kind must be one of {EXECUTOR_KINDS}, got "
            f"{kind!r}")
    if max_workers is not None and (
            isinstance(max_workers, bool) or not isinstance(max_workers, int)
            or max_workers < 1):
        raise ValueError(
            f"make_executor.max_workers must be None or an int >= 1, got "
            f"{max_workers!r}")
    if kind == "serial":
        return SerialExecutor()
    return ProcessPoolExecutor(
        max_workers=max_workers,
        mp_context=multiprocessing.get_context("spawn"))
