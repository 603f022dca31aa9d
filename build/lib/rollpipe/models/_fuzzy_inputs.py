"""Input checks of :class:`~rollpipe.models.fuzzy.FuzzyModel`: arrays, names, finiteness."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray


def is_frame(X: Any) -> bool:
    """True for a pandas DataFrame (duck-typed: no pandas import needed)."""
    return hasattr(X, "columns") and hasattr(X, "iloc")


def as_2d(X: ArrayLike, names: Sequence[str] | None) -> tuple[NDArray[np.float64], list[str]]:
    """``X`` as a float (n, d) array with d distinct column names."""
    if names is None and is_frame(X):
        names = [str(c) for c in X.columns]
    arr = np.asarray(X, dtype=float)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[0] < 2:
        raise ValueError(f"X must be 2-D with at least 2 rows, got shape {arr.shape}")
    names = [f"x{j}" for j in range(arr.shape[1])] if names is None else [str(s) for s in names]
    if len(names) != arr.shape[1] or len(set(names)) != len(names):
        raise ValueError(f"feature_names must be {arr.shape[1]} distinct names, got {names}")
    return arr, names


def check_finite(X: NDArray[np.float64], names: Sequence[str], label: str) -> None:
    """Raise ``ValueError`` naming the columns of ``X`` that hold NaN or inf."""
    bad = ~np.all(np.isfinite(X), axis=0)
    if np.any(bad):
        cols = [names[j] for j in np.flatnonzero(bad)]
        raise ValueError(f"{label} has non-finite values in columns {cols}")


def fitted_columns(X: ArrayLike, names: Sequence[str], what: str) -> NDArray[np.float64]:
    """``X`` as a finite float (n, len(names)) array in the fitted column order.

    A DataFrame is indexed by the fitted feature ``names`` (other columns ignored); an
    array must have exactly ``len(names)`` columns; one row may come as a 1-D array.
    ``what`` names the calling method in the error messages.
    """
    if is_frame(X):
        missing = [c for c in names if c not in X.columns]
        if missing:
            raise ValueError(f"{what}: X lacks the fitted feature columns {missing}")
        X = X[list(names)]
    arr = np.asarray(X, dtype=float)
    if arr.ndim == 1:
        arr = arr.reshape(1, -1)
    if arr.ndim != 2 or arr.shape[1] != len(names):
        raise ValueError(
            f"{what}: X has shape {arr.shape}, expected (n, {len(names)}) with columns {names}"
        )
    check_finite(arr, names, "X")
    return arr
