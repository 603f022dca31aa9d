"""The descriptors and files of ``rollpipe serve`` (:mod:`rollpipe.serve`): its listening
socket, detaching from make, standard streams over new descriptors, the requests and
replies (newline-ended JSON), the pid file."""

from __future__ import annotations

import contextlib
import io
import json
import os
import socket
import sys
from pathlib import Path

from rollpipe.serve_client import SOCKET_NAME


def listen(out: Path) -> socket.socket:
    """A listening socket at ``out/SOCKET_NAME``: bound under a temporary name, then
    renamed, so a client never meets a bound socket that does not listen yet (and a
    stale socket file of a dead server is replaced)."""
    here = os.getcwd()
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    tmp = f"{SOCKET_NAME}.{os.getpid()}"
    try:
        os.chdir(out)  # relative names: a socket path is limited to ~107 bytes
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        old = os.umask(0o177)
        try:
            sock.bind(tmp)
        finally:
            os.umask(old)
        sock.listen(128)
        os.replace(tmp, SOCKET_NAME)
    finally:
        os.chdir(here)
    return sock


def detach(log: Path, keep: int) -> None:
    """Standard input from /dev/null, output and error to ``log``; every other
    inherited file descriptor (make's pipes, its job server's) closed."""
    null = os.open(os.devnull, os.O_RDONLY)
    os.dup2(null, 0)
    os.close(null)
    fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)
    os.closerange(3, keep)
    os.closerange(keep + 1, 65536)
    reopen_stdio()


def reopen_stdio() -> None:
    """New ``sys.stdin/stdout/stderr`` over file descriptors 0, 1, 2, buffered as
    Python's start-up would buffer them for what they now are (a terminal: by line)."""
    for fd, name in ((0, "stdin"), (1, "stdout"), (2, "stderr")):
        old = getattr(sys, name)
        with contextlib.suppress(Exception):
            if name != "stdin":
                old.flush()
        tty = os.isatty(fd)
        raw = io.FileIO(fd, "r" if fd == 0 else "w", closefd=False)
        buffered = io.BufferedReader(raw) if fd == 0 else io.BufferedWriter(raw)
        stream = io.TextIOWrapper(
            buffered,
            encoding=getattr(old, "encoding", None) or "utf-8",
            errors="backslashreplace" if fd == 2 else getattr(old, "errors", None),
            line_buffering=tty or fd == 2,
            write_through=fd == 2,
        )
        setattr(sys, name, stream)
        setattr(sys, f"__{name}__", stream)


def adopt_client(fds: list[int], request: dict) -> None:
    """Take on the client's context: its stdin, stdout and stderr (``fds``, closed after
    duplication onto 0-2), its working directory and its environment."""
    for target, fd in enumerate(fds):
        os.dup2(fd, target)
        os.close(fd)
    reopen_stdio()
    os.chdir(request.get("cwd") or "/")
    os.environ.clear()
    os.environ.update(request.get("env") or {})


def read_request(conn: socket.socket) -> tuple[dict, list[int]]:
    """One newline-ended JSON request and the file descriptors sent with it."""
    conn.settimeout(10.0)
    data, fds, _, _ = socket.recv_fds(conn, 1 << 16, 3)
    while b"\n" not in data:
        more = conn.recv(1 << 16)
        if not more:
            raise ValueError("the request ended early")
        data += more
    conn.settimeout(None)
    return json.loads(data.split(b"\n", 1)[0]), list(fds)


def send(conn: socket.socket, message: dict) -> None:
    with contextlib.suppress(OSError):
        conn.sendall(json.dumps(message).encode() + b"\n")


def write_pid(path: Path, watch_pid: int | None) -> None:
    from rollpipe.io.atomic import atomic_write_text  # noqa: PLC0415

    record = {"pid": os.getpid(), "socket": SOCKET_NAME, "watch_pid": watch_pid}
    atomic_write_text(path, json.dumps(record) + "\n")
