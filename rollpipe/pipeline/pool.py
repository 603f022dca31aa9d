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
import functools
import multiprocessing
import os
import signal
import time
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from rollpipe.pipeline.executor import ONE_THREAD

__all__ = ["START_METHOD", "LocalPool", "map_surviving", "single_threaded_children"]

#: how worker processes start: ``spawn`` (a fresh interpreter: ~1.4 s of imports each,
#: safe whatever this process's threads hold). The fork server's children
#: (:mod:`rollpipe.serve`) set ``fork``: they are single-threaded copies of a warm
#: process whose BLAS pools were limited to one thread before numpy loaded, so a forked
#: worker starts at once, warm.
START_METHOD = "spawn"


class LocalPool:
    """The local executor (``--executor local``): :func:`map_surviving` with ``jobs``
    spawned workers, each with one BLAS thread (:func:`single_threaded_children`), and
    each call limited to ``timeout_s`` seconds of wall-clock time (None: no limit);
    ``start_method`` (else :data:`START_METHOD`): ``spawn`` or ``fork``."""

    name = "local pool"

    def __init__(
        self, jobs: int, timeout_s: float | None = None, start_method: str | None = None
    ) -> None:
        self.jobs = jobs
        self.timeout_s = timeout_s
        self.start_method = start_method

    def map(
        self,
        fn: Callable[[Any], Any],
        items: list[Any],
        on_done: Callable[[Any, Any], None],
        on_lost: Callable[[Any, str], None],
    ) -> None:
        map_surviving(fn, items, self.jobs, on_done, on_lost, self.timeout_s, self.start_method)

    def close(self) -> None:
        """Nothing to release: each :func:`map_surviving` call has its own pool."""


def map_surviving(
    fn: Callable[[Any], Any],
    items: list[Any],
    jobs: int,
    on_done: Callable[[Any, Any], None],
    on_lost: Callable[[Any, str], None],
    timeout_s: float | None = None,
    start_method: str | None = None,
) -> None:
    """Call ``fn(item)`` in worker processes; ``on_done(item, result)`` as each ends.

    ``fn`` must be picklable (a module-level function or a ``functools.partial`` of
    one): the workers are spawned. An item whose worker died twice (or whose call
    raised) gets ``on_lost(item, why)``, ``why`` one line. With ``timeout_s``, a call
    still running that many seconds after its worker began it (hung) has its worker
    killed; the other calls in flight go back to the queue, the hung item is retried
    once alone, and if it hangs (or dies) again it is lost. ``start_method``: how the
    workers start (else :data:`START_METHOD`).
    """
    drain = functools.partial(_drain, method=start_method or START_METHOD)
    queue = deque(items)
    while queue:
        suspects, hung = drain(fn, queue, jobs, on_done, on_lost, timeout_s)
        for item, how in suspects:  # retried alone: if it dies again, it was this one
            again, again_hung = drain(fn, deque([item]), 1, on_done, on_lost, timeout_s)
            if again:
                on_lost(item, f"the worker process died twice on it ({again[0][1]})")
            elif again_hung:
                on_lost(item, f"the worker process died on it ({how}), then {_past(timeout_s)}")
        for item in hung:
            again, again_hung = drain(fn, deque([item]), 1, on_done, on_lost, timeout_s)
            if again_hung:
                on_lost(item, f"{_past(timeout_s)}, twice (hung?)")
            elif again:
                on_lost(
                    item,
                    f"{_past(timeout_s)}; retried, the worker process died on it ({again[0][1]})",
                )


def _past(timeout_s: float | None) -> str:
    return f"it ran past the run timeout of {timeout_s:g} s and its worker was killed"


def _drain(
    fn, queue: deque, jobs: int, on_done, on_lost, timeout_s=None, method="spawn"
) -> tuple[list, list]:  # noqa: ANN001
    """Run the queue's items until it is empty or the pool breaks; return what was in
    flight when it broke, as ``(item, how a worker died)``, and the items whose call
    ran past ``timeout_s`` (their workers killed; the other calls in flight are put
    back at the head of the queue)."""
    in_flight: dict[Future, Any] = {}
    broken: list = []
    hung: list = []
    ctx = multiprocessing.get_context(method)
    starts = ctx.SimpleQueue() if timeout_s else None  # (call, worker pid, start time)
    keys: dict[Future, int] = {}
    began: dict[int, tuple[int, float]] = {}
    with (
        single_threaded_children(),
        ProcessPoolExecutor(
            max_workers=jobs,
            mp_context=ctx,
            initializer=_init_worker if starts else None,
            initargs=(starts,) if starts else (),
        ) as pool,
    ):
        processes: list = []
        refused = False  # the pool broke before a call we were about to submit
        while (queue or in_flight) and not (broken or refused or hung):
            while queue and len(in_flight) < jobs:
                item = queue.popleft()
                key = len(keys)
                try:
                    future = pool.submit(_timed, fn, key, item) if starts else pool.submit(fn, item)
                except BrokenProcessPool:
                    queue.appendleft(item)  # not started: it goes to the next pool
                    refused = True
                    break
                in_flight[future], keys[future] = item, key
                processes = list((getattr(pool, "_processes", None) or {}).values()) or processes
            if refused or not in_flight:
                continue
            poll = None if not timeout_s else min(1.0, max(0.02, timeout_s / 20))
            done, _ = wait(in_flight, timeout=poll, return_when=FIRST_COMPLETED)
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
            if starts is not None and not broken:
                hung = _kill_overdue(starts, began, in_flight, keys, timeout_s)
        if broken or refused or hung:
            for future, item in in_flight.items():  # broken too, once they are collected
                try:
                    result = future.result()
                except BrokenProcessPool:
                    # we killed a hung worker: the others were not at fault, start again
                    (queue.appendleft if hung else broken.append)(item)
                    continue
                except Exception as exc:  # noqa: BLE001
                    on_lost(item, f"{type(exc).__name__}: {exc}")
                    continue
                on_done(item, result)
            pool.shutdown(wait=True, cancel_futures=True)
    how = _how_it_died(processes) if broken else ""
    return [(item, how) for item in broken], hung


def _kill_overdue(starts, began: dict, in_flight: dict, keys: dict, timeout_s: float) -> list:  # noqa: ANN001
    """Kill the workers of calls running longer than ``timeout_s``; their items (taken
    out of ``in_flight``)."""
    while not starts.empty():
        key, pid, t0 = starts.get()
        began[key] = (pid, t0)
    now, hung = time.monotonic(), []
    for future in list(in_flight):
        pid, t0 = began.get(keys[future], (None, now))
        if pid is not None and now - t0 > timeout_s and not future.done():
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
            hung.append(in_flight.pop(future))
    return hung


_STARTS: list = []


def _init_worker(starts) -> None:  # noqa: ANN001
    _STARTS.append(starts)


def _timed(fn: Callable[[Any], Any], key: int, item: Any) -> Any:
    """``fn(item)`` in a worker, after telling the parent which process began it when
    (CLOCK_MONOTONIC is one clock for every process of the machine)."""
    _STARTS[0].put((key, os.getpid(), time.monotonic()))
    return fn(item)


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
