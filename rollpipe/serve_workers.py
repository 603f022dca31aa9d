"""The prefork workers of ``rollpipe serve`` (:mod:`rollpipe.serve`): long-lived copies
of the warm server that take ``run-one`` requests in turn.

A child forked per request pays on every run what a process pays once: the
copy-on-write faults on the server's pages it touches and the first-call costs of
whatever the warm-up did not reach (bench/pair_fork_worker.py: ~64 ms of CPU and ~5000
minor faults per forked child on the sample runs' forced-oscillation runs, against
~900 faults per run in one process). A worker, like a ``--jobs`` pool worker, keeps
them (and its reused report figures, :func:`rollpipe.plots._draw.reused`) from run to
run.

The server holds one end of a socket pair per worker. A request is the client's JSON
request line with four descriptors: the client's standard input, output and error and
its connection. The worker runs ``rollpipe ARGV`` on them exactly as a per-request
child does (the client's descriptors, working folder and environment; its exit code),
then sends ``{"done": code, "cpu": s}`` to the server and ``{"exit": code}`` to the
client (which keeps the first exit it reads: the worker's reaches it even when the
server has died meanwhile), and puts its own standard streams back, so it holds none of
the client's descriptors between requests. A worker exits when the server's end of its
pair closes (the server stopped or died), on SIGTERM (its run interrupted: temporary
files of atomic writes are removed), or after a request that raised (its state is then
not trusted; the server forks a replacement).
"""

from __future__ import annotations

import contextlib
import json
import os
import resource
import selectors
import signal
import socket
import sys
import time
import traceback
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

from rollpipe.serve_io import adopt_client, reopen_stdio, send

#: seconds a terminated (or released) worker or child is given before it is killed
GRACE_S = 5.0


@dataclass
class WorkerSlot:
    """The server's record of one worker."""

    pid: int
    #: the server's end of the worker's socket pair
    ctl: socket.socket
    #: the connection of the client being served (None: idle)
    conn: socket.socket | None = None
    argv: list[str] = field(default_factory=list)
    started: float = 0.0
    served: int = 0
    buf: bytes = b""

    @property
    def idle(self) -> bool:
        return self.conn is None


def spawn(close_inherited: Callable[[], None]) -> WorkerSlot:
    """Fork a worker; in the worker, ``close_inherited()`` first closes the server's
    descriptors (listener, other workers' pairs, clients), then :func:`worker_loop`."""
    mine, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_STREAM)
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:
        code = 0
        try:
            signal.set_wakeup_fd(-1)  # the server's wake pipe is closed next
            mine.close()
            close_inherited()
            worker_loop(theirs)
        except BaseException:  # noqa: BLE001 - the server's log is its stderr
            code = 1
            with contextlib.suppress(BaseException):
                traceback.print_exc()
        finally:
            os._exit(code)
    theirs.close()
    return WorkerSlot(pid, mine)


_TERMINATED = False


def _terminate(*_: object) -> None:
    global _TERMINATED  # noqa: PLW0603 - read by the loop once the run has unwound
    _TERMINATED = True
    raise KeyboardInterrupt  # unwinds: temporary files of atomic writes are removed


def worker_loop(ctl: socket.socket) -> None:
    """Serve requests from the server's socket pair ``ctl`` until it closes."""
    signal.signal(signal.SIGCHLD, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, _terminate)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    own = [os.dup(fd) for fd in (0, 1, 2)]  # the server's: /dev/null and its log
    try:
        while not _TERMINATED:
            got = receive(ctl)
            if got is None:
                return  # the server stopped or died
            if not serve_one(ctl, *got, own=own):
                return
    except KeyboardInterrupt:
        return


def receive(ctl: socket.socket) -> tuple[dict, list[int]] | None:
    """The next request and its descriptors, or None once the server's end closed."""
    data, fds, _, _ = socket.recv_fds(ctl, 1 << 16, 4)
    fds = list(fds)
    while data and b"\n" not in data:
        more = ctl.recv(1 << 16)
        if not more:
            break
        data += more
    if not data or b"\n" not in data:
        for fd in fds:
            os.close(fd)
        return None
    return json.loads(data.split(b"\n", 1)[0]), fds


def serve_one(ctl: socket.socket, request: dict, fds: list[int], own: list[int]) -> bool:
    """Run one request on the client's descriptors ``fds`` (stdin, stdout, stderr, its
    connection); whether the worker may take another."""
    conn = socket.socket(fileno=fds[3]) if len(fds) == 4 else None
    t0 = _cpu_s()
    code, clean = 1, False
    try:
        adopt_client(fds[:3], request)
        # the filters as they were, and "once" warnings shown again (catch_warnings
        # resets the registries): each request warns as a fresh process would
        with warnings.catch_warnings():
            code = run_cli(request["argv"])
        clean = True
    except BaseException:  # noqa: BLE001 - said on the client's stderr
        with contextlib.suppress(BaseException):
            traceback.print_exc()
    finally:
        with contextlib.suppress(BaseException):
            sys.stdout.flush()
        with contextlib.suppress(BaseException):
            sys.stderr.flush()
        for target, fd in enumerate(own):  # the client's descriptors let go
            os.dup2(fd, target)
        reopen_stdio()
    send(ctl, {"done": code, "cpu": round(_cpu_s() - t0, 4)})
    if conn is not None:
        send(conn, {"exit": code})
        conn.close()
    return clean and not _TERMINATED


def _cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def run_cli(argv: list[str]) -> int:
    """``rollpipe ARGV`` as the console script runs it; its exit code."""
    from rollpipe.cli import app

    sys.argv = ["rollpipe", *argv]
    try:
        app(args=list(argv), prog_name="rollpipe")
    except SystemExit as exc:
        if exc.code is None:
            return 0
        if isinstance(exc.code, int):
            return exc.code
        print(exc.code, file=sys.stderr)
        return 1
    return 0


def dispatch(slot: WorkerSlot, request: dict, fds: list[int], conn: socket.socket) -> bool:
    """Hand a request to the idle worker ``slot``; False if it could not take it."""
    line = json.dumps(request).encode() + b"\n"
    try:
        socket.send_fds(slot.ctl, [line], [*fds, conn.fileno()])
    except OSError:
        return False
    slot.conn, slot.argv, slot.started = conn, list(request.get("argv") or []), time.monotonic()
    return True


def replies(slot: WorkerSlot) -> list[dict] | None:
    """The worker's messages now readable on its pair (None: its end closed)."""
    try:
        data = slot.ctl.recv(1 << 16)
    except BlockingIOError:
        return []
    except OSError:
        data = b""
    if not data:
        return None
    slot.buf += data
    out = []
    while b"\n" in slot.buf:
        line, slot.buf = slot.buf.split(b"\n", 1)
        with contextlib.suppress(ValueError):
            out.append(json.loads(line))
    return out


class ServerWorkers:
    """The worker side of :class:`rollpipe.serve.Server` (a base class of it): forking,
    handing requests to, hearing from, reaping and replacing the workers. Uses the
    server's ``sel`` (selector), ``workers`` (pid -> slot), ``n_workers``, ``respawns``,
    ``doomed``, ``stopping``, ``last`` and ``_close_inherited``."""

    sel: selectors.BaseSelector
    workers: dict[int, WorkerSlot]
    n_workers: int
    respawns: int
    doomed: dict[int, float]
    stopping: bool
    last: float

    def _close_inherited(self) -> None:  # the server's
        raise NotImplementedError

    def _spawn(self) -> None:
        slot = spawn(self._close_inherited)
        slot.ctl.setblocking(False)
        self.workers[slot.pid] = slot
        self.sel.register(slot.ctl, selectors.EVENT_READ, ("worker", slot.pid))

    def _to_worker(self, request: dict, fds: list[int], conn: socket.socket) -> bool:
        """Hand a request to an idle worker; False if none could take it."""
        for slot in self.workers.values():
            if slot.idle and slot.pid not in self.doomed and dispatch(slot, request, fds, conn):
                for fd in fds:
                    os.close(fd)
                self.sel.register(conn, selectors.EVENT_READ, slot.pid)
                return True
        return False

    def _worker_event(self, pid: int) -> None:
        """Worker ``pid`` says it is done (or its end closed: it is reaped soon)."""
        slot = self.workers.get(pid)
        if slot is None:
            return
        messages = replies(slot)
        if messages is None:
            with contextlib.suppress(KeyError, ValueError):
                self.sel.unregister(slot.ctl)
            return
        for msg in messages:
            if "done" not in msg or slot.conn is None:
                continue
            conn, slot.conn = slot.conn, None
            slot.served += 1
            self.last = time.monotonic()
            print(
                f"served {' '.join(slot.argv)} (worker {pid}): exit {msg['done']}, "
                f"cpu {float(msg.get('cpu', 0.0)):.2f} s, in {self.last - slot.started:.2f} s",
                file=sys.stderr,
            )
            with contextlib.suppress(KeyError, ValueError):
                self.sel.unregister(conn)
            send(conn, {"exit": int(msg["done"])})  # the worker sends it too; the first counts
            conn.close()
            if self.stopping:
                self._release(slot)

    def _worker_ended(self, pid: int, status: int) -> None:
        """Reap worker ``pid``: its client (if it had one) gets exit 1 and a line
        saying so; a replacement is forked unless the server is stopping."""
        self._worker_event(pid)  # a "done" it sent before it exited counts
        slot = self.workers.pop(pid)
        self.last = time.monotonic()
        with contextlib.suppress(KeyError, ValueError, OSError):
            self.sel.unregister(slot.ctl)
        slot.ctl.close()
        if os.WIFSIGNALED(status):
            how = f"killed by {signal.Signals(os.WTERMSIG(status)).name}"
        else:
            how = f"exit {os.waitstatus_to_exitcode(status)}"
        if not (self.stopping and how == "exit 0"):  # a worker let go says nothing
            print(f"rollpipe serve: worker {pid} ended ({how}) after {slot.served} runs",
                  file=sys.stderr)  # fmt: skip
        if slot.conn is not None:
            with contextlib.suppress(KeyError, ValueError):
                self.sel.unregister(slot.conn)
            line = (
                f"the worker running `{' '.join(slot.argv[:1])}` ended ({how}) before it "
                "finished; the run's row file is either whole or absent: rerun make"
            )
            send(slot.conn, {"error": line, "exit": 1})
            slot.conn.close()
        if not self.stopping and self.respawns < 10 * max(1, self.n_workers):
            self.respawns += 1
            self._spawn()

    def _release(self, slot: WorkerSlot) -> None:
        """Close the server's end of an idle worker's pair: it exits (killed if it has
        not within the grace time)."""
        with contextlib.suppress(KeyError, ValueError, OSError):
            self.sel.unregister(slot.ctl)
        slot.ctl.close()
        self.doomed.setdefault(slot.pid, time.monotonic() + GRACE_S)
