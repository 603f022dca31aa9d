"""One converter from rollpipe's values to plain Python (JSON / YAML / artifact metadata).

A leaf module. Every writer of JSON or YAML (artifact metadata, run sidecars, saved
models, truth files, resolved configs) goes through :func:`plain`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import PurePath
from typing import Any

import numpy as np


def plain(value: Any, *, nan_as_none: bool = False) -> Any:
    """Nested dataclasses, mappings, sequences and NumPy values as plain Python.

    Parameters
    ----------
    value : Any
        Dataclass instances become dicts of their fields, mappings dicts with string
        keys, tuples and lists lists, NumPy arrays nested lists, NumPy scalars Python
        scalars, paths strings; anything else is returned as it is.
    nan_as_none : bool
        Replace non-finite floats (NaN, +-inf) by ``None``, as strict JSON needs.
    """
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {
            f.name: plain(getattr(value, f.name), nan_as_none=nan_as_none)
            for f in dataclasses.fields(value)
        }
    if isinstance(value, Mapping):
        return {str(k): plain(v, nan_as_none=nan_as_none) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain(v, nan_as_none=nan_as_none) for v in value]
    if isinstance(value, np.ndarray):
        if not nan_as_none:
            return value.tolist()
        return [plain(v, nan_as_none=True) for v in value.tolist()]
    if isinstance(value, np.generic):
        value = value.item()
    if nan_as_none and isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, PurePath):
        return str(value)
    return value
