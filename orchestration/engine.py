"""Where studies run: a Dask distributed cluster, a local one of processes by default.

Sweeps, the black-box baselines and multi-seed training hand their independent tasks to an
:class:`Engine` and get results back as they complete. The engine owns nothing of the
simulation: a task is a picklable function and its argument, run in a worker process; what a
worker keeps between tasks (the loaded FMUs, reset between points instead of re-extracted) is
the task's business, through :func:`worker_cache`.

``Engine()`` starts a ``distributed.LocalCluster`` with one single-threaded worker process per
core; ``Engine(workers=N)`` with N; ``Engine(scheduler="tcp://host:8786")`` connects to a running
cluster instead, with no other change. Dask resubmits the tasks of a worker that dies, so every
task completes exactly once as long as some worker lives, unless its own workers keep dying: after
the scheduler's ``allowed-failures`` (3 by default) Dask gives the task up (``KilledWorker``), and
a caller that can say what such a task gives (:meth:`Engine.map`'s ``lost``) goes on without it.
"""

from __future__ import annotations

import logging
import os
import socket
import struct
from collections.abc import Callable, Iterable, Iterator
from typing import Any, TypeVar

Item = TypeVar("Item")
Result = TypeVar("Result")

SCHEDULER_DEADLINE = 10.0
"""Seconds a ``scheduler`` has to answer as Dask does, and then to take the client."""
MAX_HANDSHAKE = 2**20
"""Bytes a Dask scheduler's first message (its handshake, some 60) takes at most."""

_CACHE: dict[Any, Any] = {}


def worker_cache(key: Any, make: Callable[[], Result]) -> Result:
    """What this worker process made for ``key`` earlier, made by ``make()`` on first use.

    A worker runs many tasks; a task keeps here what is costly to make again (an execution
    with its FMUs loaded and initialized), keyed by everything it depends on.
    """
    if key not in _CACHE:
        _CACHE[key] = make()
    return _CACHE[key]


def set_dask_logging(verbose: bool) -> None:
    """Show Dask's INFO log (its cluster's every start and stop) only when ``verbose``. Dask's
    import sets its loggers' levels, so it is imported here first, before they are set."""
    import distributed

    logging.getLogger(distributed.__name__).setLevel(logging.INFO if verbose else logging.WARNING)


class NotAScheduler(Exception):
    """The address given as a Dask scheduler is not one, or does not answer within the deadline."""


def check_scheduler(address: str, deadline: float) -> None:
    """Raise :class:`NotAScheduler`, naming ``address`` (``tcp://HOST:PORT`` or ``HOST:PORT``),
    unless it sends what a Dask scheduler sends first, the length of its handshake, within
    ``deadline`` seconds. An HTTP server (the dashboard's port) waits for a request, and Dask's
    client would wait with it, or read its reply as a length of exabytes. Other schemes (tls://,
    ucx://) are left to Dask."""
    scheme, _, rest = address.rpartition("://")
    if scheme not in ("", "tcp"):
        return
    host, _, port = rest.rpartition(":")
    if not host or not port.isdigit():
        raise NotAScheduler(f"{address}: expected tcp://HOST:PORT, such as tcp://127.0.0.1:8786")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=deadline) as peer:
            head = peer.recv(8, socket.MSG_WAITALL)
    except TimeoutError:
        raise NotAScheduler(f"{address} did not answer as a Dask scheduler within {deadline:g} s (a "
                            "scheduler listens on 8786 by default, its dashboard on 8787)") from None
    except OSError as error:
        raise NotAScheduler(f"cannot reach a Dask scheduler at {address}: {error.strerror or error}") from None
    if len(head) < 8 or not 0 < struct.unpack("<Q", head)[0] <= MAX_HANDSHAKE:
        raise NotAScheduler(f"{address} does not answer as a Dask scheduler: it sent {head!r} first")


class Engine:
    """A Dask client on a local cluster of processes, or on an existing cluster.

    :param workers: worker processes of the local cluster (default: the number of cores).
    :param scheduler: address of an existing Dask scheduler; ``workers`` is then ignored. One that
        does not answer as Dask within :data:`SCHEDULER_DEADLINE` raises :class:`NotAScheduler`.
    """

    def __init__(self, workers: int | None = None, scheduler: str | None = None) -> None:
        from distributed import Client, LocalCluster

        if workers is not None and workers < 1:
            raise ValueError(f"workers = {workers!r}: at least one worker is needed")
        self._cluster = None
        if scheduler is None:
            self._cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                                         processes=True, dashboard_address=":0")  # any free port
            self._client = Client(self._cluster)
        else:
            check_scheduler(scheduler, SCHEDULER_DEADLINE)
            self._client = Client(scheduler, timeout=SCHEDULER_DEADLINE)

    @property
    def workers(self) -> int:
        """Worker processes connected now."""
        return len(self._client.scheduler_info()["workers"])

    def map(self, function: Callable[[Item], Result], items: Iterable[Item],
            lost: Callable[[Item, Exception], Result] | None = None) -> Iterator[tuple[int, Result]]:
        """Run ``function(item)`` for every item on the workers; yield ``(index, result)`` as each
        completes (in any order). An exception inside a task propagates here and cancels the
        rest: tasks that can fail for one item should return their failure instead (a sweep's
        ``failed`` row). So does a task whose workers kept dying (a crash in an FMU takes its
        process down), unless ``lost(item, error)`` says what it gives instead."""
        from distributed import as_completed
        from distributed.scheduler import KilledWorker

        items = list(items)
        futures = {self._client.submit(function, item, pure=False): index for index, item in enumerate(items)}
        try:
            for future in as_completed(futures):
                index = futures[future]
                try:
                    result = future.result()
                except KilledWorker as error:
                    if lost is None:
                        raise
                    result = lost(items[index], error)
                yield index, result
        finally:  # a failure, or a caller that stops early: the rest need not run
            unfinished = [future for future in futures if not future.done()]
            if unfinished:  # (a round trip to the scheduler: only when there is something to stop)
                self._client.cancel(unfinished)

    def close(self) -> None:
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()

    def __enter__(self) -> Engine:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()
