"""Per-run verdict-row files: ``<out>/verdict_rows/<run_id>.json``, written as each run ends.

A row file holds the run's outcome (its verdict row, notes, the scalars and hand-offs
the group stages read, the last artifact and its stage key) and where its input files
are, so a merge (the end of a batch, ``rollpipe merge``, the last of several processes
sharing an output folder) rebuilds the verdict table, the group stages and the report
from the files of every finished run without rerunning it. Written atomically: a
reader sees the old file or the new one, never half of one. They sit in a folder of
their own, not in ``<out>/<run_id>/``, so a run that failed before any stage leaves
no run folder (no artifact is written for it).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

from rollpipe.io.atomic import atomic_write_text
from rollpipe.io.runfile import RunRef
from rollpipe.pipeline.outcomes import RunOutcome
from rollpipe.plain import plain

ROW_DIR = "verdict_rows"
FORMAT = 1


def row_file(out_dir: Path, run_id: str) -> Path:
    """Where run ``run_id``'s row file is."""
    return out_dir / ROW_DIR / f"{run_id}.json"


def write_row_file(outcome: RunOutcome, ref: RunRef, out_dir: Path, digest: str | None) -> Path:
    """Write the row file of a finished run (ok or error) atomically; return its path."""
    fields = plain(outcome)
    fields["last_artifact"] = str(outcome.last_artifact) if outcome.last_artifact else None
    record = {
        "format": FORMAT,
        "input_files": [str(p.resolve()) for p in (ref.data_path, ref.sidecar_path) if p],
        "input_hash": digest,
        "outcome": fields,
    }
    path = row_file(out_dir, outcome.run_id)
    atomic_write_text(path, json.dumps(record, indent=1, allow_nan=True) + "\n")
    return path


@dataclasses.dataclass
class RowRecord:
    """A row file read back: the outcome, the run's files, the input hash it was made from."""

    outcome: RunOutcome
    ref: RunRef
    input_hash: str | None


def read_row_file(path: Path) -> RowRecord | None:
    """The row file at ``path``, or ``None`` if it is unreadable or of another format."""
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
        if record.get("format") != FORMAT:
            return None
        return RowRecord(
            _outcome(record["outcome"]), _ref(record, path.stem), record.get("input_hash")
        )
    except (OSError, ValueError, KeyError, TypeError):
        return None


def read_row_files(out_dir: Path) -> list[RowRecord]:
    """Every readable row file in ``out_dir`` (sorted by run)."""
    records = (read_row_file(p) for p in sorted((out_dir / ROW_DIR).glob("*.json")))
    return [r for r in records if r is not None]


def _outcome(fields: dict[str, Any]) -> RunOutcome:
    known = {f.name for f in dataclasses.fields(RunOutcome)}
    values = {k: v for k, v in fields.items() if k in known}
    values["stages"] = [tuple(s) for s in values.get("stages", [])]
    last = values.get("last_artifact")
    values["last_artifact"] = Path(last) if last else None
    return RunOutcome(**values)


def _ref(record: dict[str, Any], stem: str) -> RunRef:
    files = [Path(f) for f in record.get("input_files", [])]
    data = next((f for f in files if f.suffix.lower() in (".csv", ".parquet")), None)
    side = next((f for f in files if f.suffix.lower() in (".yaml", ".yml")), None)
    return RunRef(stem, data, side)
