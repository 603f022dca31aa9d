"""Fitting the fuzzy model the way the free-to-roll stages do: fixed nodes, kept points, IV.

The filter, fuzzy_fit, derivatives and discrepancy stages share these: a model
refitted with the node positions of another (:func:`fit_fixed`,
:func:`fixed_structure`), the filter's held-out score (:func:`heldout_r2_all`), the
same fit rebuilt from a frame and the fuzzy_fit scalars (:func:`rebuild_model`) and
the instrumental-variable refit (:func:`iv_refit`).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from rollpipe.errors import ConfigError, RunDataError
from rollpipe.models.blocks import block_labels
from rollpipe.models.fuzzy import FuzzyModel
from rollpipe.models.fuzzy_correction import plus_affine, plus_local
from rollpipe.models.local_correction import LocalCorrection
from rollpipe.physics.stats import r2_score


def fixed_structure(model: FuzzyModel) -> dict[str, list[float]]:
    """The fitted node positions of every active input, as plain lists [input units]."""
    return {name: [float(v) for v in t] for name, t in model.nodes_.items()}


def fit_fixed(
    x: np.ndarray, y: np.ndarray, names: list[str], nodes: dict, cv_blocks: int = 0
) -> FuzzyModel:
    """Fuzzy model with the given node positions (no search).

    Parameters
    ----------
    x : ndarray, shape (n, len(names))
        Inputs [input units].
    y : ndarray, shape (n,)
        Target [output units].
    names : list of str
        Input names.
    nodes : dict
        Input name -> node positions or count (:func:`fixed_structure`); names not
        in ``names`` are ignored.
    cv_blocks : int
        Held-out time blocks for the model's ``cv_*`` scores (0: none).
    """
    usable = {k: v for k, v in nodes.items() if k in names}
    return FuzzyModel(nodes=usable, cv_blocks=cv_blocks).fit(x, y, names)


def heldout_r2_all(
    x: np.ndarray, y: np.ndarray, names: list[str], nodes: dict, kept: np.ndarray, n_blocks: int
) -> float:
    """R^2 over all points, each block predicted by a model fitted on the others' kept points.

    ``n_blocks`` contiguous time blocks; NaN when a block's training set has fewer
    than 10 kept points.
    """
    labels = block_labels(y.size, n_blocks)
    pred = np.empty_like(y)
    for b in range(n_blocks):
        test = labels == b
        train = ~test & kept
        if train.sum() < 10:
            return float("nan")
        pred[test] = fit_fixed(x[train], y[train], names, nodes).predict(x[test])
    return r2_score(y, pred)


def kept_mask(frame: pd.DataFrame, use_filter: bool = True) -> np.ndarray:
    """The filter's ``kept`` column, or all points."""
    if use_filter and "kept" in frame.columns:
        return frame["kept"].to_numpy(dtype=bool)
    return np.ones(len(frame), dtype=bool)


def rebuild_model(
    frame: pd.DataFrame,
    inputs: list[str],
    target: str,
    nodes: Mapping[str, Any],
    used_filter: bool = True,
    estimator: str = "lstsq",
    iv_delay_s: float | None = None,
    correction: tuple[float, float, float] | None = None,
) -> FuzzyModel:
    """Refit the fuzzy_fit model from its frame (fixed node positions).

    Used when the in-memory model is not at hand (e.g. an up-to-date artifact):
    the same ``inputs``, ``target``, kept points and ``nodes`` give the same
    least-squares fit, ``estimator="iv"`` repeats the instrumental-variable refit
    with instruments ``iv_delay_s`` [s] earlier, and ``estimator="ml"`` adds the
    filter-error ``correction`` (dK, dD, c0; :mod:`rollpipe.models.fuzzy_correction`).
    """
    names = list(inputs)
    kept = kept_mask(frame, used_filter)
    x = frame[names].to_numpy(dtype=float)[kept]
    y_all = frame[target].to_numpy(dtype=float)
    model = fit_fixed(x, y_all[kept], names, dict(nodes))
    if estimator == "iv":
        model = iv_refit(model, frame, names, y_all, kept, float(iv_delay_s))
    if estimator == "ml" and isinstance(correction, LocalCorrection):
        model = plus_local(model, correction)
    elif estimator == "ml" and correction is not None:
        dK, dD, c0 = correction
        model = plus_affine(model, {"phi_rad": -dK, "p_hat": dD}, c0)
    return model


def iv_rows(frame: pd.DataFrame, kept: np.ndarray, delay_s: float) -> tuple[np.ndarray, int]:
    """Rows usable with instruments ``delay_s`` [s] earlier, and the delay in samples."""
    t = frame["time_s"].to_numpy(dtype=float)
    d = max(1, int(round(delay_s / float(np.median(np.diff(t))))))
    rows = kept.copy()
    rows[:d] = False
    return rows, d


def iv_refit(
    model: FuzzyModel,
    frame: pd.DataFrame,
    names: list[str],
    y: np.ndarray,
    kept: np.ndarray,
    delay_s: float,
) -> FuzzyModel:
    """A copy of ``model`` with its consequents re-estimated by instrumental variables.

    Instruments: the model inputs ``delay_s`` [s] earlier, beyond the correlation
    time of the turbulence that is both in ``cl_balance`` and in the motion it drove
    (:meth:`FuzzyModel.refit_iv`). ``y`` and ``kept`` cover every row of ``frame``.
    """
    x = frame[names].to_numpy(dtype=float)
    rows, d = iv_rows(frame, kept, delay_s)
    z = np.roll(x, d, axis=0)
    return copy.deepcopy(model).refit_iv(x[rows], y[rows], z[rows])


# input checks shared by the filter and fuzzy_fit stages (errors name the config path)
def model_inputs(frame: pd.DataFrame, inputs: tuple[str, ...], where: str) -> list[str]:
    """Configured inputs present in ``frame``; missing ones are an error naming them."""
    missing = [c for c in inputs if c not in frame.columns]
    if missing:
        raise RunDataError(
            f"{where}: expected input columns {missing} in the frame, found none "
            f"(available: {', '.join(map(str, frame.columns))})"
        )
    if not inputs:
        raise ConfigError(f"{where}: expected at least one input, got none")
    return list(inputs)


def target_values(frame: pd.DataFrame, target: str, where: str) -> np.ndarray:
    """The target column as floats (``cl_corr`` needs the friction stage)."""
    if target not in frame.columns:
        hint = " (run the friction stage first)" if target == "cl_corr" else ""
        raise RunDataError(f"{where}: expected target column '{target}'{hint}, found none")
    return frame[target].to_numpy(dtype=float)


def check_nodes(nodes: Any, inputs: list[str], where: str) -> dict | None:
    """Validate a ``nodes`` mapping from the config (counts or positions per input)."""
    if nodes is None:
        return None
    if not isinstance(nodes, Mapping):
        raise ConfigError(f"{where}: expected a mapping input -> node count, got {nodes!r}")
    for key, value in nodes.items():
        if key not in inputs:
            raise ConfigError(f"{where}.{key}: not one of the inputs {inputs}")
        ok = (isinstance(value, int) and not isinstance(value, bool) and value >= 1) or (
            isinstance(value, list | tuple) and len(value) >= 1
        )
        if not ok:
            raise ConfigError(
                f"{where}.{key}: expected a node count >= 1 or positions, got {value!r}"
            )
    return dict(nodes)
