"""A batch that survives anything: dying workers, interruption, shards sharing a folder,
and the Makefile batch (one make target per run)."""

from __future__ import annotations

import functools
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from rollpipe.cli import app
from rollpipe.config import load_config
from rollpipe.pipeline import run_pipeline
from tests.conftest import ftr_frame, write_ftr
from tests.pipeline._workers import die_on, hang_on

ROOT = Path(__file__).resolve().parents[2]
CONFIG = "runs: [runs/*]\nout: out\nreport:\n  plots: false\npipeline:\n  free_to_roll: [ingest, friction]\n"


def _runs(run_dir: Path, n: int) -> list[str]:
    ids = [f"r{i:02d}" for i in range(n)]
    for i, run_id in enumerate(ids):
        write_ftr(run_dir, run_id, frame=ftr_frame(seed=i))
    return ids


def _config(tmp_path: Path) -> Path:
    path = tmp_path / "config.yaml"
    path.write_text(CONFIG)
    return path


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    return env


def test_a_dying_worker_gives_one_error_row_and_the_batch_goes_on(run_dir, tmp_path):
    ids = _runs(run_dir, 5)
    out = tmp_path / "out"
    cfg = load_config(_config(tmp_path))
    report = run_pipeline(cfg, out_dir=out, jobs=2, worker=functools.partial(die_on, "r02"))
    table = pd.read_parquet(out / "verdicts.parquet")
    assert sorted(table["run_id"]) == ids
    rows = table.set_index("run_id")
    assert rows.loc["r02", "status"] == "error"
    assert "worker process died twice" in rows.loc["r02", "error"]
    assert "SIGKILL" in rows.loc["r02", "error"]
    assert (rows.drop(index="r02")["status"] == "ok").all()
    assert report.exit_code == 1  # a crash is an internal error
    assert (out / "report.md").exists() and "r02" in (out / "report.md").read_text()
    assert (out / "verdicts.csv").exists()
    row = json.loads((out / "verdict_rows" / "r02.json").read_text())
    assert row["outcome"]["status"] == "error"


def test_an_interrupted_batch_leaves_a_valid_table_of_what_finished(run_dir, tmp_path):
    ids = _runs(run_dir, 10)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "tests.pipeline._workers", str(_config(tmp_path)), str(out)]
    proc = subprocess.Popen(
        [*cmd, "2", "0.7"], cwd=ROOT, env=_env(), start_new_session=True
    )  # two workers, each run 0.7 s or more
    try:
        deadline = time.monotonic() + 60
        while len(list(out.glob("verdict_rows/*.json"))) < 3 and time.monotonic() < deadline:
            assert proc.poll() is None, "the batch ended before it was interrupted"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the parent and its workers, mid-batch
        proc.wait()
    finished = {p.stem for p in out.glob("verdict_rows/*.json")}
    assert 3 <= len(finished) < len(ids)
    table = pd.read_parquet(out / "verdicts.parquet")
    csv = pd.read_csv(out / "verdicts.csv")
    assert set(table["run_id"]) <= finished and len(table) >= len(finished) - 1
    assert table["run_id"].is_unique and (table["status"] == "ok").all()
    # each file is whole (written atomically); the kill may fall between the two
    assert set(csv["run_id"]) <= finished and csv["run_id"].is_unique
    assert not (out / "report.md").exists()


def test_two_processes_into_one_folder_lose_no_row(run_dir, tmp_path):
    ids = _runs(run_dir, 8)
    out = tmp_path / "out"
    config = _config(tmp_path)
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "rollpipe", "run", str(config), "--out", str(out)]
            + [a for r in half for a in ("--runs", str(run_dir / f"{r}.*"))],
            cwd=ROOT,
            env=_env(),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        for half in (ids[::2], ids[1::2])
    ]
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    table = pd.read_parquet(out / "verdicts.parquet")
    assert sorted(table["run_id"]) == ids  # every run exactly once
    assert (table["status"] == "ok").all()
    assert sorted(pd.read_csv(out / "verdicts.csv")["run_id"]) == ids
    report = (out / "report.md").read_text()
    assert "8 runs, 0 errors" in report
    assert all(f"### {r}" in report for r in ids)


def test_a_hung_run_is_killed_retried_once_then_an_error_row(run_dir, tmp_path):
    ids = _runs(run_dir, 3)
    out = tmp_path / "out"
    cfg = load_config(_config(tmp_path))
    t0 = time.monotonic()
    report = run_pipeline(
        cfg, out_dir=out, jobs=2, worker=functools.partial(hang_on, "r01"), run_timeout_s=1.0
    )
    assert time.monotonic() - t0 < 60  # not the hour the run would hang
    rows = pd.read_parquet(out / "verdicts.parquet").set_index("run_id")
    assert sorted(rows.index) == ids
    assert rows.loc["r01", "status"] == "error"
    assert "ran past the run timeout of 1 s" in rows.loc["r01", "error"]
    assert "twice" in rows.loc["r01", "error"]
    assert (rows.drop(index="r01")["status"] == "ok").all()
    assert report.exit_code == 1


@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
def test_make_batch_in_parallel_and_rerun_redoes_only_changed_runs(run_dir, tmp_path):
    ids = _runs(run_dir, 4)
    out = tmp_path / "out"
    config = _config(tmp_path)
    make = [
        "make",
        "-C",
        str(ROOT),
        "-j",
        "2",
        "batch",
        f"RUNS={run_dir}",
        f"OUT={out}",
        f"CONFIG={config}",
        f"ROLLPIPE={sys.executable} -m rollpipe",
    ]
    first = subprocess.run(make, env=_env(), capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    assert first.stdout.count(" run-one ") == 4 and first.stdout.count(" merge ") == 1
    table = pd.read_parquet(out / "verdicts.parquet")
    assert sorted(table["run_id"]) == ids and (table["status"] == "ok").all()
    assert "4 runs, 0 errors" in (out / "report.md").read_text()
    # the same rows as `rollpipe run` writes
    direct = tmp_path / "direct"
    run_pipeline(load_config(config), out_dir=direct)
    expected = pd.read_parquet(direct / "verdicts.parquet")
    pd.testing.assert_frame_equal(table, expected)
    again = subprocess.run(make, env=_env(), capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and "run-one" not in again.stdout
    write_ftr(run_dir, "r01", frame=ftr_frame(seed=11))  # one input changes
    third = subprocess.run(make, env=_env(), capture_output=True, text=True, timeout=300)
    assert third.returncode == 0, third.stderr
    assert third.stdout.count(" run-one ") == 1 and "r01.csv" in third.stdout
    assert " merge " in third.stdout


def test_a_subset_brings_out_of_date_rows_of_other_runs_up_to_date(run_dir, tmp_path):
    _runs(run_dir, 2)
    out = tmp_path / "out"
    config = _config(tmp_path)
    run_pipeline(load_config(config), runs=[str(run_dir / "r00.*")], out_dir=out)
    before = json.loads((out / "verdict_rows" / "r00.json").read_text())["outcome"]
    # the other run's row is up to date: taken from its file, the run is not redone
    run_pipeline(load_config(config), runs=[str(run_dir / "r01.*")], out_dir=out)
    same = json.loads((out / "verdict_rows" / "r00.json").read_text())["outcome"]
    assert same == before
    # after a config change it is out of date: brought up to date from its artifacts
    config.write_text(CONFIG + "stages:\n  ingest:\n    polyorder: 4\n")
    report = run_pipeline(load_config(config), runs=[str(run_dir / "r01.*")], out_dir=out)
    after = json.loads((out / "verdict_rows" / "r00.json").read_text())["outcome"]
    assert after["last_key"] != before["last_key"]
    assert [o.run_id for o in report.outcomes] == ["r01"]
    assert sorted(pd.read_parquet(out / "verdicts.parquet")["run_id"]) == ["r00", "r01"]


def test_run_one_records_an_error_row_and_merge_exits_2_for_it(run_dir, tmp_path):
    runner = CliRunner()
    _runs(run_dir, 1)
    (run_dir / "bad.csv").write_text("time_s,phi_deg,cl\n0,abc,0\n")
    (run_dir / "bad.yaml").write_text((run_dir / "r00.yaml").read_text().replace("r00", "bad"))
    out, config = tmp_path / "out", str(_config(tmp_path))
    empty = runner.invoke(app, ["merge", config, "--out", str(out)])
    assert empty.exit_code == 2 and "no such output folder" in empty.stderr
    for name in ("r00.csv", "bad.csv"):
        one = runner.invoke(app, ["run-one", config, str(run_dir / name), "--out", str(out)])
        assert one.exit_code == 0, one.output  # the row is written, error or not
    assert "error: " in one.stderr and "bad.csv" in one.stderr
    assert not (out / "bad").exists()  # no artifact, no run folder for a failed run
    merged = runner.invoke(app, ["merge", config, "--out", str(out)])
    assert merged.exit_code == 2, merged.output
    table = pd.read_parquet(out / "verdicts.parquet").set_index("run_id")
    assert table.loc["bad", "status"] == "error" and table.loc["r00", "status"] == "ok"


def test_make_batch_takes_bare_data_files_with_a_run_log(tmp_path):
    """Runs without sidecars, their metadata from the config's run log (issue 17): each is
    a make target; the log in the runs folder is not taken for a run, and editing it
    (RUN_LOG=) redoes the runs."""
    from tests.conftest import FTR_META

    run_dir = tmp_path / "runs"
    run_dir.mkdir()
    ids = ["b00", "b01"]
    for i, run_id in enumerate(ids):
        ftr_frame(seed=i).to_csv(run_dir / f"{run_id}.csv", index=False)
    log = run_dir / "log.csv"
    pd.DataFrame([{"run_id": r, **FTR_META} for r in ids]).to_csv(log, index=False)
    config = tmp_path / "config.yaml"
    config.write_text(CONFIG + "run_log: runs/log.csv\n")
    out = tmp_path / "out"
    make = [
        "make", "-C", str(ROOT), "-j", "2", "batch", f"RUNS={run_dir}", f"OUT={out}",
        f"CONFIG={config}", f"RUN_LOG={log}", f"ROLLPIPE={sys.executable} -m rollpipe",
    ]  # fmt: skip
    first = subprocess.run(make, env=_env(), capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    assert first.stdout.count(" run-one ") == 2 and "log.csv --out" not in first.stdout
    table = pd.read_parquet(out / "verdicts.parquet")
    assert sorted(table["run_id"]) == ids and (table["status"] == "ok").all()
    time.sleep(1.1)  # make compares modification times
    log.write_text(log.read_text())
    again = subprocess.run(make, env=_env(), capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and again.stdout.count(" run-one ") == 2
