"""The Dask executor: the same artifacts and verdicts as the local pool, a dying worker
survived, BLAS pinned to one thread in every executor, dask imported only when chosen."""

from __future__ import annotations

import functools
import json
import re
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from rollpipe.cli import app
from rollpipe.config import load_config
from rollpipe.pipeline import run_pipeline
from rollpipe.pipeline.executor import ONE_THREAD
from rollpipe.pipeline.pool import LocalPool
from tests.conftest import ftr_frame, write_ftr
from tests.pipeline._workers import blas_env, die_on

pytest.importorskip("distributed")

ROOT = Path(__file__).resolve().parents[2]
#: two runs of one frequency series (a group stage) and a free-to-roll run to classify
SAMPLES = ("fo_sway_a25_f0.5hz", "fo_sway_a25_f1.0hz", "ftr_stable_a6")
CONFIG = """runs: [runs/*]
out: out
report:
  plots: false
pipeline:
  free_to_roll: [ingest, friction, filter, fuzzy_fit, derivatives, classify]
  forced_oscillation: [ingest, frequency_response, atf_fit]
"""


def _artifacts(out: Path) -> dict[str, tuple]:
    found = {}
    for path in sorted(out.rglob("*.parquet")):
        if path.parent == out:  # verdicts.parquet: compared as a table
            continue
        table = pq.read_table(path)
        raw = (table.schema.metadata or {}).get(b"rollpipe")
        found[str(path.relative_to(out))] = (table, json.loads(raw) if raw else {})
    return found


def test_dask_localcluster_gives_the_local_pools_artifacts_and_verdicts(tmp_path):
    runs = tmp_path / "runs"
    runs.mkdir()
    for stem in SAMPLES:
        for suffix in (".csv", ".yaml"):
            shutil.copyfile(ROOT / "sample_runs" / f"{stem}{suffix}", runs / f"{stem}{suffix}")
    config = tmp_path / "config.yaml"
    config.write_text(CONFIG)
    outs = {"local": tmp_path / "out_local", "dask": tmp_path / "out_dask"}
    for executor, out in outs.items():
        args = ["run", str(config), "--out", str(out), "--jobs", "2", "--executor", executor]
        result = CliRunner().invoke(app, args)
        assert result.exit_code == 0, result.output

    local, remote = _artifacts(outs["local"]), _artifacts(outs["dask"])
    assert sorted(local) == sorted(remote)
    assert any(name.startswith("series/") for name in local)  # the group stage ran too
    for name, (table, info) in local.items():
        other, other_info = remote[name]
        assert table.equals(other), name  # every data column, byte for byte
        assert info == other_info, name
        text = json.dumps(info)
        for leak in (str(outs["local"]), str(tmp_path / "out"), socket.gethostname()):
            assert leak not in text, (name, leak)
        assert "dask-scratch" not in text and not re.search(r"\d{4}-\d\d-\d\dT\d\d:", text)
    # every file byte for byte (parquet, plot data, verdicts, report.md), except the
    # row files, which name the output folder they were written into
    files = {
        str(p.relative_to(outs["local"]))
        for p in outs["local"].rglob("*")
        if p.is_file() and "verdict_rows" not in p.parts and p.name != ".rollpipe.lock"
    }
    assert files
    for name in sorted(files):
        assert (outs["local"] / name).read_bytes() == (outs["dask"] / name).read_bytes(), name
    tables = [pd.read_parquet(out / "verdicts.parquet") for out in outs.values()]
    pd.testing.assert_frame_equal(tables[0], tables[1])
    assert (tables[0]["status"] == "ok").all()


def test_a_dying_dask_worker_gives_one_error_row_and_the_batch_goes_on(run_dir, tmp_path):
    for i in range(3):
        write_ftr(run_dir, f"r{i:02d}", frame=ftr_frame(seed=i))
    config = tmp_path / "config.yaml"
    config.write_text(
        "runs: [runs/*]\nout: out\nreport:\n  plots: false\n"
        "pipeline:\n  free_to_roll: [ingest, friction]\n"
    )
    report = run_pipeline(
        load_config(config),
        out_dir=tmp_path / "out",
        jobs=2,
        worker=functools.partial(die_on, "r01"),
        executor="dask",
    )
    status = {o.run_id: o.status for o in report.outcomes}
    assert status == {"r00": "ok", "r01": "error", "r02": "ok"}
    lost = next(o for o in report.outcomes if o.run_id == "r01")
    assert "died twice" in lost.error and lost.error_kind == "internal"
    table = pd.read_parquet(tmp_path / "out" / "verdicts.parquet")
    assert table.set_index("run_id").loc["r01", "status"] == "error"
    assert (tmp_path / "out" / "verdict_rows" / "r01.json").exists()


def test_blas_is_pinned_to_one_thread_in_every_executor():
    from rollpipe.pipeline.dask_pool import DaskExecutor

    for executor in (LocalPool(2), DaskExecutor(jobs=2)):
        seen: list[dict] = []
        try:
            executor.map(
                blas_env, [0, 1, 2], lambda _, env, seen=seen: seen.append(env), pytest.fail
            )
        finally:
            executor.close()
        assert seen == [ONE_THREAD] * 3, executor.name


def test_importing_the_pipeline_does_not_import_dask():
    code = (
        "import sys, rollpipe.pipeline, rollpipe.cli; "
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed')))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True
    )
    assert done.stdout.strip() == "[]"


def test_scheduler_without_the_dask_executor_is_bad_input(run_dir, config_file):
    write_ftr(run_dir, "r00", frame=ftr_frame(seed=0))
    result = CliRunner().invoke(
        app, ["run", str(config_file()), "--scheduler", "tcp://127.0.0.1:8786"]
    )
    assert result.exit_code == 2
    assert "--scheduler: expected --executor dask" in result.output


def test_runs_go_to_a_scheduler_given_by_address(run_dir, tmp_path):
    import dask
    import distributed

    from rollpipe.pipeline.dask_pool import LOCAL_SCHEDULER

    for i in range(2):
        write_ftr(run_dir, f"r{i:02d}", frame=ftr_frame(seed=i))
    config = tmp_path / "config.yaml"
    config.write_text(
        "runs: [runs/*]\nout: out\nreport:\n  plots: false\n"
        "pipeline:\n  free_to_roll: [ingest, friction]\n"
    )
    with (
        dask.config.set(LOCAL_SCHEDULER),
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=1, dashboard_address=None
        ) as cluster,
    ):
        args = ["run", str(config), "--executor", "dask", "--scheduler", cluster.scheduler_address]
        result = CliRunner().invoke(app, [*args, "--out", str(tmp_path / "out_dask")])
        assert result.exit_code == 0, result.output
    result = CliRunner().invoke(app, ["run", str(config), "--out", str(tmp_path / "out_local")])
    assert result.exit_code == 0, result.output
    for name in ("verdicts.csv", "r00/02_friction.parquet", "r01/02_friction.parquet"):
        assert (tmp_path / "out_dask" / name).read_bytes() == (
            tmp_path / "out_local" / name
        ).read_bytes()
