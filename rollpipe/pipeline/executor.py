"""What runs a batch's calls: the executor interface the local pool and Dask share.

An executor maps a picklable ``fn`` over items in other processes and reports each
item as it ends: ``on_done(item, result)``, or ``on_lost(item, why)`` when its worker
died twice on it (or the call itself failed), ``why`` one line. The batch writes a
run's verdict row from inside ``on_done`` / ``on_lost``, so the rows appear as runs
finish, whatever the executor. The local process pool is
:class:`rollpipe.pipeline.pool.LocalPool`; a Dask cluster is
:class:`rollpipe.pipeline.dask_pool.DaskExecutor` (imported only when chosen).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

from rollpipe.threads import ONE_THREAD

__all__ = ["ONE_THREAD", "Executor"]


class Executor(Protocol):
    """Runs ``fn(item)`` for every item in worker processes."""

    #: a short name for messages (``local pool``, ``dask``)
    name: str

    def map(
        self,
        fn: Callable[[Any], Any],
        items: list[Any],
        on_done: Callable[[Any, Any], None],
        on_lost: Callable[[Any, str], None],
    ) -> None:
        """Call ``fn(item)`` for every item; ``on_done`` / ``on_lost`` as each ends."""
        ...

    def close(self) -> None:
        """Release the workers (a cluster this executor started is shut down)."""
        ...
