"""The Dask executor (``--executor dask``): a batch's runs and groups on a cluster.

Imported only when it is chosen (``rollpipe.pipeline`` never imports dask). With a
scheduler address, the calls go to that scheduler's workers, which must see the same
files at the same paths (a shared file system) and have rollpipe installed; without
one, a ``LocalCluster`` of ``jobs`` worker processes of one thread each is started
and shut down after the batch.

One call runs at a time in a worker of one thread, so when a worker dies the call it
held is the suspect: the scheduler gives up on it at once (``KilledWorker``; the
``LocalCluster`` is started with ``distributed.scheduler.allowed-failures: 0``) and
it is submitted once more; a second death is its own and ``on_lost`` reports it. A
scheduler started by hand should be given the same setting
(``DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES=0``), or it retries a killing run
on up to four workers before each of the two attempts gives up.

BLAS is pinned to one thread in the workers by the environment of their processes
(``OMP_NUM_THREADS``, ``OPENBLAS_NUM_THREADS``, ``MKL_NUM_THREADS`` = 1, set by the
nanny before the worker imports numpy: the ``LocalCluster`` passes them, and Dask's
``distributed.nanny.pre-spawn-environ`` sets them by default for ``dask worker``);
where threadpoolctl is installed each call also runs under ``threadpool_limits(1)``,
for workers started without a nanny.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

from rollpipe.errors import ConfigError
from rollpipe.pipeline.executor import ONE_THREAD

__all__ = ["DaskExecutor", "call_pinned"]

#: scheduler settings of the LocalCluster: give up on a call at the first death of its
#: worker (the executor resubmits it once), and hand a worker one call at a time
LOCAL_SCHEDULER = {
    "distributed.scheduler.allowed-failures": 0,
    "distributed.scheduler.worker-saturation": 1.0,
}


def call_pinned(fn: Callable[[Any], Any], item: Any) -> Any:
    """``fn(item)`` in a worker, under one BLAS thread where threadpoolctl can say so."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # the worker's environment pins BLAS (see the module docstring)
        return fn(item)
    with threadpool_limits(limits=1):
        return fn(item)


class DaskExecutor:
    """Calls on a Dask cluster: the scheduler at ``scheduler``, else a ``LocalCluster``
    of ``jobs`` processes of one thread each."""

    name = "dask"

    def __init__(self, scheduler: str | None = None, jobs: int = 2) -> None:
        try:
            import dask
            import distributed
        except ImportError as exc:
            raise ConfigError(
                "--executor dask: expected dask.distributed (pip install 'rollpipe[dask]'), "
                f"found none ({exc})"
            ) from exc
        self._cluster = None
        if scheduler is None:
            with dask.config.set(LOCAL_SCHEDULER):
                self._cluster = distributed.LocalCluster(
                    n_workers=jobs,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    silence_logs=logging.ERROR,
                    env=dict(ONE_THREAD),
                )
            self.client = distributed.Client(self._cluster)
        else:
            try:
                self.client = distributed.Client(scheduler, timeout="30s")
            except OSError as exc:
                raise ConfigError(
                    f"--scheduler {scheduler}: expected a running Dask scheduler, "
                    f"could not connect ({exc})"
                ) from exc
        self._killed = distributed.KilledWorker
        self._as_completed = distributed.as_completed

    @property
    def address(self) -> str:
        """The scheduler's address (of the LocalCluster, if this executor started one)."""
        return self.client.scheduler.address

    def map(
        self,
        fn: Callable[[Any], Any],
        items: list[Any],
        on_done: Callable[[Any, Any], None],
        on_lost: Callable[[Any, str], None],
    ) -> None:
        """Submit every call; report each as it ends; resubmit once a call whose worker
        died (``KilledWorker``)."""
        if not items:
            return
        tries: dict[Any, tuple[int, int]] = {}  # future -> (item's index, attempt)

        def submit(index: int, attempt: int):  # noqa: ANN202
            future = self.client.submit(call_pinned, fn, items[index], pure=False)
            tries[future] = (index, attempt)
            return future

        pending = self._as_completed([submit(i, 1) for i in range(len(items))])
        for future in pending:
            index, attempt = tries.pop(future)
            item = items[index]
            if future.status == "finished":
                on_done(item, future.result())
                continue
            try:
                exc = future.exception()
            except Exception as cancelled:  # noqa: BLE001 - e.g. the cluster went away
                exc = cancelled
            future.release()
            if isinstance(exc, self._killed):
                if attempt == 1:
                    pending.add(submit(index, 2))
                else:
                    on_lost(item, f"the dask worker died twice on it ({type(exc).__name__})")
            else:  # the call itself failed (e.g. pickling, a worker without rollpipe)
                on_lost(item, f"{type(exc).__name__}: {exc}")

    def close(self) -> None:
        """Close the client, and the LocalCluster if this executor started it."""
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()
