"""Test-only per-run workers for ``run_pipeline(worker=...)``: not part of rollpipe.

Module-level functions (bound with ``functools.partial``) so spawned worker processes
can load them: ``die_on`` kills its own worker process on one run, as an out-of-memory
kill or a segfault in a native library would; ``slow`` makes each run take a while, so
a test can interrupt a batch half-way; ``hang_on`` hangs on one run (a run timeout
must kill it); ``blas_env`` reports a worker's BLAS threads.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path

from rollpipe.pipeline import process_run
from rollpipe.pipeline.groups import run_group as _run_group  # before a test patches it


def die_on(run_id: str, ref, *args, **kwargs):  # noqa: ANN001, ANN201
    """``process_run``, except that the worker process is SIGKILLed on ``run_id``."""
    if ref.stem == run_id:
        os.kill(os.getpid(), signal.SIGKILL)
    return process_run(ref, *args, **kwargs)


def hang_on(run_id: str, ref, *args, **kwargs):  # noqa: ANN001, ANN201
    """``process_run``, except that the call hangs (an hour's sleep) on ``run_id``."""
    if ref.stem == run_id:
        time.sleep(3600)
    return process_run(ref, *args, **kwargs)


def slow(seconds: float, ref, *args, **kwargs):  # noqa: ANN001, ANN201
    """``process_run`` after a pause of ``seconds``."""
    time.sleep(seconds)
    return process_run(ref, *args, **kwargs)


def main(config: str, out: str, jobs: int, seconds: float) -> None:
    """A batch of slow runs (for a subprocess the test kills half-way)."""
    import functools

    from rollpipe.config import load_config
    from rollpipe.pipeline import run_pipeline

    run_pipeline(
        load_config(config), out_dir=Path(out), jobs=jobs, worker=functools.partial(slow, seconds)
    )


def blas_env(_item) -> dict:  # noqa: ANN001
    """The BLAS / OpenMP thread settings a worker process sees."""
    names = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
    return {n: os.environ.get(n) for n in names}


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4]))


def die_on_group(group_id: str, item, *args, **kwargs):  # noqa: ANN001, ANN201
    """``run_group``, except that the worker process is SIGKILLed on group ``group_id``."""
    if item[0] == group_id:
        os.kill(os.getpid(), signal.SIGKILL)
    return _run_group(item, *args, **kwargs)
