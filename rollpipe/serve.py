"""``rollpipe serve``: the fork server of a single-machine ``make -j N batch``.

A make batch is one make target per run, each a new process; ``rollpipe run-one``
pays ~2 s of Python start-up and imports (numpy, scipy, pandas, pyarrow, matplotlib,
the stages) against ~3 s of work per sample run. The fork server pays them once: it
imports everything, then forks a child per request, and the child, a copy of the
warm process, runs ``rollpipe run-one`` (or ``merge``) exactly as the command would
(with ``--workers N``, make's ``-j``: long-lived forked workers take the run-ones in
turn instead, :mod:`rollpipe.serve_workers`),
on the standard input, output and error of the client that asked
(:mod:`rollpipe.serve_client`, a stdlib-only script; the file descriptors are passed
over the Unix socket), in its working folder and environment. The client exits with
the child's exit status, so make's error handling (``-k``, the failing target, the
run's one-line error) is that of ``run-one``.

Started by the Makefile (an order-only prerequisite of every row file) with
``--watch-pid`` make's process id; its files are under the output folder:
``.rollpipe-serve.sock`` (the socket), ``.rollpipe-serve.pid``, ``.rollpipe-serve.log``
(a line per request served, and the server's own messages). It exits

- when asked (``serve_client.py stop``: the merge target does, after the merge),
  once its children have ended;
- when the watched process (make) ends, however it ends (an error without ``-k``, an
  interrupt): its children are then terminated;
- after ``idle_s`` without a request or a child.

A child whose client goes away (make interrupted) is terminated. Nothing is lost
or half-written when the server or a child dies: a row file and every artifact are
written atomically, a client that finds no server runs ``rollpipe run-one`` itself,
and a child whose server died still reports its exit status to its client.

The per-run command of a cluster array job stays ``rollpipe run-one`` (README).
"""

from __future__ import annotations

import contextlib
import gc
import json
import os
import selectors
import signal
import socket
import sys
import threading
import time
import traceback
from pathlib import Path

from rollpipe.serve_client import COMMANDS, SOCKET_NAME, alive, connect
from rollpipe.serve_io import (
    adopt_client,
    detach,
    listen,
    read_request,
    send,
    write_pid,
)
from rollpipe.serve_warm import warm_up, warm_up_runs
from rollpipe.serve_workers import GRACE_S, ServerWorkers, WorkerSlot, run_cli
from rollpipe.threads import ONE_THREAD

PID_NAME = ".rollpipe-serve.pid"
LOG_NAME = ".rollpipe-serve.log"

#: imported once by the server so that no child pays for them: what ``run-one`` and
#: ``merge`` import, at the top or when first needed (figure modules, numba's kernel)
WARM_MODULES = (
    "rollpipe.cli",
    "rollpipe.cli_output",
    "rollpipe.config",
    "rollpipe.pipeline",
    "rollpipe.stages",
    "rollpipe.plots",
    "rollpipe.plots.ingest",
    "rollpipe.plots.ftr",
    "rollpipe.plots.classify",
    "rollpipe.plots.discrepancy",
    "rollpipe.plots.oscillation",
    "rollpipe.plots.oscillation_time",
    "rollpipe.plots.campaign",
    "rollpipe.plots.campaign_view",
    "rollpipe.physics.spectral",
    "rollpipe.models.blocks",
    "rollpipe.models.fuzzy",
    "scipy.io",
    "scipy.linalg",
    "scipy.interpolate",
    "numba",
)


def start(
    out: Path,
    watch_pid: int | None = None,
    idle_s: float = 120.0,
    warm_config: Path | None = None,
    warm_runs: tuple[Path, ...] = (),
    workers: int = 0,
) -> str:
    """Start the server of output folder ``out`` in the background; return a line
    saying what happened. Returns once the socket accepts connections (clients then
    wait while the server imports); nothing is started if a server already answers.

    ``warm_config`` and ``warm_runs``: the server's warm-up also runs one run of each
    test type among ``warm_runs`` with that config into a temporary folder
    (:func:`rollpipe.serve_warm.warm_up_runs`: seconds, worth it for a long batch).

    ``workers`` > 0: that many long-lived workers (:mod:`rollpipe.serve_workers`) take
    the ``run-one`` requests in turn (a request finding none idle, and a merge, get a
    child of their own); they warm up on their first runs, so the warm-up runs are not
    made then."""
    out.mkdir(parents=True, exist_ok=True)
    probe = connect(str(out))
    if probe is not None:
        probe.close()
        return f"rollpipe serve: already running for {out}"
    listener = listen(out)
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid:
        listener.close()
        return f"rollpipe serve: pid {pid}, {out / SOCKET_NAME}"
    code = 1
    try:  # the server: a session of its own, no terminal, make's pipes closed
        os.setsid()
        detach(out / LOG_NAME, keep=listener.fileno())
        Server(out, listener, watch_pid, idle_s, warm_config, warm_runs, workers).serve()
        code = 0
    except BaseException:  # noqa: BLE001 - the log is the only place left to say it
        traceback.print_exc()
    finally:
        with contextlib.suppress(Exception):
            sys.stderr.flush()
        os._exit(code)


class Server(ServerWorkers):
    """The server's loop: accept requests, hand each to an idle worker or fork a child
    for it, reap them (a worker that died is replaced), and stop when asked, when the
    watched process ends or after ``idle_s`` idle."""

    def __init__(
        self,
        out: Path,
        listener: socket.socket,
        watch_pid: int | None,
        idle_s: float,
        warm_config: Path | None = None,
        warm_runs: tuple[Path, ...] = (),
        workers: int = 0,
    ) -> None:
        self.out = out.resolve()
        self.n_workers = max(0, workers)
        self.workers: dict[int, WorkerSlot] = {}
        self.respawns = 0
        self.warm_config, self.warm_runs = warm_config, tuple(warm_runs)
        self.listener: socket.socket | None = listener
        self.socket_ino = os.stat(self.out / SOCKET_NAME).st_ino
        self.watch_pid = watch_pid
        self.idle_s = idle_s
        self.children: dict[int, socket.socket] = {}  # child pid -> its client
        self.requests: dict[int, tuple[list[str], float]] = {}  # child pid -> argv, start
        self.doomed: dict[int, float] = {}  # terminated child -> when to kill it
        self.stopping = False
        self.warm = False
        self.last = time.monotonic()
        self.wake_r, self.wake_w = os.pipe()
        os.set_blocking(self.wake_r, False)
        os.set_blocking(self.wake_w, False)

    # -- start-up -------------------------------------------------------------------
    def serve(self) -> None:
        """Write the pid file, import what the children need, then serve until done."""
        os.environ.update(ONE_THREAD)  # before numpy is imported, as for --jobs workers
        os.environ.setdefault("MPLBACKEND", "Agg")
        write_pid(self.out / PID_NAME, self.watch_pid)
        if self.watch_pid is not None:
            threading.Thread(target=self._watch, daemon=True).start()
        signal.signal(signal.SIGCHLD, lambda *_: None)
        signal.signal(signal.SIGTERM, lambda *_: self._stop(terminate=True))
        signal.set_wakeup_fd(self.wake_w)
        self._warm_up()
        self.warm = True
        try:
            self._loop()
        finally:
            self._remove_files()

    def _warm_up(self) -> None:
        t0 = time.monotonic()
        warm_up(WARM_MODULES)
        if self.warm_config is not None and self.warm_runs and self.n_workers:
            print(
                f"rollpipe serve: no warm-up runs ({self.n_workers} workers warm up on "
                "their first runs)",
                file=sys.stderr,
            )
        elif self.warm_config is not None and self.warm_runs:
            for line in warm_up_runs(self.warm_config, list(self.warm_runs)):
                print(f"rollpipe serve: {line}", file=sys.stderr)
            print(f"rollpipe serve: warm in {time.monotonic() - t0:.2f} s", file=sys.stderr)
        gc.collect()
        gc.freeze()  # the children's collections then leave the server's objects (and pages) alone

    def _watch(self) -> None:
        """Thread: wait for the watched process to end; then stop (at once if the
        server is still importing: there is no child yet)."""
        pid = self.watch_pid
        try:
            fd = os.pidfd_open(pid)
        except (AttributeError, OSError):
            fd = None
        if fd is not None:
            with selectors.DefaultSelector() as sel:
                sel.register(fd, selectors.EVENT_READ)
                while not sel.select(None):
                    pass
        else:
            while alive(pid):
                time.sleep(0.2)
        if not self.warm:
            self._remove_files()
            os._exit(0)
        with contextlib.suppress(OSError):
            os.write(self.wake_w, b"w")  # the loop sees it

    # -- the loop -------------------------------------------------------------------
    def _loop(self) -> None:
        sel = selectors.DefaultSelector()
        sel.register(self.wake_r, selectors.EVENT_READ, "wake")
        if self.listener is not None:
            sel.register(self.listener, selectors.EVENT_READ, "listen")
        self.sel = sel
        for _ in range(self.n_workers):
            self._spawn()
        self.last = time.monotonic()  # idle from when it is ready, not from its start
        while True:
            self._reap()
            if self.watch_pid is not None and not alive(self.watch_pid):
                self._stop(terminate=True)
            self._kill_overdue()
            if self.stopping and not self.children and not self.workers:
                return
            timeout = None
            if self.doomed:
                timeout = max(0.0, min(self.doomed.values()) - time.monotonic())
            elif self.stopping:
                timeout = 0.5  # workers ending: reaped as they exit
            elif not self.children and all(w.idle for w in self.workers.values()):
                timeout = self.last + self.idle_s - time.monotonic()
                if timeout <= 0:
                    print("rollpipe serve: idle, exiting", file=sys.stderr)
                    self._stop(terminate=False)
                    continue
            # a worker's "done" first: its client's next request then finds it idle
            events = sorted(sel.select(timeout), key=lambda e: not isinstance(e[0].data, tuple))
            for key, _ in events:
                if isinstance(key.data, tuple):
                    self._worker_event(key.data[1])
                elif key.data == "wake":
                    with contextlib.suppress(OSError):
                        while os.read(self.wake_r, 512):
                            pass
                elif key.data == "listen":
                    self._accept()
                else:
                    self._client_event(key.data, key.fileobj)

    def _accept(self) -> None:
        if self.listener is None:
            return
        try:
            conn, _ = self.listener.accept()
        except OSError:
            return
        self.last = time.monotonic()
        try:
            request, fds = read_request(conn)
        except (OSError, ValueError) as exc:
            print(f"rollpipe serve: a bad request ({exc})", file=sys.stderr)
            conn.close()
            return
        if request.get("stop"):
            send(conn, {"stopping": os.getpid()})
            conn.close()
            self._stop(terminate=False)
            return
        argv = request.get("argv") or []
        if len(fds) != 3 or not argv or argv[0] not in COMMANDS:
            send(conn, {"refused": f"expected {' or '.join(COMMANDS)} with 3 descriptors"})
            for fd in fds:
                os.close(fd)
            conn.close()
            return
        send(conn, {"started": True})
        if argv[0] == "run-one" and self._to_worker(request, fds, conn):
            return
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            self._child(conn, fds, request)  # never returns
        for fd in fds:
            os.close(fd)
        self.children[pid] = conn
        self.requests[pid] = (argv, time.monotonic())
        self.sel.register(conn, selectors.EVENT_READ, pid)

    def _client_event(self, pid: int, conn: socket.socket) -> None:
        """The client of child (or worker) ``pid`` sent something or went away: only
        the latter is expected (make interrupted): terminate its child (worker)."""
        slot = self.workers.get(pid)
        if slot is not None and slot.conn is not conn:
            return  # served and closed already (its worker's "done" came first)
        try:
            data = conn.recv(512)
        except OSError:
            data = b""
        if not data:
            self.sel.unregister(conn)
            if slot is not None:
                slot.conn = None  # its worker is ended; no one to tell
                conn.close()
            self._terminate(pid)

    def _reap(self) -> None:
        while True:
            try:
                pid, status, usage = os.wait4(-1, os.WNOHANG)
            except ChildProcessError:
                return
            if pid == 0:
                return
            self.doomed.pop(pid, None)
            if pid in self.workers:
                self._worker_ended(pid, status)
                continue
            conn = self.children.pop(pid, None)
            self.last = time.monotonic()
            argv, t0 = self.requests.pop(pid, ([], self.last))
            how = f"exit {os.waitstatus_to_exitcode(status)}"
            cpu = usage.ru_utime + usage.ru_stime
            print(
                f"served {' '.join(argv)}: {how}, cpu {cpu:.2f} s, in {self.last - t0:.2f} s",
                file=sys.stderr,
            )
            if conn is None:
                continue
            with contextlib.suppress(KeyError, ValueError):
                self.sel.unregister(conn)
            if os.WIFSIGNALED(status):
                send(conn, {"signal": os.WTERMSIG(status)})
            else:  # the child sent it too; the client keeps the first
                send(conn, {"exit": os.waitstatus_to_exitcode(status)})
            conn.close()

    def _terminate(self, pid: int) -> None:
        if (pid in self.children or pid in self.workers) and pid not in self.doomed:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGTERM)
            self.doomed[pid] = time.monotonic() + GRACE_S

    def _kill_overdue(self) -> None:
        now = time.monotonic()
        for pid, when in list(self.doomed.items()):
            if when <= now:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)
                self.doomed[pid] = now + 3600.0  # reaped soon; do not kill it again

    def _stop(self, terminate: bool) -> None:
        """Take no more requests; with ``terminate``, end the children too."""
        self.stopping = True
        if self.listener is not None:
            with contextlib.suppress(KeyError, ValueError, AttributeError):
                self.sel.unregister(self.listener)
            self.listener.close()
            self.listener = None
            self._remove_files()
        if terminate:
            for pid in [*self.children, *self.workers]:
                self._terminate(pid)
        for slot in list(self.workers.values()):
            if slot.idle:
                self._release(slot)

    def _remove_files(self) -> None:
        """The socket and pid files, if they are still this server's."""
        sock = self.out / SOCKET_NAME
        with contextlib.suppress(OSError):
            if os.stat(sock).st_ino == self.socket_ino:
                sock.unlink()
        pid_file = self.out / PID_NAME
        with contextlib.suppress(OSError, ValueError, KeyError, TypeError):
            if json.loads(pid_file.read_text())["pid"] == os.getpid():
                pid_file.unlink()
        log = self.out / LOG_NAME
        with contextlib.suppress(OSError):
            if log.stat().st_size == 0:  # nothing served, nothing to say: no file left
                log.unlink()

    def _close_inherited(self) -> None:
        """In a forked worker or child: the server's descriptors closed (the listener,
        the wake pipe, the selector, the workers' pairs and every client's connection),
        so none outlives the server in it."""
        self.sel.close()
        for fd in (self.wake_r, self.wake_w):
            os.close(fd)
        if self.listener is not None:
            self.listener.close()
        for other in self.children.values():
            other.close()
        for slot in self.workers.values():
            slot.ctl.close()
            if slot.conn is not None:
                slot.conn.close()

    # -- a child ----------------------------------------------------------------------
    def _child(self, conn: socket.socket, fds: list[int], request: dict) -> None:
        """Run ``rollpipe ARGV`` on the client's descriptors, send the exit status, exit."""
        code = 1
        try:
            signal.set_wakeup_fd(-1)
            signal.signal(signal.SIGCHLD, signal.SIG_DFL)
            signal.signal(signal.SIGTERM, _raise_interrupt)
            signal.signal(signal.SIGINT, signal.default_int_handler)
            self._close_inherited()
            adopt_client(fds, request)
            _fork_workers()
            code = run_cli(request["argv"])
        except BaseException:  # noqa: BLE001 - said on the client's stderr
            with contextlib.suppress(BaseException):
                traceback.print_exc()
        finally:
            # done: a terminate now (the client left with the status) must not turn
            # this exit into another
            with contextlib.suppress(BaseException):
                signal.signal(signal.SIGTERM, signal.SIG_IGN)
                signal.signal(signal.SIGINT, signal.SIG_IGN)
            with contextlib.suppress(BaseException):
                sys.stdout.flush()
            with contextlib.suppress(BaseException):
                sys.stderr.flush()
            with contextlib.suppress(BaseException):
                send(conn, {"exit": code})
            os._exit(code)


def _fork_workers() -> None:
    """A child's worker processes (``merge --jobs``) are forked from it: it is a
    single-threaded copy of the warm server (the server's watch thread is not copied;
    its BLAS pools have one thread), so a worker starts at once, warm, where a spawned
    one would import for ~1.4 s."""
    from rollpipe.pipeline import pool

    if threading.active_count() == 1:
        pool.START_METHOD = "fork"


def _raise_interrupt(*_: object) -> None:
    raise KeyboardInterrupt  # unwinds: temporary files of atomic writes are removed
