"""Read and write run files per RUN_FORMAT.md (contract version 1).

A run is a data file (``<run_id>.csv`` or ``<run_id>.parquet``) plus a YAML sidecar
``<run_id>.yaml``; a Parquet file may carry the metadata in its schema metadata under
``rollpipe.run`` instead (a sidecar, where present, wins).
"""

from __future__ import annotations

import glob
import hashlib
import io
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import yaml

from rollpipe.errors import RunDataError
from rollpipe.io.atomic import atomic_write_bytes, atomic_write_with
from rollpipe.io.metadata import validate_metadata
from rollpipe.io.plausibility import check_sampling, check_values
from rollpipe.plain import plain

DATA_SUFFIXES = (".csv", ".parquet")
META_KEY = "rollpipe.run"
#: Steps within this fraction of the median step count as uniform.
UNIFORM_TOL = 0.01
#: Columns with a fixed meaning (RUN_FORMAT.md); they must be numeric where present.
KNOWN_NUMERIC = (
    "time_s",
    "phi_deg",
    "cl",
    "normal_force_n",
    "theta_deg",
    "alpha_deg",
    "beta_deg",
    "mach",
    "qbar_pa",
    "cy",
    "cm",
    "cn",
    "cnorm",
    "caxial",
)


@dataclass(frozen=True)
class RunRef:
    """Where a run's files are (either may be missing: reading reports it)."""

    stem: str
    data_path: Path | None
    sidecar_path: Path | None

    @property
    def label(self) -> str:
        """The path used in messages: the data file, else the sidecar."""
        return str(self.data_path or self.sidecar_path or self.stem)


@dataclass
class NanPolicy:
    """What to do with missing values in required columns.

    Rows with a missing required value are dropped (then the sampling rule resamples
    over the hole) if every gap is at most ``max_gap_samples`` long and in all at most
    ``max_missing_fraction`` of the rows are missing; otherwise the run is an error.
    """

    max_gap_samples: int = 10
    max_missing_fraction: float = 0.02


@dataclass
class Run:
    """A validated run: raw-unit frame on a uniform time grid, metadata, provenance."""

    ref: RunRef
    frame: pd.DataFrame
    meta: dict[str, Any]
    input_hash: str
    sampling: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    @property
    def run_id(self) -> str:
        return str(self.meta["run_id"])


def discover_runs(patterns: list[str] | str, base: Path | None = None) -> list[RunRef]:
    """Group files matched by glob ``patterns`` into runs by stem (sorted by stem).

    ``*.truth.yaml`` files (simulator ground truth) and ``.*`` files are ignored.
    """
    if isinstance(patterns, str):
        patterns = [patterns]
    found: dict[str, dict[str, Path]] = {}
    for pattern in patterns:
        pat = Path(pattern)
        if base is not None and not pat.is_absolute():
            pat = base / pat
        if pat.is_dir():
            pat = pat / "*"
        for name in sorted(glob.glob(str(pat))):
            path = Path(name)
            if not path.is_file() or path.name.startswith(".") or path.name.endswith(".truth.yaml"):
                continue
            suffix = path.suffix.lower()
            if suffix in DATA_SUFFIXES:
                found.setdefault(path.stem, {})["data"] = path
            elif suffix in (".yaml", ".yml"):
                found.setdefault(path.stem, {})["meta"] = path
    refs = []
    for stem in sorted(found):
        entry = found[stem]
        data = entry.get("data")
        meta = entry.get("meta")
        if data is None and meta is not None:
            for suffix in DATA_SUFFIXES:
                cand = meta.with_suffix(suffix)
                if cand.exists():
                    data = cand
        if meta is None and data is not None:
            for suffix in (".yaml", ".yml"):
                cand = data.with_suffix(suffix)
                if cand.exists():
                    meta = cand
        refs.append(RunRef(stem, data, meta))
    return refs


def ref_for_path(path: str | os.PathLike) -> RunRef:
    """The run reference of one data file or sidecar path."""
    p = Path(path)
    refs = discover_runs([str(p.with_suffix("")) + ".*"])
    for ref in refs:
        if ref.stem == p.stem:
            return ref
    return RunRef(p.stem, p if p.suffix.lower() in DATA_SUFFIXES else None, None)


#: Most values (counted as expanded by YAML aliases) a metadata mapping may hold.
MAX_META_NODES = 10_000


def _too_big(obj: Any, budget: int) -> bool:
    """Whether ``obj`` holds more than ``budget`` values, aliases expanded (stops early)."""
    stack, seen = [obj], 0
    while stack:
        item = stack.pop()
        seen += 1
        if seen > budget:
            return True
        if isinstance(item, dict):
            stack.extend(item.keys())
            stack.extend(item.values())
        elif isinstance(item, list | tuple):
            stack.extend(item)
    return False


def _load_yaml_text(text: str, source: str) -> Any:
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or "invalid YAML"
        raise RunDataError(f"{source}: YAML syntax error{where}: {problem}") from None
    except RecursionError:
        raise RunDataError(
            f"{source}: metadata: expected plain keys and values, found nesting too deep to read"
        ) from None
    if _too_big(data, MAX_META_NODES):
        raise RunDataError(
            f"{source}: metadata: expected at most {MAX_META_NODES} values, found more "
            "(YAML aliases expanding?)"
        )
    return data


def _read_table(path: Path) -> tuple[pd.DataFrame, Any, bytes]:
    """Read a data file; return (frame, embedded metadata or None, raw bytes)."""
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise RunDataError(f"{path}: data file: expected a readable file, found none") from None
    if not raw.strip():
        raise RunDataError(
            f"{path}: data file: expected a header and data rows, found an empty file"
        )
    embedded = None
    if path.suffix.lower() == ".csv":
        try:
            frame = pd.read_csv(
                io.BytesIO(raw), dtype=str, keep_default_na=False, skipinitialspace=True
            )
        except Exception as exc:  # any parser failure is unreadable input, not a bug
            msg = " ".join(str(exc).split())
            raise RunDataError(
                f"{path}: data file: expected CSV, found unparsable text ({msg})"
            ) from None
        frame.columns = [str(c).strip() for c in frame.columns]
    else:
        try:
            table = pq.read_table(io.BytesIO(raw))
            frame = table.to_pandas()
        except Exception as exc:  # damaged files fail in many ways inside pyarrow
            msg = " ".join(str(exc).split()) or type(exc).__name__
            raise RunDataError(
                f"{path}: data file: expected Parquet, found unreadable data ({msg})"
            ) from None
        md = table.schema.metadata or {}
        if META_KEY.encode() in md:
            embedded = _load_yaml_text(
                md[META_KEY.encode()].decode("utf-8", errors="replace"), f"{path} [{META_KEY}]"
            )
    return frame, embedded, raw


def _numeric_column(frame: pd.DataFrame, name: str, path: Path) -> np.ndarray:
    col = frame[name]
    if col.dtype == object or pd.api.types.is_string_dtype(col):
        text = col.astype(str).str.strip()
        empty = text.isin(["", "nan", "NaN", "None", "<NA>"]) | col.isna()
        values = pd.to_numeric(text.where(~empty, None), errors="coerce")
        bad = values.isna() & ~empty
        if bad.any():
            i = int(np.flatnonzero(bad.to_numpy())[0])
            where = (
                f"row {i + 1} (line {i + 2})" if path.suffix.lower() == ".csv" else f"row {i + 1}"
            )
            raise RunDataError(
                f"{path}: column '{name}': expected numbers, found {text.iloc[i]!r} at {where}"
            )
        return values.to_numpy(dtype=float)
    if pd.api.types.is_bool_dtype(col) or not pd.api.types.is_numeric_dtype(col):
        raise RunDataError(f"{path}: column '{name}': expected numbers, found dtype {col.dtype}")
    return col.to_numpy(dtype=float, na_value=np.nan)


def required_columns(meta: dict[str, Any]) -> list[str]:
    """Columns a run of this metadata must have."""
    if meta["test_type"] == "free_to_roll":
        return ["time_s", "phi_deg", "cl"]
    return ["time_s", str(meta["motion_variable"]), str(meta["response"])]


def _gap_lengths(mask: np.ndarray) -> np.ndarray:
    """Lengths of the runs of ``True`` in ``mask``."""
    if not mask.any():
        return np.zeros(0, dtype=int)
    padded = np.concatenate([[False], mask, [False]]).astype(int)
    edges = np.flatnonzero(np.diff(padded))
    return edges[1::2] - edges[::2]


def _digest(data: bytes, sidecar: bytes | None) -> str:
    hasher = hashlib.sha256(data)
    if sidecar is not None:
        hasher.update(sidecar)
    return hasher.hexdigest()


def _sidecar_bytes(ref: RunRef) -> bytes | None:
    if ref.sidecar_path is not None and ref.sidecar_path.exists():
        return ref.sidecar_path.read_bytes()
    return None


def input_hash(ref: RunRef) -> str | None:
    """SHA-256 of the run's data file and sidecar bytes (``None`` if the data file is absent)."""
    if ref.data_path is None or not ref.data_path.exists():
        return None
    return _digest(ref.data_path.read_bytes(), _sidecar_bytes(ref))


def read_run(ref: RunRef | str | os.PathLike, nan_policy: NanPolicy | None = None) -> Run:
    """Read, validate and regularise one run (raw units, uniform time grid).

    Raises :class:`RunDataError` with a one-line message naming the file and the
    column or key for every violation of RUN_FORMAT.md.
    """
    if not isinstance(ref, RunRef):
        ref = ref_for_path(ref)
    policy = nan_policy or NanPolicy()
    label = ref.label
    if ref.data_path is None or not ref.data_path.exists():
        expected = f"{ref.stem}.csv or {ref.stem}.parquet"
        raise RunDataError(
            f"{label}: data file: expected {expected} beside the sidecar, found none"
        )
    path = ref.data_path
    frame, embedded, raw = _read_table(path)
    meta_bytes = _sidecar_bytes(ref)
    digest = _digest(raw, meta_bytes)

    if meta_bytes is not None:
        meta = _load_yaml_text(meta_bytes.decode("utf-8", errors="replace"), str(ref.sidecar_path))
        meta_source = str(ref.sidecar_path)
    elif embedded is not None:
        meta = embedded
        meta_source = f"{path} [{META_KEY}]"
    else:
        raise RunDataError(
            f"{path}: metadata: expected a sidecar {ref.stem}.yaml"
            + (" or schema metadata 'rollpipe.run'" if path.suffix.lower() == ".parquet" else "")
            + ", found none"
        )
    if meta is None:
        raise RunDataError(
            f"{meta_source}: metadata: expected a mapping of keys, found an empty file"
        )
    meta = validate_metadata(meta, meta_source, stem=ref.stem)

    if len(frame) == 0:
        raise RunDataError(f"{path}: data rows: expected at least 2, found a header only")
    required = required_columns(meta)
    for name in required:
        if name not in frame.columns:
            present = ", ".join(map(str, frame.columns[:12]))
            raise RunDataError(f"{path}: column '{name}': required, missing (columns: {present})")

    numeric: dict[str, np.ndarray] = {}
    for name in frame.columns:
        if name in KNOWN_NUMERIC or name in required:
            numeric[name] = _numeric_column(frame, name, path)
        else:
            # carried through untouched; numeric where the text is numeric
            col = frame[name]
            if col.dtype == object or pd.api.types.is_string_dtype(col):
                conv = pd.to_numeric(col.replace("", None), errors="coerce")
                if conv.notna().sum() == (col.replace("", None).notna()).sum():
                    numeric[name] = conv.to_numpy(dtype=float)
                else:
                    numeric[name] = col.to_numpy()
            else:
                numeric[name] = col.to_numpy()
    check_values(numeric, meta, path)
    notes: list[str] = []
    n_rows = len(frame)
    missing = np.zeros(n_rows, dtype=bool)
    for name in required:
        missing |= ~np.isfinite(numeric[name])
    n_missing = int(missing.sum())
    if n_missing:
        gaps = _gap_lengths(missing)
        frac = n_missing / n_rows
        worst = [name for name in required if (~np.isfinite(numeric[name])).any()]
        if gaps.max() > policy.max_gap_samples or frac > policy.max_missing_fraction:
            raise RunDataError(
                f"{path}: column '{worst[0]}': expected gaps of at most {policy.max_gap_samples} "
                f"samples and at most {policy.max_missing_fraction:.1%} missing, found "
                f"{n_missing} missing rows ({frac:.1%}) in {gaps.size} gaps, longest {int(gaps.max())}"
            )
        notes.append(
            f"dropped {n_missing} rows with missing {', '.join(worst)} in {gaps.size} gaps "
            f"(longest {int(gaps.max())})"
        )
        keep = ~missing
        numeric = {k: v[keep] for k, v in numeric.items()}
    t = numeric["time_s"]
    if t.size < 2:
        raise RunDataError(f"{path}: data rows: expected at least 2, found {t.size}")
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.flatnonzero(dt <= 0)[0])
        what = "a duplicate" if dt[i] == 0 else "a decrease"
        raise RunDataError(
            f"{path}: column 'time_s': expected strictly increasing times, found {what} "
            f"at row {i + 2} ({t[i]:g} s then {t[i + 1]:g} s)"
        )
    check_sampling(t, numeric, meta, path)
    step = float(np.median(dt))
    irregular = float(np.max(np.abs(dt - step)) / step)
    sampling: dict[str, Any] = {
        "dt_s": step,
        "rate_hz": 1.0 / step,
        "n_input_rows": int(n_rows),
        "n_dropped_missing": n_missing,
        "max_step_deviation": irregular,
        "resampled": False,
    }
    out = pd.DataFrame(numeric)
    if irregular > UNIFORM_TOL:
        n_new = int(np.floor((t[-1] - t[0]) / step + 1e-9)) + 1
        grid = t[0] + step * np.arange(n_new)
        cols: dict[str, np.ndarray] = {"time_s": grid}
        for name, values in numeric.items():
            if name == "time_s":
                continue
            if np.issubdtype(np.asarray(values).dtype, np.number):
                v = np.asarray(values, dtype=float)
                ok = np.isfinite(v)
                cols[name] = (
                    np.interp(grid, t[ok], v[ok]) if ok.sum() >= 2 else np.full(n_new, np.nan)
                )
            else:
                idx = np.clip(np.searchsorted(t, grid), 0, t.size - 1)
                cols[name] = np.asarray(values)[idx]
        out = pd.DataFrame(cols)
        sampling["resampled"] = True
        notes.append(
            f"time steps irregular (max deviation {irregular:.1%} of the median step "
            f"{step:.6g} s): resampled onto a uniform grid of {n_new} samples (linear)"
        )
    else:
        # floating-point jitter: treat as uniform on the nominal grid
        out["time_s"] = t
    return Run(ref, out.reset_index(drop=True), meta, digest, sampling, notes)


def _meta_text(meta: dict[str, Any]) -> str:
    return yaml.safe_dump(plain(meta), sort_keys=False, allow_unicode=True)


def write_run(
    frame: pd.DataFrame,
    meta: dict[str, Any],
    directory: str | os.PathLike,
    fmt: str = "csv",
    embed_metadata: bool = False,
    float_format: str = "%.10g",
) -> Path:
    """Write a run per RUN_FORMAT.md; return the data file's path.

    Parameters
    ----------
    frame : DataFrame
        Columns in RUN_FORMAT units (``time_s``, ``phi_deg``, ``cl``...).
    meta : dict
        Metadata; must contain ``run_id`` (the file stem).
    fmt : {"csv", "parquet"}
    embed_metadata : bool
        Parquet only: put the metadata in the schema under ``rollpipe.run`` and
        write no sidecar.
    float_format : str
        CSV number format (deterministic output for byte-identical regeneration).

    Both files are written atomically.
    """
    run_id = str(meta["run_id"])
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    text = _meta_text(meta)
    if fmt == "csv":
        data_path = directory / f"{run_id}.csv"
        csv = frame.to_csv(index=False, float_format=float_format, lineterminator="\n")
        atomic_write_bytes(data_path, csv.encode("utf-8"))
    elif fmt == "parquet":
        data_path = directory / f"{run_id}.parquet"
        table = pa.Table.from_pandas(frame, preserve_index=False)
        if embed_metadata:
            md = dict(table.schema.metadata or {})
            md[META_KEY.encode()] = json.dumps(plain(meta)).encode("utf-8")
            table = table.replace_schema_metadata(md)
        atomic_write_with(data_path, lambda tmp: pq.write_table(table, tmp))
    else:
        raise ValueError(f"fmt: expected 'csv' or 'parquet', found {fmt!r}")
    if not (fmt == "parquet" and embed_metadata):
        atomic_write_bytes(directory / f"{run_id}.yaml", text.encode("utf-8"))
    return data_path
