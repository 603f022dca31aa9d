"""The fork server's long-lived workers (``rollpipe serve --workers N``, what ``make -j N
batch`` starts): each takes run-one requests in turn with the output, messages and
exit code of ``rollpipe run-one``; a worker that dies is replaced and its client gets
exit 1 and a line (no hang); nothing is left once the server has stopped."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

from rollpipe.config import load_config
from rollpipe.pipeline import run_pipeline
from rollpipe.serve import LOG_NAME, PID_NAME
from rollpipe.serve_client import SOCKET_NAME, alive
from tests.conftest import ftr_frame, write_ftr
from tests.test_serve import (
    CLIENT,
    CONFIG,
    ROLLPIPE,
    _assert_no_server_left,
    _campaign,
    _env,
    _make_cmd,
    _server_pids,
    needs_make,
)

# a run that takes a while (fuzzy_fit by least squares: the workers, not the estimator,
# are tested here)
SLOW = CONFIG.replace("[ingest, friction]", "[ingest, friction, filter, fuzzy_fit]") + (
    "stages:\n  fuzzy_fit: {estimator: lstsq}\n"
)


def _serve(out: Path, workers: int, idle_s: float = 120.0) -> int:
    """Start a server with ``workers`` workers; its pid."""
    cmd = [
        sys.executable, "-m", "rollpipe", "serve", "--out", str(out),
        "--workers", str(workers), "--idle-timeout", str(idle_s),
    ]  # fmt: skip
    started = subprocess.run(cmd, env=_env(), capture_output=True, text=True, timeout=60)
    assert started.returncode == 0, started.stderr
    (pid,) = _server_pids(started.stdout)
    return pid


def _client(*args: str) -> list[str]:
    return [sys.executable, "-I", "-S", str(CLIENT), "--via", ROLLPIPE, *args]


def _workers_of(server: int, n: int, within_s: float = 60.0, gone: int = 0) -> list[int]:
    """The server's ``n`` children (its workers, none running a child per request),
    once ``gone`` (a killed worker, listed until reaped) is not among them."""
    deadline = time.monotonic() + within_s
    while time.monotonic() < deadline:
        try:
            kids = Path(f"/proc/{server}/task/{server}/children").read_text().split()
        except OSError:
            kids = []
        if len(kids) == n and str(gone) not in kids:
            return [int(k) for k in kids]
        time.sleep(0.05)
    raise AssertionError(f"the server never had {n} workers")


def _long_run(run_dir: Path) -> None:
    """r00 made a minute long: a run of seconds, so a test sees its worker busy."""
    write_ftr(run_dir, "r00", frame=ftr_frame(duration_s=60.0))


def _wait_busy(worker: int, cwd: Path, client: subprocess.Popen) -> None:
    """Until ``worker`` has taken ``client``'s request (it moved to the client's folder)."""
    deadline = time.monotonic() + 60
    while os.readlink(f"/proc/{worker}/cwd") != str(cwd):
        assert time.monotonic() < deadline and client.poll() is None
        time.sleep(0.005)


def _served_by(out: Path) -> list[int]:
    """The worker pid of each run-one the server's log says it served, in order."""
    log = (out / LOG_NAME).read_text()
    return [int(p) for p in re.findall(r"served run-one .* \(worker (\d+)\): exit", log)]


def _stop(out: Path, pids: list[int]) -> None:
    subprocess.run(_client("stop", "--out", str(out)), timeout=60, check=True)
    _assert_no_server_left(out, pids, within_s=10.0)


def test_a_worker_takes_requests_in_turn_with_run_ones_output_and_exit_code(tmp_path):
    run_dir, config = _campaign(tmp_path, 2)
    out = tmp_path / "out"
    server = _serve(out, workers=1)
    (worker,) = _workers_of(server, 1)
    missing = str(run_dir / "nope.csv")
    asked = []
    for run in (str(run_dir / "r00.csv"), missing, str(run_dir / "r01.csv")):
        args = ["run-one", str(config), run, "--out", str(out)]
        # capture_output: returns only once every holder of the pipes let go of them
        served = subprocess.run(
            _client(*args), env=_env(), capture_output=True, text=True, timeout=120
        )
        direct = subprocess.run(
            [*ROLLPIPE.split(), *args[:3], "--out", str(tmp_path / "direct")],
            env=_env(), capture_output=True, text=True, timeout=120,
        )  # fmt: skip
        assert served.returncode == direct.returncode, served.stderr
        assert served.stdout == direct.stdout
        assert served.stderr.replace(str(out), "") == direct.stderr.replace(
            str(tmp_path / "direct"), ""
        )
        asked.append(served.returncode)
    assert asked == [0, 2, 0]
    assert (out / "verdict_rows" / "r00.json").exists()
    assert (out / "verdict_rows" / "r01.json").exists()
    # the same worker served all three, and it is still the one
    assert _served_by(out) == [worker, worker, worker]
    assert _workers_of(server, 1) == [worker]
    _stop(out, [server, worker])


def _start_client(args: list[str], cwd: Path) -> subprocess.Popen:
    """A client of the server, started and left running (its output piped)."""
    return subprocess.Popen(
        _client(*args), env=_env(), cwd=cwd, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True,
    )  # fmt: skip


def test_a_worker_that_dies_is_replaced_and_its_client_gets_exit_1_and_a_line(tmp_path):
    run_dir, config = _campaign(tmp_path, 2)
    config.write_text(SLOW)
    _long_run(run_dir)
    out = tmp_path / "out"
    server = _serve(out, workers=1)
    (worker,) = _workers_of(server, 1)
    args = ["run-one", str(config), str(run_dir / "r00.csv"), "--out", str(out)]
    client = _start_client(args, tmp_path)
    _wait_busy(worker, tmp_path, client)
    os.kill(worker, signal.SIGKILL)
    stdout, stderr = client.communicate(timeout=60)
    assert client.returncode == 1
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "worker" in lines[0] and "rerun make" in lines[0], stderr
    (fresh,) = _workers_of(server, 1, gone=worker)
    again = subprocess.run(_client(*args), env=_env(), capture_output=True, text=True, timeout=120)
    assert again.returncode == 0, again.stderr
    assert again.stdout.startswith("r00: ok")
    assert _served_by(out) == [fresh]
    assert "killed by SIGKILL" in (out / LOG_NAME).read_text()
    _stop(out, [server, fresh])
    assert not list(out.rglob("*.tmp"))


def test_a_request_finding_no_idle_worker_gets_a_child_of_its_own(tmp_path):
    run_dir, config = _campaign(tmp_path, 2)
    config.write_text(SLOW)
    _long_run(run_dir)
    out = tmp_path / "out"
    server = _serve(out, workers=1)
    (worker,) = _workers_of(server, 1)

    def client(run: str) -> subprocess.Popen:
        args = ["run-one", str(config), str(run_dir / f"{run}.csv"), "--out", str(out)]
        return _start_client(args, tmp_path)

    first = client("r00")
    _wait_busy(worker, tmp_path, first)
    os.kill(worker, signal.SIGSTOP)  # busy until let go: r01 cannot be its
    try:
        second = client("r01")
        stdout, stderr = second.communicate(timeout=120)
    finally:
        os.kill(worker, signal.SIGCONT)
    assert second.returncode == 0, stderr
    assert stdout.startswith("r01: ok")
    stdout, stderr = first.communicate(timeout=120)
    assert first.returncode == 0, stderr
    assert stdout.startswith("r00: ok")
    _stop(out, [server, worker])  # every line of the log written
    log = (out / LOG_NAME).read_text()
    assert _served_by(out) == [worker]  # r00
    assert re.search(r"served run-one \S+ \S+r01\.csv --out \S+: exit 0", log), log


def test_an_idle_server_exits_with_its_workers(tmp_path):
    out = tmp_path / "out"
    server = _serve(out, workers=2, idle_s=3.0)
    workers = _workers_of(server, 2)
    _assert_no_server_left(out, [server, *workers], within_s=30.0)
    assert not (out / SOCKET_NAME).exists() and not (out / PID_NAME).exists()


@needs_make
def test_make_batch_runs_every_run_one_on_makes_jobs_workers(tmp_path):
    run_dir, config = _campaign(tmp_path, 5)
    out = tmp_path / "out"
    cmd = [*_make_cmd(run_dir, out, config), "WARM_RUNS=2"]  # warm-up runs asked for
    made = subprocess.run(cmd, env=_env(), capture_output=True, text=True, timeout=300)
    assert made.returncode == 0, made.stderr
    served = _served_by(out)
    # five runs on two workers (make -j 2): every run-one went to one, some took several
    assert len(served) == 5 and len(set(served)) <= 2, served
    log = (out / LOG_NAME).read_text()
    assert re.search(r"served merge .* --jobs 2: exit 0", log), log  # a child, on make's -j
    # ... and not made: the workers warm up on their first runs
    assert "no warm-up runs (2 workers" in log and "warm-up run r0" not in log, log
    assert not any(alive(p) for p in set(served))
    assert not (out / SOCKET_NAME).exists()
    direct = tmp_path / "direct"
    run_pipeline(load_config(config), out_dir=direct, jobs=1)
    pd.testing.assert_frame_equal(
        pd.read_parquet(out / "verdicts.parquet"), pd.read_parquet(direct / "verdicts.parquet")
    )
