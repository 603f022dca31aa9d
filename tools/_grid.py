"""Running a validation grid over a process pool, journalled and resumable.

Shared by the recovery grids (tools/validate_ml.py, tools/validate_fuzzy_ml.py).
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing as mp
import sys
from collections.abc import Callable, Hashable, Sequence
from pathlib import Path
from typing import Any

# spawned workers get one BLAS / OpenMP thread each (2 processes x 2 threads thrashed 2
# cores: 12 filter fits took 41.7 s in two workers, 18 s with it)
from rollpipe.pipeline.pool import single_threaded_children


def source_hash(root: Path, sources: Sequence[str]) -> str:
    """A hash of the files that make a row: journal rows are reused only under the same code."""
    h = hashlib.sha256()
    for rel in sources:
        h.update((root / rel).read_bytes())
    return h.hexdigest()[:16]


def run_grid(
    fn: Callable[[Any], dict],
    tasks: list,
    key: Callable[[Any], Hashable],
    stamp: str,
    jobs: int,
    journal: Path | None = None,
    progress: bool = True,
) -> list[dict]:
    """``fn`` over every task in a pool of ``jobs`` (spawned) processes.

    With a ``journal`` (JSON lines) every row is appended as it comes, so a grid under way
    can be looked at, or resumed by a later call (in a later session, from a committed
    journal): rows already there under the same ``stamp`` are not run again; rows made
    under other code, or of tasks not asked for, are dropped. A row's key is
    ``key(task)``, stored as its ``task_key``.
    """
    out: list[dict] = []
    if journal is not None and journal.exists():
        wanted = {json.dumps(key(t), default=str) for t in tasks}
        rows = [json.loads(line) for line in journal.read_text().splitlines() if line.strip()]
        out = [r for r in rows if r.get("task_key") in wanted and r.get("source") == stamp]
        if len(out) < len(rows):
            print(
                f"journal: {len(rows) - len(out)} of {len(rows)} rows from other sources "
                "or tasks dropped",
                file=sys.stderr,
            )
        journal.write_text("".join(json.dumps(r, default=float) + "\n" for r in out))
        done = {r["task_key"] for r in out}
        tasks = [t for t in tasks if json.dumps(key(t), default=str) not in done]
    if tasks:
        with single_threaded_children(), mp.get_context("spawn").Pool(jobs) as pool:
            calls = [(fn, t) for t in tasks]
            for i, (task, row) in enumerate(pool.imap_unordered(_call, calls), 1):
                row["source"] = stamp
                row["task_key"] = json.dumps(key(task), default=str)
                out.append(row)
                if journal is not None:
                    with journal.open("a") as fh:
                        fh.write(json.dumps(row, default=float) + "\n")
                if progress:
                    print(f"\r{i}/{len(tasks)} runs", end="", file=sys.stderr, flush=True)
        if progress:
            print(file=sys.stderr)
    return out


def replace_section(out: Path, begin: str, end: str, text: str) -> None:
    """Put ``text`` (which starts with ``begin`` and ends with ``end``) in place of the
    section between those markers in ``out``, or append it; written atomically."""
    old = out.read_text() if out.exists() else ""
    if begin in old and end in old:
        new = old[: old.index(begin)] + text + old[old.index(end) + len(end) + 1 :]
    else:
        new = old.rstrip("\n") + ("\n\n" if old else "") + text
    tmp = out.with_suffix(".tmp")
    tmp.write_text(new)
    tmp.replace(out)


def not_fitted(rows: list[dict], reason: Callable[[str], str]) -> str:
    """The rows whose ``status`` is not ``ok``, counted by ``reason(status)``: ``"n x
    reason; ..."`` (sorted by reason), or ``"none"``."""
    counts: dict[str, int] = {}
    for x in rows:
        if x["status"] != "ok":
            key = reason(str(x["status"]))
            counts[key] = counts.get(key, 0) + 1
    return "; ".join(f"{n} x {k}" for k, n in sorted(counts.items())) or "none"


def _call(call: tuple[Callable[[Any], dict], Any]) -> tuple[Any, dict]:
    fn, task = call
    return task, fn(task)
