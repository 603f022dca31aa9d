"""The fork server of a make batch (``rollpipe serve`` + ``rollpipe/serve_client.py``):
the same rows, exit codes and messages as ``rollpipe run-one``, and no server left
once make has ended, however it ended."""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from rollpipe.config import load_config
from rollpipe.pipeline import run_pipeline
from rollpipe.serve import LOG_NAME, PID_NAME
from rollpipe.serve_client import SOCKET_NAME, alive
from tests.conftest import ftr_frame, write_ftr

ROOT = Path(__file__).resolve().parents[1]
CLIENT = ROOT / "rollpipe" / "serve_client.py"
CONFIG = "runs: [runs/*]\nout: out\nreport:\n  plots: false\npipeline:\n  free_to_roll: [ingest, friction]\n"
ROLLPIPE = f"{sys.executable} -m rollpipe"

needs_make = pytest.mark.skipif(shutil.which("make") is None, reason="needs make")


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    return env


def _campaign(tmp_path: Path, n: int, bad: bool = False) -> tuple[Path, Path]:
    run_dir = tmp_path / "runs"
    run_dir.mkdir()
    for i in range(n):
        write_ftr(run_dir, f"r{i:02d}", frame=ftr_frame(seed=i))
    if bad:  # a run whose data cannot be read: an error row, not a failed target
        (run_dir / "bad.csv").write_text("time_s,phi_deg,cl\n0,abc,0\n")
        (run_dir / "bad.yaml").write_text((run_dir / "r00.yaml").read_text().replace("r00", "bad"))
    config = tmp_path / "config.yaml"
    config.write_text(CONFIG)
    return run_dir, config


def _make_cmd(run_dir: Path, out: Path, config: Path) -> list[str]:
    return [
        "make", "-C", str(ROOT), "-j", "2", "batch", f"RUNS={run_dir}", f"OUT={out}",
        f"CONFIG={config}", f"ROLLPIPE={ROLLPIPE}",
    ]  # fmt: skip


def _make(run_dir: Path, out: Path, config: Path) -> subprocess.CompletedProcess:
    cmd = _make_cmd(run_dir, out, config)
    return subprocess.run(cmd, env=_env(), capture_output=True, text=True, timeout=300)


def _start_slow_make(
    tmp_path: Path, n: int, **popen: object
) -> tuple[subprocess.Popen, Path, Path]:
    """``make -j 2 batch`` in the background on ``n`` runs of a few seconds each:
    (make, its output folder, the config)."""
    run_dir, config = _campaign(tmp_path, n)
    config.write_text(CONFIG.replace("[ingest, friction]", "[ingest, friction, filter, fuzzy_fit]"))
    out = tmp_path / "out"
    cmd = _make_cmd(run_dir, out, config)
    return subprocess.Popen(cmd, env=_env(), text=True, **popen), out, config


def _server_pids(stdout: str) -> list[int]:
    return [int(p) for p in re.findall(r"rollpipe serve: pid (\d+)", stdout)]


def _assert_no_server_left(out: Path, pids: list[int], within_s: float = 5.0) -> None:
    deadline = time.monotonic() + within_s
    while any(alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert pids and not any(alive(p) for p in pids)
    assert not (out / SOCKET_NAME).exists() and not (out / PID_NAME).exists()


@needs_make
def test_make_batch_through_the_fork_server_gives_the_rows_of_jobs_1(tmp_path):
    run_dir, config = _campaign(tmp_path, 3, bad=True)
    out = tmp_path / "out"
    made = _make(run_dir, out, config)
    # the bad run's row says error, so the merge (and make) exit 2, with its message
    assert made.returncode == 2, made.stderr
    assert re.search(r"error: .*bad\.csv", made.stderr), made.stderr
    assert made.stdout.count(" run-one ") == 4 and made.stdout.count(" merge ") == 1
    pids = _server_pids(made.stdout)
    assert len(pids) == 1, made.stdout
    # every run-one and the merge went through the server (none fell back)
    served = (out / LOG_NAME).read_text()
    assert served.count("served run-one") == 4 and served.count("served merge") == 1, served
    assert "served merge" in served and "exit 2" in served.splitlines()[-1]
    # the verdict rows, values compared, are those of `rollpipe run --jobs 1`
    direct = tmp_path / "direct"
    run_pipeline(load_config(config), out_dir=direct, jobs=1)
    pd.testing.assert_frame_equal(
        pd.read_parquet(out / "verdicts.parquet"), pd.read_parquet(direct / "verdicts.parquet")
    )
    _assert_no_server_left(out, pids, within_s=2.0)


@needs_make
def test_a_failing_target_exits_2_with_run_ones_message_and_leaves_no_server(tmp_path):
    run_dir, config = _campaign(tmp_path, 2)
    config.write_text("runs: [unclosed\n")  # every run-one exits 2: no row can be written
    out = tmp_path / "out"
    made = _make(run_dir, out, config)
    assert made.returncode == 2
    direct = subprocess.run(
        [sys.executable, "-m", "rollpipe", "run-one", str(config), str(run_dir / "r00.csv"),
         "--out", str(out)],
        env=_env(), capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert direct.returncode == 2 and direct.stderr.startswith("error: ")
    assert direct.stderr.strip() in made.stderr.splitlines(), made.stderr  # the same line
    assert " merge " not in made.stdout
    _assert_no_server_left(out, _server_pids(made.stdout))


def test_without_a_server_the_client_runs_run_one_itself(tmp_path):
    run_dir, config = _campaign(tmp_path, 1)
    out = tmp_path / "out"
    out.mkdir()
    (out / SOCKET_NAME).write_text("")  # a dead server's socket file: nobody listens
    cmd = [sys.executable, "-I", "-S", str(CLIENT), "--via", ROLLPIPE, "run-one", str(config),
           str(run_dir / "r00.csv"), "--out", str(out)]  # fmt: skip
    done = subprocess.run(cmd, env=_env(), capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "r00: ok, verdict -"
    assert (out / "verdict_rows" / "r00.json").exists()


@pytest.mark.slow
@needs_make
def test_an_interrupted_make_leaves_no_server_and_no_child(tmp_path):
    make, out, _ = _start_slow_make(tmp_path, 2, stdout=subprocess.PIPE, start_new_session=True)
    pid, children = _children_of_server(out, 2)
    os.killpg(make.pid, signal.SIGINT)  # Ctrl-C: make and its recipes
    make.communicate(timeout=60)
    _assert_no_server_left(out, [pid, *children], within_s=10.0)
    assert not list(out.rglob("*.tmp"))  # no half-written file


def _children_of_server(out: Path, n: int, within_s: float = 60.0) -> tuple[int, list[int]]:
    """The server's pid (from its pid file) once it runs ``n`` children, and theirs."""
    deadline = time.monotonic() + within_s
    while time.monotonic() < deadline:
        time.sleep(0.05)
        try:
            pid = int((out / PID_NAME).read_text().split('"pid": ')[1].split(",")[0])
            kids = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
        except (OSError, IndexError, ValueError):
            continue
        if len(kids) == n:
            return pid, [int(k) for k in kids]
    raise AssertionError(f"the server never ran {n} children")


@pytest.mark.slow
@needs_make
def test_a_killed_server_loses_nothing(tmp_path):
    """SIGKILL the server with two runs in its children: they finish and report their
    exit; the later targets and the merge run without it (run-one, merge themselves)."""
    make, out, config = _start_slow_make(
        tmp_path, 4, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    pid, _ = _children_of_server(out, 2)
    os.kill(pid, signal.SIGKILL)
    stdout, stderr = make.communicate(timeout=300)
    assert make.returncode == 0, stderr
    assert stdout.count(" run-one ") == 4
    direct = tmp_path / "direct"
    run_pipeline(load_config(config), out_dir=direct, jobs=1)
    pd.testing.assert_frame_equal(
        pd.read_parquet(out / "verdicts.parquet"), pd.read_parquet(direct / "verdicts.parquet")
    )
    assert not list(out.rglob("*.tmp"))


@pytest.mark.slow
def test_an_idle_server_exits(tmp_path):
    out = tmp_path / "out"
    started = subprocess.run(
        [sys.executable, "-m", "rollpipe", "serve", "--out", str(out), "--idle-timeout", "1"],
        env=_env(), capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert started.returncode == 0, started.stderr
    (pid,) = _server_pids(started.stdout)
    _assert_no_server_left(out, [pid], within_s=30.0)


def test_the_warm_up_runs_one_run_per_test_type_and_leaves_no_files(tmp_path, monkeypatch):
    from rollpipe.serve_warm import warm_up, warm_up_runs
    from tests.conftest import write_fo

    run_dir, config = _campaign(tmp_path, 2)
    write_fo(run_dir, "fo00")
    before = sorted(p.name for p in tmp_path.rglob("*"))
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    monkeypatch.setattr("tempfile.tempdir", str(scratch))
    warm_up(("rollpipe.cli",))
    lines = warm_up_runs(config, sorted(run_dir.glob("*.csv")))
    # the first run of each type, both through the pipeline
    assert [line.split(":")[0] for line in lines] == ["warm-up run fo00", "warm-up run r00"]
    assert all(": ok," in line for line in lines), lines
    assert not any(scratch.iterdir())
    assert sorted(p.name for p in tmp_path.rglob("*")) == sorted([*before, "scratch"])


@needs_make
def test_a_long_batch_warms_the_server_up_and_merges_on_makes_jobs(tmp_path):
    run_dir, config = _campaign(tmp_path, 3)
    out = tmp_path / "out"
    # the warm-up runs are those of a server without workers (workers warm up on their
    # own first runs: tests/test_serve_workers.py)
    cmd = [*_make_cmd(run_dir, out, config), "WARM_RUNS=2", "SERVE_WORKERS=0"]
    made = subprocess.run(cmd, env=_env(), capture_output=True, text=True, timeout=300)
    assert made.returncode == 0, made.stderr
    log = (out / LOG_NAME).read_text()
    assert "rollpipe serve: warm-up run r00: ok" in log, log
    assert re.search(r"served merge .* --jobs 2: exit 0", log), log
    direct = tmp_path / "direct"
    run_pipeline(load_config(config), out_dir=direct, jobs=1)
    pd.testing.assert_frame_equal(
        pd.read_parquet(out / "verdicts.parquet"), pd.read_parquet(direct / "verdicts.parquet")
    )
