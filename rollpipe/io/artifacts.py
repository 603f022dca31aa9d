"""Stage artifacts per docs/OUTPUT_FORMAT.md: Parquet with JSON metadata under ``rollpipe``."""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from rollpipe._version import __version__, code_hash
from rollpipe.io.atomic import atomic_write_with
from rollpipe.plain import plain

META_KEY = b"rollpipe"
FORMAT_VERSION = 1


def to_json(value: Any) -> str:
    """Deterministic JSON text (sorted keys, NaN as null)."""
    return json.dumps(plain(value, nan_as_none=True), sort_keys=True, allow_nan=False)


def stage_key(input_hash: str, chain: list[tuple[str, dict[str, Any]]]) -> str:
    """Hash identifying a stage's output: input file, package version and code, configs
    so far."""
    text = to_json(
        {"input": input_hash, "version": __version__, "code": code_hash(), "chain": chain}
    )
    return hashlib.sha256(text.encode()).hexdigest()


def safe_name(text: str) -> str:
    """A file-name-safe version of a group id (its artifact, figures and report page)."""
    return re.sub(r"[^A-Za-z0-9_.+-]+", "_", str(text)).strip("_") or "group"


def artifact_name(index: int, stage: str) -> str:
    """``NN_<stage>.parquet`` with ``NN`` the 1-based position in the stage list."""
    return f"{index:02d}_{stage}.parquet"


def write_artifact(path: Path, frame: pd.DataFrame, info: dict[str, Any]) -> None:
    """Write ``frame`` with ``info`` as JSON schema metadata, atomically."""
    table = pa.Table.from_pandas(frame, preserve_index=False)
    md = dict(table.schema.metadata or {})
    md[META_KEY] = to_json({"format_version": FORMAT_VERSION, **info}).encode()
    table = table.replace_schema_metadata(md)
    atomic_write_with(path, lambda tmp: pq.write_table(table, tmp, compression="zstd"))


def read_artifact_info(path: Path) -> dict[str, Any] | None:
    """The ``rollpipe`` metadata of an artifact, or ``None`` if absent/unreadable."""
    try:
        md = pq.read_schema(path).metadata or {}
    except (OSError, pa.ArrowInvalid):
        return None
    raw = md.get(META_KEY)
    if raw is None:
        return None
    try:
        return json.loads(raw)
    except json.JSONDecodeError:
        return None


def read_artifact(path: Path) -> tuple[pd.DataFrame, dict[str, Any]]:
    """An artifact's frame and its ``rollpipe`` metadata."""
    table = pq.read_table(path)
    info = json.loads((table.schema.metadata or {}).get(META_KEY, b"{}"))
    return table.to_pandas(), info
