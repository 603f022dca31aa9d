"""Input checks and ``.npz`` persistence of :class:`~rollpipe.models.fuzzy.FuzzyModel`."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rollpipe.io.atomic import atomic_path
from rollpipe.plain import plain

if TYPE_CHECKING:
    from rollpipe.models.fuzzy import FuzzyModel

FORMAT_VERSION = 1
_REPORT = ("r2_", "rms_", "cv_r2_", "cv_rms_", "condition_", "n_iter_")


def r2(
    y: NDArray[np.float64], pred: NDArray[np.float64], weight: NDArray[np.float64] | None = None
) -> float:
    """(Weighted) coefficient of determination ``1 - SS_res / SS_tot`` (NaN for constant y)."""
    w = np.ones_like(y) if weight is None else weight
    mean = float(np.sum(w * y) / np.sum(w))
    ss_tot = float(np.sum(w * (y - mean) ** 2))
    return 1.0 - float(np.sum(w * (y - pred) ** 2)) / ss_tot if ss_tot > 0 else float("nan")


def rms(resid: NDArray[np.float64], weight: NDArray[np.float64] | None = None) -> float:
    """(Weighted) root mean square."""
    if weight is None:
        return float(np.sqrt(np.mean(resid**2)))
    return float(np.sqrt(np.sum(weight * resid**2) / np.sum(weight)))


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


def save_model(model: FuzzyModel, path: str | os.PathLike) -> None:
    """Write a fitted model to ``path`` (npz, no pickles) via temp file + ``os.replace``."""
    params = model.get_params()
    params["nodes"] = plain(params["nodes"])
    report = {k: getattr(model, k) for k in _REPORT}
    report["search_log_"] = model.search_log_
    report["lms_history_"] = model.lms_history_
    node_list = model._node_list
    arrays = {
        "format_version": np.array(FORMAT_VERSION),
        "coef": model.coef_,
        "x_mean": model.x_mean_,
        "x_scale": model.x_scale_,
        "x_min": model.x_min_,
        "x_max": model.x_max_,
        "y": np.array([model.y_mean_, model.y_scale_]),
        "active": model.active_.astype(np.int64),
        "feature_names": np.array(model.feature_names_, dtype=str),
        "node_counts": np.array([t.size for t in node_list], dtype=np.int64),
        "nodes_flat": np.concatenate(node_list) if node_list else np.zeros(0),
        "params": np.array(json.dumps(params)),
        "report": np.array(json.dumps(plain(report))),
    }
    # write through a file object: np.savez would append ".npz" to a bare name
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **arrays)


def load_model(cls: type[FuzzyModel], path: str | os.PathLike) -> FuzzyModel:
    """Rebuild a model written by :func:`save_model`."""
    with np.load(path, allow_pickle=False) as data:
        version = int(data["format_version"])
        if version != FORMAT_VERSION:
            raise ValueError(f"{path}: fuzzy model format {version}, expected {FORMAT_VERSION}")
        model = cls(**json.loads(str(data["params"])))
        report = json.loads(str(data["report"]))
        names = [str(s) for s in data["feature_names"]]
        active = data["active"].astype(np.intp)
        model.feature_names_ = names
        model.n_features_in_ = len(names)
        model.active_ = active
        model.active_features_ = [names[j] for j in active]
        model.dropped_features_ = [n for j, n in enumerate(names) if j not in set(active)]
        model.x_mean_, model.x_scale_ = data["x_mean"], data["x_scale"]
        model.x_min_, model.x_max_ = data["x_min"], data["x_max"]
        model.y_mean_, model.y_scale_ = (float(v) for v in data["y"])
        cuts = np.cumsum(data["node_counts"])[:-1]
        model._set_structure(list(np.split(data["nodes_flat"], cuts)) if active.size else [])
        model.coef_ = data["coef"]
    for key in _REPORT:
        setattr(model, key, report[key])
    model.search_log_ = report["search_log_"]
    model.lms_history_ = [tuple(h) for h in report["lms_history_"]]
    return model
