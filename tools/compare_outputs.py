"""Refactoring guard: run the demo and the hidden-effect runs, compare with a saved copy.

    python tools/compare_outputs.py save  BASE   # run both jobs, keep the outputs in BASE
    python tools/compare_outputs.py check BASE   # run both jobs again, compare with BASE
    python tools/compare_outputs.py diff A B     # compare two saved folders, run nothing

Every Parquet file of both output folders (stage artifacts, group tables, verdict
tables) is compared column by column: the same files, the same columns, and every
value equal within 1e-12 x max(1, |value|), NaN equal to NaN; strings, booleans and
other values equal exactly. The artifacts' ``rollpipe`` metadata (run metadata, stage
configs, scalars) are compared the same way, key by key. Exit status 1 if anything
differs (each difference listed), 0 otherwise. Figures and report text are not compared.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

ROOT = Path(__file__).resolve().parents[1]
REL = 1e-12


def _rollpipe() -> list[str]:
    exe = Path(sys.executable).with_name("rollpipe")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "rollpipe"]


def produce(dest: Path) -> None:
    """Both jobs into ``dest/demo`` and ``dest/hidden`` (fresh, --force)."""
    dest.mkdir(parents=True, exist_ok=True)
    cmd = _rollpipe()
    quiet = {"cwd": ROOT, "check": True, "stdout": subprocess.DEVNULL}
    subprocess.run(
        [
            *cmd,
            "run",
            "configs/example.yaml",
            "--out",
            str(dest / "demo"),
            "--force",
            "--jobs",
            "2",
        ],
        **quiet,
    )
    with tempfile.TemporaryDirectory() as tmp:
        runs = Path(tmp) / "hidden_runs"
        subprocess.run(
            [*cmd, "simulate", "configs/synth/hidden_effects.yaml", "--out", str(runs)], **quiet
        )
        subprocess.run(
            [
                *cmd,
                "run",
                "configs/example.yaml",
                "--runs",
                f"{runs}/*",
                "--out",
                str(dest / "hidden"),
                "--force",
                "--jobs",
                "2",
            ],
            **quiet,
        )


def _close(a: float, b: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= REL * max(1.0, abs(a), abs(b))


def _cmp_value(a, b, where: str, out: list[str]) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                out.append(f"{where}.{k}: only in {'saved' if k in a else 'new'}")
                continue
            if k == "input_files":  # where the runs were read from: compare names only
                _cmp_value(_names(a[k]), _names(b[k]), f"{where}.{k}", out)
                continue
            _cmp_value(a[k], b[k], f"{where}.{k}", out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{where}: length {len(a)} -> {len(b)}")
            return
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _cmp_value(x, y, f"{where}[{i}]", out)
    elif (
        isinstance(a, int | float)
        and isinstance(b, int | float)
        and not isinstance(a, bool)
        and not isinstance(b, bool)
    ):
        if not _close(float(a), float(b)):
            out.append(f"{where}: {a!r} -> {b!r}")
    elif a != b:
        out.append(f"{where}: {a!r} -> {b!r}")


def _cmp_column(name: str, a: pd.Series, b: pd.Series, where: str, out: list[str]) -> None:
    if len(a) != len(b):
        out.append(f"{where}:{name}: {len(a)} rows -> {len(b)}")
        return
    if (
        pd.api.types.is_numeric_dtype(a)
        and pd.api.types.is_numeric_dtype(b)
        and not (pd.api.types.is_bool_dtype(a) or pd.api.types.is_bool_dtype(b))
    ):
        x = a.to_numpy(dtype=float)
        y = b.to_numpy(dtype=float)
        nan = np.isnan(x) | np.isnan(y)
        bad = (np.isnan(x) != np.isnan(y)) | (
            ~nan & (np.abs(x - y) > REL * np.maximum(1.0, np.maximum(np.abs(x), np.abs(y))))
        )
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            out.append(
                f"{where}:{name}: {int(bad.sum())} values differ (first row {i}: {x[i]!r} -> {y[i]!r})"
            )
        return
    xa, xb = a.to_numpy(dtype=object), b.to_numpy(dtype=object)
    for i, (u, v) in enumerate(zip(xa, xb, strict=True)):
        diffs: list[str] = []
        _cmp_value(_plain(u), _plain(v), f"{where}:{name}: row {i}", diffs)
        if diffs:
            out.append(diffs[0])
            return


def _names(paths):
    return [Path(p).name for p in paths] if isinstance(paths, list) else paths


def _plain(v):
    """Cell values as JSON-like values (arrays as lists, missing as NaN)."""
    if isinstance(v, np.ndarray):
        return [_plain(x) for x in v.tolist()]
    if isinstance(v, list | tuple):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, np.generic):
        v = v.item()
    if v is None or v is pd.NaT:
        return float("nan")
    return v


def compare(saved: Path, new: Path) -> list[str]:
    out: list[str] = []
    a_files = {p.relative_to(saved) for p in saved.rglob("*.parquet")}
    b_files = {p.relative_to(new) for p in new.rglob("*.parquet")}
    for rel in sorted(a_files ^ b_files):
        out.append(f"{rel}: only in {'saved' if rel in a_files else 'new'}")
    for rel in sorted(a_files & b_files):
        ta, tb = pq.read_table(saved / rel), pq.read_table(new / rel)
        fa, fb = ta.to_pandas(), tb.to_pandas()
        for col in sorted(set(fa.columns) ^ set(fb.columns)):
            out.append(f"{rel}:{col}: column only in {'saved' if col in fa else 'new'}")
        for col in fa.columns:
            if col in fb.columns:
                _cmp_column(col, fa[col], fb[col], str(rel), out)
        ma = json.loads((ta.schema.metadata or {}).get(b"rollpipe", b"{}"))
        mb = json.loads((tb.schema.metadata or {}).get(b"rollpipe", b"{}"))
        _cmp_value(ma, mb, f"{rel}:meta", out)
    return out


def main(argv: list[str]) -> int:
    if argv[:1] == ["diff"] and len(argv) == 3:
        return _report(Path(argv[1]), Path(argv[2]))
    if len(argv) != 2 or argv[0] not in {"save", "check"}:
        print(__doc__)
        return 2
    mode, base = argv[0], Path(argv[1]).resolve()
    if mode == "save":
        if base.exists():
            shutil.rmtree(base)
        produce(base)
        n = len(list(base.rglob("*.parquet")))
        print(f"saved {n} parquet files in {base}")
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        new = Path(tmp) / "new"
        produce(new)
        return _report(base, new)


def _report(base: Path, new: Path) -> int:
    diffs = compare(base, new)
    files = list(base.rglob("*.parquet"))
    cols = sum(len(pq.read_schema(p).names) for p in files)
    if diffs:
        for d in diffs[:200]:
            print(d)
        print(f"DIFFERENT: {len(diffs)} differences over {len(files)} files")
        return 1
    print(
        f"identical: {len(files)} parquet files, {cols} columns and their metadata"
        " (rel 1e-12, NaN = NaN)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
