"""The campaign verdict table (docs/OUTPUT_FORMAT.md): one row per run, whatever happened."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from rollpipe.io.atomic import atomic_write_text, atomic_write_with
from rollpipe.stages.campaign_fit import campaign_key

#: column -> arrow type, in the contract's order
SCHEMA: dict[str, pa.DataType] = {
    "run_id": pa.string(),
    "test_type": pa.string(),
    "status": pa.string(),
    "error": pa.string(),
    "verdict": pa.string(),
    "verdict_evidence": pa.string(),
    "wing_drop_times_s": pa.list_(pa.float64()),
    "lco_amplitude_deg": pa.float64(),
    "lco_frequency_hz": pa.float64(),
    "mean_roll_deg": pa.float64(),
    "max_abs_roll_deg": pa.float64(),
    "fit_r2": pa.float64(),
    "fit_r2_filtered": pa.float64(),
    "n_samples": pa.int64(),
    "n_kept": pa.int64(),
    "friction_coulomb_m": pa.float64(),
    "friction_viscous_nms": pa.float64(),
    "cause": pa.string(),
    "cause_parameter": pa.string(),
    "cause_value": pa.float64(),
    "cause_stderr": pa.float64(),
    "gain_pct": pa.float64(),
    "series_id": pa.string(),
    "atf_order": pa.int64(),
    "atf_T": pa.float64(),
    "atf_T2": pa.float64(),
    "atf_time_constant_s": pa.float64(),
    "atf_time_constant2_s": pa.float64(),
    "atf_c_att": pa.float64(),
    "atf_c_sep": pa.float64(),
    "atf_c_sep2": pa.float64(),
    "atf_c_dot": pa.float64(),
    "atf_T_se": pa.float64(),
    "atf_c_att_se": pa.float64(),
    "qs_rms": pa.float64(),
    "atf_rms": pa.float64(),
    # extensions of docs/OUTPUT_FORMAT.md v1 (appended, so positions of the above stay)
    "wing_drop_times_paper_s": pa.list_(pa.float64()),
    "cause_evidence": pa.string(),
    # classify's maximum likelihood on stationary stable runs (issue 11)
    "damping_ml": pa.float64(),
    "damping_ml_se": pa.float64(),
    "stiffness_ml": pa.float64(),
    "stiffness_ml_se": pa.float64(),
    "ml_status": pa.string(),
    # the run's conditions (issue 15): from the metadata, alpha_level_deg from ingest
    "theta_deg": pa.float64(),
    "alpha_level_deg": pa.float64(),
    "mach": pa.float64(),
    "qbar_pa": pa.float64(),
    "campaign": pa.string(),
}
#: the columns :func:`verdict_row` fills from the run's metadata (no stage declares them)
CONDITIONS = ("theta_deg", "mach", "qbar_pa", "campaign")
COLUMNS = tuple(SCHEMA)


def _clean(value: Any, dtype: pa.DataType) -> Any:
    if value is None:
        return None
    if pa.types.is_floating(dtype):
        value = float(value)
        return value if math.isfinite(value) else None
    if pa.types.is_integer(dtype):
        return int(value)
    if pa.types.is_list(dtype):
        return [float(v) for v in value]
    return str(value)


def verdict_row(
    run_id: str,
    test_type: str,
    status: str,
    error: str = "",
    scalars: dict[str, Any] | None = None,
    meta: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """One verdict row; values a stage has not computed stay null.

    ``scalars`` maps verdict columns to values, each from the stage that declares the
    column (``StageSpec.verdict``; the pipeline collects them).
    """
    scalars = dict(scalars or {})
    meta = meta or {}
    row: dict[str, Any] = {name: None for name in COLUMNS}
    for name, dtype in SCHEMA.items():
        if name in scalars:
            row[name] = _clean(scalars[name], dtype)
    row.update(run_id=run_id, test_type=test_type or "", status=status, error=error or "")
    if test_type == "forced_oscillation":
        row["verdict"] = row["verdict"] or "n/a"
        if row["series_id"] is None and meta.get("series_id") is not None:
            row["series_id"] = str(meta["series_id"])
    for name in ("wing_drop_times_s", "wing_drop_times_paper_s"):
        if row[name] is None and status == "ok":
            row[name] = []
    for name in ("theta_deg", "mach", "qbar_pa"):
        if row[name] is None and meta.get(name) is not None:
            row[name] = _clean(meta[name], SCHEMA[name])
    if row["campaign"] is None:
        row["campaign"] = campaign_of(meta, test_type)
    return row


def campaign_of(meta: dict[str, Any], test_type: str) -> str | None:
    """The run's campaign: metadata ``campaign_id``, else (free to roll) campaign_fit's
    grouping by configuration (``campaign_fit.campaign_key``); ``None`` if unknown."""
    if test_type != "free_to_roll" or meta.get("mach") is None:
        return str(meta["campaign_id"]) if meta.get("campaign_id") not in (None, "") else None
    try:
        return campaign_key(meta)
    except (TypeError, ValueError):
        return None


def verdict_frame(rows: list[dict[str, Any]]) -> pd.DataFrame:
    """The verdict table as a DataFrame with the contract's columns (sorted by run)."""
    table = verdict_table(rows)
    return table.to_pandas()


def verdict_table(rows: list[dict[str, Any]]) -> pa.Table:
    """The verdict table as an Arrow table with the contract's schema."""
    rows = sorted(rows, key=lambda r: r["run_id"])
    arrays = {
        name: pa.array([r.get(name) for r in rows], type=dtype) for name, dtype in SCHEMA.items()
    }
    return pa.table(arrays)


def write_verdicts(
    rows: list[dict[str, Any]], out_dir: Path, keep_others: bool = False
) -> tuple[Path, Path]:
    """Write ``verdicts.parquet`` and ``verdicts.csv`` atomically; return their paths.

    With ``keep_others`` (a batch over a subset of the campaign, ``--runs``), rows of
    runs already in the table and not in ``rows`` are kept, so a partial rerun loses
    nothing already written.
    """
    pq_path = out_dir / "verdicts.parquet"
    csv_path = out_dir / "verdicts.csv"
    if keep_others and pq_path.exists():
        done = {r["run_id"] for r in rows}
        try:
            old = pq.read_table(pq_path).to_pylist()
        except (OSError, pa.ArrowInvalid):
            old = []
        rows = rows + [r for r in old if r.get("run_id") not in done]
    table = verdict_table(rows)
    atomic_write_with(pq_path, lambda tmp: pq.write_table(table, tmp))
    frame = table.to_pandas()
    for name in ("wing_drop_times_s", "wing_drop_times_paper_s"):
        frame[name] = ["" if v is None else ";".join(f"{x:.6g}" for x in v) for v in frame[name]]
    atomic_write_text(csv_path, frame.to_csv(index=False, lineterminator="\n"))
    return pq_path, csv_path
