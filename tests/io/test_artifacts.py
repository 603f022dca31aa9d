"""Artifacts open with pandas and pyarrow, keep metadata, and are written atomically."""

from __future__ import annotations

import json

import pandas as pd
import pyarrow.parquet as pq
import pytest

from rollpipe import __version__
from rollpipe.config import load_config
from rollpipe.io import artifacts
from rollpipe.pipeline import run_pipeline
from rollpipe.stages import REGISTRY
from rollpipe.verdicts import COLUMNS
from tests.conftest import ftr_frame, write_fo, write_ftr


@pytest.fixture
def done(run_dir, config_file, tmp_path):
    write_ftr(run_dir, "a")
    write_fo(run_dir, "fo1")
    report = run_pipeline(load_config(config_file()))
    return tmp_path / "out", report


def test_artifact_contents_and_metadata(done):
    out, report = done
    assert report.exit_code == 0
    path = out / "a" / "01_ingest.parquet"
    frame = pd.read_parquet(path)
    table = pq.read_table(path)
    assert len(frame) == table.num_rows == 500
    info = json.loads(table.schema.metadata[b"rollpipe"])
    assert info["version"] == __version__
    assert info["stage"] == "ingest"
    assert info["run"]["run_id"] == "a" and info["run"]["ixx_kgm2"] == 0.05
    assert info["config"]["polyorder"] == 5
    assert len(info["input_hash"]) == 64
    assert info["scalars"]["n_samples"] == 500
    for col in REGISTRY["ingest"].columns["free_to_roll"]:
        assert col in frame.columns
    fo = pd.read_parquet(out / "fo1" / "01_ingest.parquet")
    for col in REGISTRY["ingest"].columns["forced_oscillation"]:
        assert col in fo.columns


def test_verdict_table_has_contract_columns(done):
    out, _ = done
    v = pd.read_parquet(out / "verdicts.parquet")
    assert tuple(v.columns) == COLUMNS
    c = pd.read_csv(out / "verdicts.csv")
    assert tuple(c.columns) == COLUMNS
    row = v.set_index("run_id").loc["fo1"]
    assert row["verdict"] == "n/a" and row["test_type"] == "forced_oscillation"
    ftr = v.set_index("run_id").loc["a"]
    assert ftr["status"] == "ok" and ftr["n_samples"] == 500
    assert ftr["max_abs_roll_deg"] == pytest.approx(
        ftr_frame()["phi_deg"].abs().max(), rel=1e-9
    )  # CSV keeps 10 digits
    assert pd.isna(ftr["fit_r2"])  # not computable yet: null, not a made-up number


def test_failed_write_leaves_previous_artifact_intact(done, monkeypatch):
    out, _ = done
    path = out / "a" / "01_ingest.parquet"
    before = path.read_bytes()

    def broken(table, where, **kw):
        with open(where, "wb") as fh:
            fh.write(b"PAR1 half")
        raise OSError("disk full")

    monkeypatch.setattr(artifacts.pq, "write_table", broken)
    with pytest.raises(OSError, match="disk full"):
        artifacts.write_artifact(path, pd.DataFrame({"x": [1.0]}), {"stage": "ingest"})
    assert path.read_bytes() == before
    # nothing half-written beside it (the run's report page is an output too)
    assert [p.name for p in path.parent.iterdir() if p.name != "index.html"] == [
        "01_ingest.parquet"
    ]


def test_atomic_writes_get_the_usual_file_mode(tmp_path):
    import os

    from rollpipe.io.atomic import atomic_write_text

    path = tmp_path / "x.txt"
    atomic_write_text(path, "hello")
    mask = os.umask(0)
    os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~mask
