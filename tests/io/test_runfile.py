"""Run files per docs/RUN_FORMAT.md: formats, precedence, sampling rule."""

from __future__ import annotations

import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rollpipe.errors import RunDataError
from rollpipe.io.runfile import discover_runs, read_run, write_run
from tests.conftest import FTR_META, ftr_frame, write_fo, write_ftr


def test_csv_and_parquet_round_trip(run_dir):
    frame = ftr_frame()
    meta = {"run_id": "c", **FTR_META}
    write_run(frame, meta, run_dir)
    write_run(frame, {**meta, "run_id": "p"}, run_dir, fmt="parquet")
    write_run(frame, {**meta, "run_id": "e"}, run_dir, fmt="parquet", embed_metadata=True)
    refs = discover_runs(str(run_dir / "*"))
    assert [r.stem for r in refs] == ["c", "e", "p"]
    assert refs[1].sidecar_path is None
    for ref in refs:
        run = read_run(ref)
        np.testing.assert_allclose(run.frame["phi_deg"], frame["phi_deg"], rtol=1e-9)
        assert run.meta["ixx_kgm2"] == pytest.approx(0.05)
        assert not run.sampling["resampled"]


def test_sidecar_wins_over_embedded_metadata(run_dir):
    frame = ftr_frame()
    path = write_run(
        frame, {"run_id": "e", **FTR_META}, run_dir, fmt="parquet", embed_metadata=True
    )
    (run_dir / "e.yaml").write_text(json.dumps({"run_id": "e", **FTR_META, "ixx_kgm2": 0.07}))
    run = read_run(path)
    assert run.meta["ixx_kgm2"] == pytest.approx(0.07)


def test_parquet_without_metadata_is_an_error(run_dir):
    table = pa.Table.from_pandas(ftr_frame(), preserve_index=False)
    pq.write_table(table, run_dir / "x.parquet")
    with pytest.raises(
        RunDataError, match=r"x\.parquet: metadata: expected a sidecar x\.yaml or schema metadata"
    ):
        read_run(run_dir / "x.parquet")


def test_jitter_counts_as_uniform_but_irregular_steps_are_resampled(run_dir):
    frame = ftr_frame()
    rng = np.random.default_rng(0)
    jitter = frame.copy()
    jitter["time_s"] = jitter["time_s"] + rng.uniform(-2e-5, 2e-5, len(frame))  # 0.4 % of 10 ms max
    run = read_run(write_ftr(run_dir, "j", frame=jitter))
    assert not run.sampling["resampled"]
    irregular = frame.drop(index=range(200, 203)).reset_index(drop=True)
    run = read_run(write_ftr(run_dir, "i", frame=irregular))
    assert run.sampling["resampled"]
    assert len(run.frame) == len(frame)
    np.testing.assert_allclose(np.diff(run.frame["time_s"]), 0.01, rtol=1e-9)
    assert any("resampled" in n for n in run.notes)


def test_unknown_keys_and_columns_are_kept(run_dir):
    frame = ftr_frame()
    frame["strain_gauge_v"] = 1.5
    run = read_run(write_ftr(run_dir, "u", frame=frame, facility="16-ft TT"))
    assert run.meta["facility"] == "16-ft TT"
    assert "strain_gauge_v" in run.frame.columns


def test_forced_oscillation_requires_its_keys(run_dir):
    path = write_fo(run_dir, "fo", motion_variable="beta_deg")
    assert read_run(path).meta["forcing"] == "sine"
    bad = write_fo(run_dir, "fo2", motion="twist")
    with pytest.raises(
        RunDataError, match=r"key 'motion': expected one of roll, pitch, yaw, sway, found 'twist'"
    ):
        read_run(bad)
    missing = write_fo(run_dir, "fo3", response="cnorm")
    with pytest.raises(RunDataError, match=r"column 'cnorm': required, missing"):
        read_run(missing)


def test_bool_is_not_a_number(run_dir):
    with pytest.raises(RunDataError, match=r"key 'ixx_kgm2': expected a number, found True"):
        read_run(write_ftr(run_dir, "b", ixx_kgm2=True))


def test_writer_is_deterministic(tmp_path):
    frame = ftr_frame()
    a = write_run(frame, {"run_id": "d", **FTR_META}, tmp_path / "a")
    b = write_run(frame, {"run_id": "d", **FTR_META}, tmp_path / "b")
    assert a.read_bytes() == b.read_bytes()
    assert a.with_suffix(".yaml").read_bytes() == b.with_suffix(".yaml").read_bytes()


@settings(max_examples=25, deadline=None)
@given(
    n=st.integers(min_value=2, max_value=300),
    dt=st.floats(min_value=1e-4, max_value=0.5),
    t0=st.floats(min_value=-100.0, max_value=100.0),
    seed=st.integers(min_value=0, max_value=2**31 - 1),
    fmt=st.sampled_from(["csv", "parquet"]),
)
def test_round_trip_property(tmp_path_factory, n, dt, t0, seed, fmt):
    """Any uniform run written per docs/RUN_FORMAT.md reads back unchanged (CSV to 10 digits)."""
    rng = np.random.default_rng(seed)
    frame = ftr_frame().iloc[:0].copy()
    frame = frame.reindex(range(n))
    frame["time_s"] = t0 + dt * np.arange(n)
    frame["phi_deg"] = rng.uniform(-90, 90, n)
    frame["cl"] = rng.normal(0, 0.01, n)
    directory = tmp_path_factory.mktemp("rt")
    path = write_run(frame, {"run_id": "rt", **FTR_META}, directory, fmt=fmt)
    run = read_run(path)
    assert not run.sampling["resampled"]
    for col in ("time_s", "phi_deg", "cl"):
        np.testing.assert_allclose(run.frame[col], frame[col], rtol=1e-9, atol=1e-12)
