"""MATLAB ``.mat`` runs as a table of columns (docs/RUN_FORMAT.md, "MATLAB files").

Three layouts are read, column names then go through the config's ``columns:`` map
like a CSV's:

- a 2-D numeric matrix and a label array (cell array of strings or char matrix) with
  one label per matrix column (SIDPAC's ``dat`` / ``lab``): columns named by the labels;
  a matrix without labels gives ``<name>_1 ... <name>_n`` (MATLAB's 1-based columns);
- a scalar struct whose fields are vectors of one length: columns named by the fields;
- top-level vectors of one length: columns named by the variables.

Versions 4-7 are read by :func:`scipy.io.loadmat`; version 7.3 files are HDF5 and need
the optional package ``h5py`` (not a dependency of rollpipe).
"""

from __future__ import annotations

import io
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from rollpipe.errors import RunDataError

H5PY_MISSING = (
    "expected a MATLAB file scipy can read (v4-v7), found a v7.3 (HDF5) file, which needs "
    "the optional package h5py (pip install h5py; rollpipe does not install it), or save "
    "it in MATLAB with save(..., '-v7')"
)


def _strings(value: Any) -> list[str] | None:
    """A label array's strings (cell array of strings or char matrix), else ``None``."""
    arr = np.asarray(value)
    if arr.dtype.kind == "U":
        return [str(s).strip() for s in arr.ravel()]
    if arr.dtype.kind != "O" or arr.size == 0:
        return None
    out = []
    for item in arr.ravel():
        inner = np.asarray(item)
        if inner.dtype.kind != "U":
            return None
        out.append("".join(str(s) for s in inner.ravel()).strip())
    return out


def _numeric(value: Any) -> np.ndarray | None:
    arr = np.asarray(value)
    if arr.dtype.kind in "fiub" and arr.size > 0:
        return arr.astype(float)
    return None


def _columns_from(variables: dict[str, Any], path: Path) -> dict[str, np.ndarray]:
    matrices: dict[str, np.ndarray] = {}
    vectors: dict[str, np.ndarray] = {}
    labels: dict[str, list[str]] = {}
    for name, value in variables.items():
        num = _numeric(value)
        if num is not None:
            if num.ndim == 2 and min(num.shape) > 1:
                matrices[name] = num
            elif num.size > 1 and max(num.shape) == num.size:
                vectors[name] = num.ravel()
            continue
        text = _strings(value)
        if text is not None:
            labels[name] = text
            continue
        arr = np.asarray(value)
        if arr.dtype.names and arr.size == 1:  # a scalar struct: its fields
            fields = {f: arr[f].ravel()[0] for f in arr.dtype.names}
            inner = _columns_from(fields, path)
            vectors.update({k: v for k, v in inner.items()})
    columns: dict[str, np.ndarray] = {}
    for name, mat in matrices.items():
        fitting = [k for k, lab in labels.items() if len(lab) == mat.shape[1]]
        if len(fitting) > 1:
            raise RunDataError(
                f"{path}: matrix '{name}': expected one label array of {mat.shape[1]} names, "
                f"found {len(fitting)} ({', '.join(fitting)})"
            )
        names = labels[fitting[0]] if fitting else [f"{name}_{j + 1}" for j in range(mat.shape[1])]
        for j, col in enumerate(names):
            columns[col or f"{name}_{j + 1}"] = mat[:, j]
    columns.update({k: v for k, v in vectors.items() if k not in columns})
    return columns


def mat_table(variables: dict[str, Any], path: Path) -> pd.DataFrame:
    """The run table of a loaded ``.mat`` mapping (``variable -> array``)."""
    variables = {k: v for k, v in variables.items() if not k.startswith("__")}
    columns = _columns_from(variables, path)
    if not columns:
        found = ", ".join(f"{k} {np.shape(v)}" for k, v in variables.items()) or "no variables"
        raise RunDataError(
            f"{path}: data file: expected numeric column vectors, a matrix with a label "
            f"array or a struct of vectors, found {found}"
        )
    lengths = Counter(len(v) for v in columns.values())
    n = max(lengths, key=lambda k: (lengths[k], k))
    kept = {k: v for k, v in columns.items() if len(v) == n}
    return pd.DataFrame(kept)


def _h5_value(f: Any, ds: Any) -> Any:
    """A v7.3 dataset as loadmat would give it (numeric array, strings), else ``None``."""
    kind = ds.attrs.get("MATLAB_class", b"")
    kind = kind.decode() if isinstance(kind, bytes) else str(kind)
    data = ds[()]
    if kind == "char":
        return np.array(["".join(map(chr, row)) for row in np.atleast_2d(data).T])
    if kind == "cell":
        refs = np.asarray(data).T.ravel()
        return np.array(["".join(map(chr, np.ravel(f[r][()]))) for r in refs])
    if np.asarray(data).dtype.kind in "fiub":
        return np.asarray(data).T  # MATLAB stores column-major
    return None


def _read_h5(path: Path) -> dict[str, Any]:
    """The top-level variables of a v7.3 file: numeric arrays, char arrays, cell arrays
    of strings, and the numeric fields of structs (as variables of their own)."""
    try:
        import h5py  # noqa: PLC0415 - optional
    except ImportError:
        raise RunDataError(f"{path}: data file: {H5PY_MISSING}") from None
    out: dict[str, Any] = {}
    try:
        with h5py.File(path, "r") as f:
            for name, node in f.items():
                if name.startswith("#"):
                    continue
                if isinstance(node, h5py.Group):  # a struct: its fields
                    for field_name, ds in node.items():
                        if isinstance(ds, h5py.Dataset):
                            value = _h5_value(f, ds)
                            if value is not None:
                                out[field_name] = value
                    continue
                value = _h5_value(f, node)
                if value is not None:
                    out[name] = value
    except (OSError, KeyError, ValueError) as exc:
        msg = " ".join(str(exc).split()) or type(exc).__name__
        raise RunDataError(
            f"{path}: data file: expected a MATLAB v7.3 (HDF5) file, found unreadable data ({msg})"
        ) from None
    return out


def read_mat(path: Path, raw: bytes) -> pd.DataFrame:
    """Read a ``.mat`` file's bytes into a run table. Raises :class:`RunDataError`."""
    from scipy.io import loadmat

    try:
        variables = loadmat(io.BytesIO(raw))
    except NotImplementedError:  # scipy's answer to a v7.3 (HDF5) file
        return mat_table(_read_h5(path), path)
    except Exception as exc:  # damaged files fail in many ways inside scipy
        msg = " ".join(str(exc).split()) or type(exc).__name__
        raise RunDataError(
            f"{path}: data file: expected a MATLAB .mat file, found unreadable data ({msg})"
        ) from None
    return mat_table(variables, path)
