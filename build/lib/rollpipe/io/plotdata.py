"""What a group stage's figures need, kept beside the group artifact (npz, no pickles).

Group stages hand :mod:`rollpipe.plots` a ``plot_data`` mapping of plain values: nested
mappings and lists of numbers, strings and NumPy arrays. It is saved whenever the
stage runs, so figures can be drawn later from the saved outputs without running the
stage again (plots turned on after a run without them).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from rollpipe.io.atomic import atomic_path
from rollpipe.plain import plain

_ARRAY = "__array__"
_FRAME = "__frame__"
_TREE = "__tree__"


def save_plot_data(path: Path, data: dict[str, Any]) -> None:
    """Write ``data`` to ``path`` (npz: arrays as arrays, the rest as JSON), atomically."""
    arrays: dict[str, np.ndarray] = {}

    def walk(value: Any) -> Any:
        if isinstance(value, pd.DataFrame):
            cols = {
                str(c): value[c].to_numpy(dtype=str if value[c].dtype == object else None)
                for c in value.columns
            }
            return {_FRAME: walk(cols), "columns": [str(c) for c in value.columns]}
        if isinstance(value, np.ndarray) and value.ndim > 0:
            name = f"a{len(arrays)}"
            arrays[name] = value
            return {_ARRAY: name}
        if isinstance(value, dict):
            return {str(k): walk(v) for k, v in value.items()}
        if isinstance(value, list | tuple):
            return [walk(v) for v in value]
        return plain(value)

    tree = walk(data)
    arrays[_TREE] = np.array(json.dumps(tree))
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **arrays)


def load_plot_data(path: Path) -> dict[str, Any]:
    """Read what :func:`save_plot_data` wrote."""
    with np.load(path, allow_pickle=False) as npz:
        arrays = {k: npz[k] for k in npz.files}
    tree = json.loads(str(arrays.pop(_TREE)))

    def walk(value: Any) -> Any:
        if isinstance(value, dict):
            if set(value) == {_ARRAY}:
                return arrays[value[_ARRAY]]
            if _FRAME in value:
                cols = walk(value[_FRAME])
                return pd.DataFrame({c: cols[c] for c in value["columns"]})
            return {k: walk(v) for k, v in value.items()}
        if isinstance(value, list):
            return [walk(v) for v in value]
        return value

    return walk(tree)
