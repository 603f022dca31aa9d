"""The Makefile batch's client of ``rollpipe serve`` (the fork server): stdlib only.

Run as a script, ``python -I -S rollpipe/serve_client.py --via CMD COMMAND ARGS...``
(Python's start-up without site-packages is ~20 ms, where ``rollpipe run-one`` pays
~2 s of imports), with COMMAND ``run-one`` or ``merge`` and ARGS those of the rollpipe
command, ``--out OUT`` among them. It hands its standard input, output and error to
the server listening at ``OUT/.rollpipe-serve.sock``, which forks a child that runs
``rollpipe COMMAND ARGS`` on them, and exits with the child's exit status (killed by
a signal: the same signal). Without a server (none started, stopped, crashed, or
dead before it took the request) it runs ``CMD COMMAND ARGS`` itself (exec), CMD
being how rollpipe is called (``.venv/bin/rollpipe``), so the outcome is the same
either way, only slower.

``serve_client.py stop --out OUT`` asks the server to exit once its children have
ended and waits until it has (nothing to do when none runs).

Nothing of rollpipe is imported here (nor numpy, nor site-packages): this file is run
by path, so keep it to the standard library.
"""

from __future__ import annotations

import json
import os
import shlex
import signal
import socket
import sys
import time

SOCKET_NAME = ".rollpipe-serve.sock"
COMMANDS = ("run-one", "merge")


def out_option(args: list[str]) -> str | None:
    """The value of ``--out`` in ``args`` (``--out X`` or ``--out=X``), or None."""
    for i, arg in enumerate(args):
        if arg == "--out" and i + 1 < len(args):
            return args[i + 1]
        if arg.startswith("--out="):
            return arg[len("--out=") :]
    return None


def connect(out: str) -> socket.socket | None:
    """A connection to the server of output folder ``out``, or None if none listens.

    Connects by a path relative to ``out`` (a Unix socket's path is limited to ~107
    bytes; an output folder's may be longer)."""
    here = os.getcwd()
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        os.chdir(out)
        sock.connect(SOCKET_NAME)
    except OSError:
        sock.close()
        return None
    finally:
        os.chdir(here)
    return sock


def read_messages(sock: socket.socket):  # noqa: ANN201 - a generator of dicts
    """The newline-delimited JSON messages the server (and its child) send."""
    buf = b""
    while True:
        try:
            chunk = sock.recv(4096)
        except OSError:
            chunk = b""
        if not chunk:
            return
        buf += chunk
        while b"\n" in buf:
            line, buf = buf.split(b"\n", 1)
            try:
                yield json.loads(line)
            except ValueError:
                continue


def relay(sock: socket.socket, command: str, args: list[str]) -> int | None:
    """Hand the request and this process's stdin/stdout/stderr to the server; the exit
    status of its child, or None when the server ended before it took the request."""
    request = {"argv": [command, *args], "cwd": os.getcwd(), "env": dict(os.environ)}
    try:
        socket.send_fds(sock, [json.dumps(request).encode() + b"\n"], [0, 1, 2])
    except OSError:
        return None
    started = False
    for msg in read_messages(sock):
        if "started" in msg:
            started = True
        elif "error" in msg:  # a worker that died with the run: a line, a failure
            sys.stderr.write(f"rollpipe serve: {msg['error']}\n")
            return int(msg.get("exit", 1))
        elif "exit" in msg:
            return int(msg["exit"])
        elif "signal" in msg:
            sig = int(msg["signal"])
            signal.signal(sig, signal.SIG_DFL)
            sys.stdout.flush()
            os.kill(os.getpid(), sig)
            return 128 + sig
        elif "refused" in msg:
            sys.stderr.write(f"rollpipe serve: {msg['refused']}\n")
            return 2
    if not started:
        return None
    sys.stderr.write(
        "rollpipe serve: the server and the run's process ended without its exit status "
        "(killed?); its row file is either whole or absent: rerun make\n"
    )
    return 1


def stop(out: str | None) -> int:
    """Ask the server of ``out`` to exit and wait (up to 30 s) until it has."""
    sock = connect(out) if out else None
    if sock is None:
        return 0
    pid = None
    with sock:
        sock.sendall(json.dumps({"stop": True}).encode() + b"\n")
        for msg in read_messages(sock):
            if "stopping" in msg:
                pid = int(msg["stopping"])
                break
    deadline = time.monotonic() + 30.0
    while pid is not None and alive(pid) and time.monotonic() < deadline:
        time.sleep(0.01)
    return 0


def alive(pid: int) -> bool:
    """Whether process ``pid`` still runs (a zombie waiting to be reaped does not)."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii", errors="replace") as f:
            return f.read().rpartition(")")[2].split()[0] not in ("Z", "X")
    except OSError:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:
            return True
        return True


def main(argv: list[str]) -> int:
    via = "rollpipe"
    if len(argv) >= 2 and argv[0] == "--via":
        via, argv = argv[1], argv[2:]
    if not argv:
        sys.stderr.write(__doc__.split("\n\n")[1] + "\n")
        return 2
    command, args = argv[0], argv[1:]
    out = out_option(args)
    if command == "stop":
        return stop(out)
    if command in COMMANDS and out is not None:
        sock = connect(out)
        if sock is not None:
            with sock:
                status = relay(sock, command, args)
            if status is not None:
                return status
    # no server: the command itself, in this process
    cmd = [*shlex.split(via), command, *args]
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        os.execvp(cmd[0], cmd)
    except OSError as exc:
        sys.stderr.write(f"error: cannot run {cmd[0]!r}: {exc}\n")
        return 2
    return 2  # not reached


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
