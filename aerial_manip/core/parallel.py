"""The one seam through which sweeps run their cases: any
``concurrent.futures.Executor``.

``map_ordered(fn, items)`` runs serially in this process;
``map_ordered(fn, items, make_executor("process", max_workers=2))`` on a
local process pool. A Dask cluster plugs in the same way without this
package depending on Dask: ``distributed.Client(...).get_executor()``
returns a ``concurrent.futures.Executor``, pass it as ``executor``.

``executor_scope(workers=..., scheduler=...)`` is what the command line uses: it
connects to a Dask scheduler (``connect_scheduler``) or starts a process pool, and
shuts either down afterwards (``shutdown_executor``; after an interruption busy
workers are ended or their tasks cancelled, not awaited).

For anything but the serial path ``fn`` and every item must be picklable:
``fn`` a module-level function, items plain data or dataclasses. Results
come back in item order whatever the order of completion, so a sweep gives
the same list serially and in parallel.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import socket
import threading
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from typing import TypeVar

from aerial_manip.core.config import ConfigError, check_in, check_int

__all__ = [
    "DASK_DEFAULT_PORT",
    "EXECUTOR_KINDS",
    "SCHEDULER_TIMEOUT_S",
    "ProcessPool",
    "SerialExecutor",
    "connect_scheduler",
    "executor_scope",
    "iterate_ordered",
    "make_executor",
    "map_ordered",
    "shutdown_executor",
]

Item = TypeVar("Item")
Result = TypeVar("Result")

# Kinds accepted by make_executor.
EXECUTOR_KINDS = ("serial", "process")
# How long a Dask scheduler has to answer, s.
SCHEDULER_TIMEOUT_S = 3.0
# Dask's default scheduler port, when an address gives none.
DASK_DEFAULT_PORT = 8786


def map_ordered(fn: Callable[[Item], Result], items: Iterable[Item], executor: Executor | None = None) -> list[Result]:
    """``[fn(item) for item in items]``, on ``executor`` if given.

    With an executor the calls are submitted all at once and collected in
    item order; the first exception raised by a call is re-raised here (the
    remaining futures are cancelled where they have not started).
    """
    return list(iterate_ordered(fn, items, executor))


def iterate_ordered(
    fn: Callable[[Item], Result], items: Iterable[Item], executor: Executor | None = None
) -> Iterator[Result]:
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


def _report_pid(pids) -> None:
    """A pool worker's initializer: tells the pool its process id."""
    pids.put(os.getpid())


class ProcessPool(ProcessPoolExecutor):
    """A ``ProcessPoolExecutor`` of *spawned* workers that knows its workers' process ids
    (each sends it as it starts, from the pool's initializer), so that ``terminate_workers()``
    can end them, busy or not, through public calls (``os.kill``): what Python 3.14's
    ``ProcessPoolExecutor.terminate_workers()`` does, on the Pythons before it too."""

    def __init__(self, max_workers: int | None = None):
        context = multiprocessing.get_context("spawn")
        self._pid_queue = context.SimpleQueue()
        self._known_pids: set[int] = set()
        super().__init__(
            max_workers=max_workers, mp_context=context, initializer=_report_pid, initargs=(self._pid_queue,)
        )

    def worker_pids(self) -> set[int]:
        """The process ids of the workers started so far."""
        while not self._pid_queue.empty():
            self._known_pids.add(self._pid_queue.get())
        return set(self._known_pids)

    def terminate_workers(self) -> None:
        """Ends every worker at once (SIGTERM), busy or not; the calls in flight fail with
        ``BrokenProcessPool`` and ``shutdown`` no longer waits for them."""
        for pid in self.worker_pids():
            with contextlib.suppress(ProcessLookupError):  # it had ended already
                os.kill(pid, signal.SIGTERM)


def make_executor(kind: str = "serial", max_workers: int | None = None) -> Executor:
    """An executor for map_ordered.

    ``"serial"``: a SerialExecutor (runs in this process; ``max_workers``
    is ignored). ``"process"``: a ``ProcessPool`` of ``max_workers`` (None:
    one per CPU) whose workers are *spawned*, not forked, so that no thread
    state of the parent (Drake, BLAS) is copied into them; as with any
    spawning pool, a script that creates one must do so under
    ``if __name__ == "__main__":``. Use it as a context manager
    (``with make_executor("process") as ex: ...``) so that the workers are
    shut down."""
    check_in("make_executor.kind", kind, EXECUTOR_KINDS)
    if max_workers is not None:
        check_int("make_executor.max_workers", max_workers, low=1)
    if kind == "serial":
        return SerialExecutor()
    return ProcessPool(max_workers=max_workers)


def shutdown_executor(executor: Executor, *, cancel: bool = False) -> None:
    """Shuts ``executor`` down, waiting for its calls; ``cancel``: drops the calls not yet
    done instead (the busy workers of a pool with ``terminate_workers``, as ``ProcessPool``
    and Python 3.14's ``ProcessPoolExecutor``, are ended; another pool's are awaited).

    Not every Executor takes ``Executor.shutdown``'s ``cancel_futures``:
    ``distributed``'s ``ClientExecutor.shutdown(wait)`` has no such argument, and there
    ``wait=False`` is what cancels the tasks. So a process pool gets
    ``cancel_futures`` and every other executor only ``wait``."""
    if isinstance(executor, ProcessPoolExecutor):
        terminate = getattr(executor, "terminate_workers", None)
        if cancel and terminate is not None:
            terminate()
        executor.shutdown(wait=True, cancel_futures=cancel)
    else:
        executor.shutdown(wait=not cancel)


def connect_scheduler(address: str, *, timeout_s: float = SCHEDULER_TIMEOUT_S, path: str = "scheduler"):
    """A ``distributed.Client`` of the Dask scheduler at ``address`` (``[tcp://]HOST[:PORT]``,
    port DASK_DEFAULT_PORT if none). ConfigError, its message starting with ``path`` (the
    option or field that gave the address), when the address is malformed, dask.distributed
    is missing, or nothing answers as a Dask scheduler within ``timeout_s`` (a plain TCP
    connect first: a closed port fails at once, without Dask's retries)."""
    failure = f"{path}: no Dask scheduler answered at {address} within {timeout_s:g} s"
    scheme, _, rest = address.rpartition("://")
    if scheme in ("", "tcp", "tls"):
        host, colon, port = rest.rpartition(":")
        if not colon or "]" in port:  # no port (or an IPv6 address without one)
            host, port = rest, str(DASK_DEFAULT_PORT)
        if not host or not port.isdigit():
            raise ConfigError(f"{path}: expected [tcp://]HOST[:PORT], got {address!r}")
        try:
            socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s).close()
        except OSError as error:
            raise ConfigError(f"{failure} ({error.strerror or error})") from None
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError(f"{path}: needs dask.distributed (pip install 'aerial-manip[dask]')") from None
    # Dask's timeout covers the connect, not the handshake: a server that accepts and then
    # says nothing would hang the Client for good. So it is made in a daemon thread and
    # abandoned (closed if it ever comes) after the timeout.
    box, abandoned = {}, threading.Event()

    def connect():
        try:
            client = Client(address, timeout=f"{timeout_s}s")
        except Exception as error:  # noqa: BLE001 (re-raised below, in the caller's thread)
            box["error"] = error
            return
        if abandoned.is_set():
            client.close()
        box["client"] = client

    thread = threading.Thread(target=connect, name="scheduler-connect", daemon=True)
    thread.start()
    thread.join(timeout_s + 1.0)  # s: Dask's own connect timeout, then a margin
    if thread.is_alive():
        abandoned.set()
        raise ConfigError(f"{failure} (it accepts connections but does not answer as a Dask scheduler)")
    error = box.get("error")
    if isinstance(error, (OSError, ValueError)):  # TimeoutError is an OSError; ValueError: a bad address
        raise ConfigError(f"{failure} ({str(error).splitlines()[0] if str(error) else type(error).__name__})")
    if error is not None:
        raise error
    return box["client"]


@contextlib.contextmanager
def executor_scope(
    *,
    workers: int = 1,
    scheduler: str | None = None,
    stop: Callable[[], object] | None = None,
    scheduler_path: str = "scheduler",
) -> Iterator[Executor | None]:
    """``with executor_scope(...) as executor``: the executor of the Dask scheduler at
    ``scheduler`` (see connect_scheduler; ``scheduler_path`` names it in errors), else a
    spawned process pool of ``workers`` when ``workers`` > 1, else None (run in this
    process). Shut down on leaving: the calls are awaited, unless the block raised or
    ``stop()`` returns a reason (an interruption), then they are cancelled and a pool's
    busy workers ended. The client of a scheduler is closed; the cluster is not touched."""
    client = executor = None
    if scheduler:
        client = connect_scheduler(scheduler, path=scheduler_path)
        executor = client.get_executor()
    elif workers > 1:
        executor = make_executor("process", max_workers=workers)
    cancel = True
    try:
        yield executor
        cancel = stop is not None and bool(stop())
    finally:
        try:
            if executor is not None:
                shutdown_executor(executor, cancel=cancel)
        finally:
            if client is not None:
                client.close()
