"""``.npz`` persistence of :class:`~rollpipe.models.fuzzy.FuzzyModel` (no pickles).

The file holds the fitted arrays, the constructor parameters and the fit report as
JSON. :func:`save_model` reads only the model's public fitted attributes;
:func:`read_model` returns plain data that ``FuzzyModel.load`` turns back into a
model.
"""

from __future__ import annotations

import json
import os
from typing import TYPE_CHECKING, Any

import numpy as np

from rollpipe.io.atomic import atomic_path
from rollpipe.models._fuzzy_basis import Scalings
from rollpipe.plain import plain

if TYPE_CHECKING:
    from rollpipe.models.fuzzy import FuzzyModel

#: version of the model file layout (the artifacts have their own, io.artifacts)
MODEL_FORMAT_VERSION = 1
#: scalar fit-report attributes saved with the model
REPORT = ("r2_", "rms_", "cv_r2_", "cv_rms_", "condition_", "n_iter_")


def save_model(model: FuzzyModel, path: str | os.PathLike) -> None:
    """Write a fitted model to ``path`` (npz, no pickles) via temp file + ``os.replace``."""
    params = model.get_params()
    params["nodes"] = plain(params["nodes"])
    report = {k: getattr(model, k) for k in REPORT}
    report["search_log_"] = model.search_log_
    report["lms_history_"] = model.lms_history_
    node_list = [model.nodes_[name] for name in model.active_features_]
    arrays = {
        "format_version": np.array(MODEL_FORMAT_VERSION),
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


def read_model(path: str | os.PathLike) -> tuple[dict[str, Any], dict[str, Any]]:
    """Constructor parameters and fitted state of a model written by :func:`save_model`.

    Returns
    -------
    params : dict
        Keyword arguments of ``FuzzyModel``.
    state : dict
        ``feature_names`` (list of str), ``scalings``
        (:class:`~rollpipe.models._fuzzy_basis.Scalings`), ``nodes`` (node positions
        per active input [input units]), ``coef`` (rule consequents) and ``report``
        (the saved fit report, JSON values).
    """
    with np.load(path, allow_pickle=False) as data:
        version = int(data["format_version"])
        if version != MODEL_FORMAT_VERSION:
            raise ValueError(
                f"{path}: fuzzy model format {version}, expected {MODEL_FORMAT_VERSION}"
            )
        params = json.loads(str(data["params"]))
        active = data["active"].astype(np.intp)
        cuts = np.cumsum(data["node_counts"])[:-1]
        y_mean, y_scale = (float(v) for v in data["y"])
        x_arrays = [data[k] for k in ("x_mean", "x_scale", "x_min", "x_max")]
        state = {
            "feature_names": [str(s) for s in data["feature_names"]],
            "scalings": Scalings(active, *x_arrays, y_mean, y_scale),
            "nodes": list(np.split(data["nodes_flat"], cuts)) if active.size else [],
            "coef": data["coef"],
            "report": json.loads(str(data["report"])),
        }
    return params, state
