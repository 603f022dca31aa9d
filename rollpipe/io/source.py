"""A campaign's own files: a column map, a run log and metadata defaults (docs/RUN_FORMAT.md).

The config's ``columns:`` renames source columns to run-file columns and converts their
unit; ``run_log:`` (a CSV, one row per run: ``run_id`` and metadata keys) and
``meta_defaults:`` supply metadata a run's sidecar does not. Key by key, the sidecar
wins over the run log, which wins over the defaults.
"""

from __future__ import annotations

import difflib
import hashlib
import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from rollpipe.errors import ConfigError, RunDataError, did_you_mean
from rollpipe.io.metadata import KEYS
from rollpipe.io.units import si_factor, to_coefficient, unit_factor
from rollpipe.plain import plain

#: run-file columns with a fixed meaning (docs/RUN_FORMAT.md)
CANONICAL_COLUMNS = (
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
class ColumnMap:
    """One entry of ``columns:``: source column -> run-file column, in ``unit``."""

    source: str
    column: str
    unit: str | None = None


@dataclass(frozen=True, eq=False)
class RunSource:
    """What the config says about a campaign's files (empty: the run format as is)."""

    columns: tuple[ColumnMap, ...] = ()
    run_log: Path | None = None
    log_rows: dict[str, tuple[int, dict[str, Any]]] = field(default_factory=dict)
    meta_defaults: dict[str, Any] = field(default_factory=dict)

    @property
    def empty(self) -> bool:
        return not (self.columns or self.run_log or self.meta_defaults)

    def log_label(self, stem: str) -> str:
        """Where run ``stem``'s run-log row is, for messages."""
        line = self.log_rows[stem][0]
        return f"{self.run_log} (line {line}, run {stem!r})"

    def digest_for(self, stem: str) -> str:
        """What of this source a run ``stem`` depends on, as a hash (its stage keys
        change when its run-log row, the defaults or the column map change)."""
        what = {
            "columns": [[c.source, c.column, c.unit] for c in self.columns],
            "log_row": self.log_rows.get(stem, (0, None))[1],
            "meta_defaults": self.meta_defaults,
        }
        return hashlib.sha256(json.dumps(plain(what), sort_keys=True).encode()).hexdigest()


def _close_key(key: str, path: str) -> None:
    """A key that is nearly a known metadata key is a misspelling (did you mean)."""
    if key not in KEYS:
        hint = did_you_mean(key, KEYS)
        if hint:
            raise ConfigError(f"{path}: unknown metadata key{hint}")


def _column_entry(source: Any, value: Any) -> ColumnMap:
    path = f"columns.{source}"
    if isinstance(value, str):
        column, unit = value, None
    elif isinstance(value, dict):
        unknown = set(value) - {"column", "unit"}
        if unknown:
            bad = sorted(map(str, unknown))[0]
            raise ConfigError(
                f"{path}.{bad}: unknown key{did_you_mean(bad, ['column', 'unit'])}; "
                "known keys: column, unit"
            )
        column, unit = value.get("column"), value.get("unit")
        if not isinstance(column, str) or not column:
            raise ConfigError(f"{path}.column: expected a run-file column name, found {column!r}")
        if unit is not None and not isinstance(unit, str):
            raise ConfigError(f"{path}.unit: expected a unit name, found {unit!r}")
    else:
        raise ConfigError(
            f"{path}: expected a column name or {{column: ..., unit: ...}}, found {value!r}"
        )
    if column not in CANONICAL_COLUMNS:
        # other names are carried through; one a letter or two off a run-file column is a slip
        close = difflib.get_close_matches(column, CANONICAL_COLUMNS, n=1, cutoff=0.8)
        if close:
            raise ConfigError(
                f"{path}: expected a run-file column, found {column!r} (did you mean {close[0]!r}?)"
            )
    if unit is not None:
        factor, problem = unit_factor(column, unit)
        if problem:
            raise ConfigError(f"{path}.unit: {problem}")
    return ColumnMap(str(source), column, unit)


def _cell(key: str, text: str) -> Any:
    """A run-log cell as a metadata value: numbers as numbers, ``[a, b]`` as a list."""
    text = text.strip()
    spec = KEYS.get(key)
    if spec is not None and spec.kind == "str":
        return text
    try:
        return float(text)
    except ValueError:
        pass
    if text.startswith("[") and text.endswith("]"):
        parts = [p.strip() for p in text[1:-1].split(",")]
        try:
            return [float(p) for p in parts]
        except ValueError:
            return text
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    return text


def read_run_log(path: Path) -> dict[str, tuple[int, dict[str, Any]]]:
    """``run_id -> (line, metadata)`` of a run-log CSV; empty cells are keys not given."""
    try:
        raw = path.read_bytes()
    except (FileNotFoundError, IsADirectoryError):
        raise ConfigError(f"run_log: expected a readable CSV file, found none at {path}") from None
    try:
        table = pd.read_csv(io.BytesIO(raw), dtype=str, keep_default_na=False)
    except Exception as exc:  # any parser failure is unreadable input
        msg = " ".join(str(exc).split())
        raise ConfigError(f"run_log: {path}: expected CSV, found unparsable text ({msg})") from None
    table.columns = [str(c).strip() for c in table.columns]
    if "run_id" not in table.columns:
        present = ", ".join(table.columns[:12])
        raise ConfigError(f"run_log: {path}: expected a column 'run_id', found {present}")
    for key in table.columns:
        _close_key(key, f"run_log: {path}: column '{key}'")
    rows: dict[str, tuple[int, dict[str, Any]]] = {}
    for i, record in enumerate(table.to_dict("records")):
        run_id = str(record["run_id"]).strip()
        line = i + 2
        if not run_id:
            raise ConfigError(f"run_log: {path}: line {line}: expected a run_id, found none")
        if run_id in rows:
            first = rows[run_id][0]
            raise ConfigError(
                f"run_log: {path}: line {line}: expected one row per run, found run_id "
                f"{run_id!r} again (first at line {first})"
            )
        meta = {k: _cell(k, v) for k, v in record.items() if str(v).strip() != ""}
        meta["run_id"] = run_id
        rows[run_id] = (line, meta)
    return rows


def build_source(columns: Any, run_log: Any, meta_defaults: Any, base_dir: Path) -> RunSource:
    """The config's ``columns``, ``run_log`` and ``meta_defaults`` (paths relative to
    ``base_dir``, the config's folder). Raises :class:`ConfigError` naming the key."""
    if columns is None:
        columns = {}
    if not isinstance(columns, dict):
        raise ConfigError(
            f"columns: expected a mapping of source column -> column, found {columns!r}"
        )
    entries = tuple(_column_entry(k, v) for k, v in columns.items())
    targets: dict[str, str] = {}
    for entry in entries:
        if entry.column in targets:
            raise ConfigError(
                f"columns.{entry.source}: expected one source column per run-file column, "
                f"found {entry.column!r} also from {targets[entry.column]!r}"
            )
        targets[entry.column] = entry.source
    log_path, rows = None, {}
    if run_log is not None:
        if not isinstance(run_log, str):
            raise ConfigError(f"run_log: expected a path to a CSV file, found {run_log!r}")
        log_path = Path(run_log) if Path(run_log).is_absolute() else base_dir / run_log
        rows = read_run_log(log_path)
    if meta_defaults is None:
        meta_defaults = {}
    if not isinstance(meta_defaults, dict):
        raise ConfigError(
            f"meta_defaults: expected a mapping of metadata keys, found {meta_defaults!r}"
        )
    for key in meta_defaults:
        _close_key(str(key), f"meta_defaults.{key}")
        if key == "run_id":
            raise ConfigError("meta_defaults.run_id: expected keys shared by runs, found run_id")
    return RunSource(entries, log_path, rows, {str(k): v for k, v in meta_defaults.items()})


def resolve_meta(
    source: RunSource | None, stem: str, own: dict[str, Any] | None, own_label: str | None
) -> tuple[dict[str, Any] | None, dict[str, str]]:
    """The run's metadata key by key: its own (sidecar or embedded) > run log > defaults.

    Returns ``(meta or None if nothing supplies any, key -> where it came from)``.
    ``run_id`` defaults to the file stem when something else supplies metadata.
    """
    layers: list[tuple[dict[str, Any], str]] = []
    if source is not None and source.meta_defaults:
        layers.append((source.meta_defaults, "meta_defaults"))
    if source is not None and stem in source.log_rows:
        layers.append((source.log_rows[stem][1], source.log_label(stem)))
    if own is not None:
        layers.append((own, own_label or "sidecar"))
    if not layers:
        return None, {}
    meta: dict[str, Any] = {}
    origin: dict[str, str] = {}
    for values, label in layers:
        for key, value in values.items():
            meta[key] = value
            origin[key] = label
    if "run_id" not in meta:
        meta["run_id"] = stem
        origin["run_id"] = "file stem"
    return meta, origin


def rename_columns(frame: pd.DataFrame, source: RunSource | None, path: Path) -> pd.DataFrame:
    """Source column names -> run-file names per ``columns:`` (absent sources skipped:
    a required column then goes missing with its own message)."""
    if source is None or not source.columns:
        return frame
    renames = {c.source: c.column for c in source.columns if c.source in frame.columns}
    for src, dst in renames.items():
        if dst in frame.columns and dst not in renames:
            raise RunDataError(
                f"{path}: column '{dst}': expected one column for it, found '{dst}' and "
                f"'{src}' (mapped to it by columns.{src})"
            )
    return frame.rename(columns=renames)


def mapped_from(source: RunSource | None, column: str) -> str:
    """``" (columns: maps 'Roll' to it, not in the file)"`` for a missing column."""
    if source is None:
        return ""
    for c in source.columns:
        if c.column == column:
            return f"; config columns.{c.source} maps to it, no column '{c.source}' in the file"
    return ""


def convert_units(
    numeric: dict[str, np.ndarray], source: RunSource | None, meta: dict[str, Any], path: Path
) -> list[str]:
    """Convert mapped columns in place to their run-file unit; return what was done."""
    done: list[str] = []
    if source is None:
        return done
    # plain factors first: a moment in N m needs qbar_pa already in Pa
    order = sorted(
        (c for c in source.columns if c.unit is not None and c.column in numeric),
        key=lambda c: unit_factor(c.column, c.unit)[0] is None,
    )
    for c in order:
        factor, _ = unit_factor(c.column, str(c.unit))
        values = np.asarray(numeric[c.column], dtype=float)
        if factor is not None:
            if factor != 1.0:
                numeric[c.column] = values * factor
                done.append(f"{c.source} -> {c.column}: {c.unit} x {factor:.10g}")
            continue
        moment = c.column in ("cl", "cn")
        need = ["area_m2"] + (["span_m"] if moment else [])
        if "qbar_pa" not in numeric:
            need.append("qbar_pa")
        missing = [k for k in need if not isinstance(meta.get(k), float | int)]
        if missing:
            raise RunDataError(
                f"{path}: column '{c.source}' ({c.unit} -> {c.column}): expected "
                f"{', '.join(missing)} in the metadata to make a coefficient, found none"
            )
        qbar = numeric["qbar_pa"] if "qbar_pa" in numeric else float(meta["qbar_pa"])
        span = float(meta["span_m"]) if moment else None
        si = values * si_factor(c.column, c.unit)
        numeric[c.column] = to_coefficient(si, qbar, float(meta["area_m2"]), span)
        ref = "qbar S b" if moment else "qbar S"
        done.append(f"{c.source} -> {c.column}: {c.unit} / ({ref})")
    return done
