"""An exclusive lock on a file, for processes sharing one output folder.

``fcntl.flock`` (Linux, macOS): the lock belongs to the open file and is released when
the holder closes it or dies, so a killed process never leaves a stale lock. It is
advisory (only processes that take it are held back) and, on network file systems, as
reliable as their ``flock`` support (local disks and NFSv4 are fine).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def file_lock(path: str | os.PathLike) -> Iterator[Path]:
    """Hold an exclusive lock on ``path`` (created if missing) inside the ``with``."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(target, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield target
    finally:
        os.close(fd)  # closing releases the lock
