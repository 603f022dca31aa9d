"""Worker processes that survive a dying worker (out of memory, a crash in a library).

:func:`map_surviving` runs ``fn(item)`` for every item in a spawned process pool, at
most ``jobs`` at a time. A worker that dies breaks a ``ProcessPoolExecutor``: every
call in flight fails with ``BrokenProcessPool``. Then the pool is restarted for the
items not yet started, and each item that was in flight is retried once, alone in a
one-worker pool, so that a second death is its own: that item is reported lost (with
how the worker died) and the others go on.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from rollpipe.pipeline.executor import ONE_THREAD

__all__ = ["LocalPool", "map_surviving", "single_threaded_children"]


class LocalPool:
    """The local executor (``--executor local``): :func:`map_surviving` with ``jobs``
    spawned workers, each with one BLAS thread (:func:`single_threaded_children`)."""

    name = "local pool"

    def __init__(self, jobs: int) -> None:
        self.jobs = jobs

    def map(
        self,
        fn: Callable[[Any], Any],
        items: list[Any],
        on_done: Callable[[Any, Any], None],
        on_lost: Callable[[Any, str], None],
    ) -> None:
        map_surviving(fn, items, self.jobs, on_done, on_lost)

    def close(self) -> None:
        """Nothing to release: each :func:`map_surviving` call has its own pool."""


def map_surviving(
    fn: Callable[[Any], Any],
    items: list[Any],
    jobs: int,
    on_done: Callable[[Any, Any], None],
    on_lost: Callable[[Any, str], None],
) -> None:
    """Call ``fn(item)`` in worker processes; ``on_done(item, result)`` as each ends.

    ``fn`` must be picklable (a module-level function or a ``functools.partial`` of
    one): the workers are spawned. An item whose worker died twice (or whose call
    raised) gets ``on_lost(item, why)``, ``why`` one line.
    """
    queue = deque(items)
    while queue:
        suspects = _drain(fn, queue, jobs, on_done, on_lost)
        for item, _ in suspects:  # retried alone: if it dies again, it was this one
            again = _drain(fn, deque([item]), 1, on_done, on_lost)
            if again:
                on_lost(item, f"the worker process died twice on it ({again[0][1]})")


def _drain(fn, queue: deque, jobs: int, on_done, on_lost) -> list:  # noqa: ANN001
    """Run the queue's items until it is empty or the pool breaks; return what was in
    flight when it broke, as ``(item, how a worker died)``."""
    in_flight: dict[Future, Any] = {}
    broken: list = []
    with (
        single_threaded_children(),
        ProcessPoolExecutor(
            max_workers=jobs, mp_context=multiprocessing.get_context("spawn")
        ) as pool,
    ):
        processes: list = []
        refused = False  # the pool broke before a call we were about to submit
        while (queue or in_flight) and not (broken or refused):
            while queue and len(in_flight) < jobs:
                item = queue.popleft()
                try:
                    in_flight[pool.submit(fn, item)] = item
                except BrokenProcessPool:
                    queue.appendleft(item)  # not started: it goes to the next pool
                    refused = True
                    break
                processes = list((getattr(pool, "_processes", None) or {}).values()) or processes
            if refused or not in_flight:
                continue
            done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
            for future in done:
                item = in_flight.pop(future)
                try:
                    result = future.result()
                except BrokenProcessPool:
                    broken.append(item)
                    continue
                except Exception as exc:  # noqa: BLE001 - the call itself failed (e.g. pickling)
                    on_lost(item, f"{type(exc).__name__}: {exc}")
                    continue
                on_done(item, result)
        if broken or refused:
            for future, item in in_flight.items():  # broken too, once they are collected
                try:
                    result = future.result()
                except BrokenProcessPool:
                    broken.append(item)
                    continue
                except Exception as exc:  # noqa: BLE001
                    on_lost(item, f"{type(exc).__name__}: {exc}")
                    continue
                on_done(item, result)
            pool.shutdown(wait=True, cancel_futures=True)
    how = _how_it_died(processes) if broken else ""
    return [(item, how) for item in broken]


def _how_it_died(processes: list) -> str:
    codes = [p.exitcode for p in processes if p.exitcode not in (None, 0)]
    if not codes:
        return "it exited without a result"
    code = codes[0]
    if code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        return f"killed by {name}"
    return f"exit code {code}"


@contextlib.contextmanager
def single_threaded_children() -> Iterator[None]:
    """Environment for spawned workers: BLAS / OpenMP pools of one thread (N processes
    x N threads thrash 2 cores). A spawned worker is a fresh interpreter that inherits
    it, so the variables are set before it imports numpy."""
    saved = {n: os.environ.get(n) for n in ONE_THREAD}
    os.environ.update(ONE_THREAD)
    try:
        yield
    finally:
        for n, v in saved.items():
            if v is None:
                os.environ.pop(n, None)
            else:
                os.environ[n] = v
