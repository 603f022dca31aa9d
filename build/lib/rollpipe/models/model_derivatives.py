"""Derivatives of a fitted roll model by central differences, and their identifiability.

The conventions (names, signs, the rig's path directions, the paper's combinations)
are in :mod:`rollpipe.physics.derivatives`; this module evaluates a fitted model
along them. A model here is anything with ``predict(X)``, ``local_cell_widths(X)``
and, for :func:`identifiability_columns`, the fitted attributes of
:class:`~rollpipe.models.fuzzy.FuzzyModel` (``feature_names_``, ``active_``,
``x_mean_``, ``x_scale_``).

Steps are a fraction ``rel_step`` of the model's local cell width of each input
(its fitted range for a linear-only input): the paper's central-difference scheme.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from rollpipe.physics.derivatives import ANGLE_INPUTS, path_directions
from rollpipe.physics.identifiability import twin_identifiability


def directional_derivative(
    model: Any,
    X: NDArray[np.float64],
    direction: NDArray[np.float64],
    widths: NDArray[np.float64],
    rel_step: float = 0.05,
) -> NDArray[np.float64]:
    """``(f(x + h c) - f(x - h c)) / 2h`` per row, ``h`` tied to the cell widths.

    Parameters
    ----------
    model : fitted model with ``predict``
    X : ndarray, shape (n, d)
        Points [input units].
    direction : ndarray, shape (n, d)
        Direction ``c`` per row [input units per unit of the derivative's variable].
    widths : ndarray, shape (n, d)
        Local cell widths (the model's ``local_cell_widths``); NaN columns are ignored.
    rel_step : float
        No input moves by more than ``rel_step`` times its cell width.

    Returns
    -------
    ndarray, shape (n,)
        Derivative of the model output along ``c`` [output units per unit].
    """
    used = np.isfinite(widths) & (direction != 0)
    ratio = np.where(used, widths / np.where(used, np.abs(direction), 1.0), np.inf)
    h = rel_step * np.min(ratio, axis=1)
    h = np.where(np.isfinite(h), h, 1.0)
    step = direction * h[:, None]
    return (model.predict(X + step) - model.predict(X - step)) / (2.0 * h)


def cross_partial(
    model: Any,
    X: NDArray[np.float64],
    names: Sequence[str],
    first: str,
    second: str,
    widths: NDArray[np.float64],
    rel_step: float = 0.05,
) -> NDArray[np.float64]:
    """``d2f / dx_first dx_second`` by the four-point central scheme (0 if either is absent).

    Steps ``rel_step`` times each input's local cell width ``widths`` [input units];
    the result is in output units per (unit of ``first`` x unit of ``second``).
    """
    n = X.shape[0]
    if first not in names or second not in names:
        return np.zeros(n)
    i, j = list(names).index(first), list(names).index(second)
    if not (np.isfinite(widths[:, i]).all() and np.isfinite(widths[:, j]).all()):
        return np.zeros(n)
    hi, hj = rel_step * widths[:, i], rel_step * widths[:, j]

    def at(si: float, sj: float) -> NDArray[np.float64]:
        Z = X.copy()
        Z[:, i] += si * hi
        Z[:, j] += sj * hj
        return model.predict(Z)

    return (at(1, 1) - at(1, -1) - at(-1, 1) + at(-1, -1)) / (4.0 * hi * hj)


def totals_along_path(
    model: Any,
    X: NDArray[np.float64],
    names: Sequence[str],
    phi_rad: NDArray[np.float64],
    theta_rad: NDArray[np.float64],
    rel_step: float = 0.05,
) -> dict[str, NDArray[np.float64]]:
    """The two totals along the rig's path at each row of ``X``.

    Parameters
    ----------
    model : fitted model
    X : ndarray, shape (n, len(names))
        Points [input units].
    names : sequence of str
        The model's inputs.
    phi_rad, theta_rad : ndarray, shape (n,)
        Roll angle and sting pitch at each row [rad] (for the path directions).
    rel_step : float
        Step as a fraction of the local cell widths.

    Returns
    -------
    dict
        ``dcl_dphi_total`` [1/rad] and ``damping_total`` [-]
        (:func:`~rollpipe.physics.derivatives.path_directions`).
    """
    stiff_dir, damp_dir = path_directions(names, phi_rad, theta_rad)
    widths = model.local_cell_widths(X)
    return {
        "dcl_dphi_total": directional_derivative(model, X, stiff_dir, widths, rel_step),
        "damping_total": directional_derivative(model, X, damp_dir, widths, rel_step),
    }


def identifiability_columns(
    model: Any,
    X: NDArray[np.float64],
    X_fit: NDArray[np.float64],
    directions: dict[str, NDArray[np.float64]],
    *,
    queries: int,
    bandwidth: float,
    max_width: float,
    max_data: int,
) -> dict[str, NDArray[np.float64]]:
    """Identifiability of each direction at every row of ``X`` (DOMAIN.md).

    :func:`~rollpipe.physics.identifiability.twin_identifiability` at ``queries``
    evenly spaced rows, in the model's standardised inputs; every row takes the
    value of its nearest query point.

    Parameters
    ----------
    model : FuzzyModel
        Fitted (its active inputs, scalings and cell widths are used).
    X : ndarray, shape (n, d)
        Evaluation points [input units], columns ``model.feature_names_``.
    X_fit : ndarray, shape (m, d)
        The data the model was fitted on (the neighbourhoods' points).
    directions : dict of str -> ndarray, shape (n, d)
        Direction of each derivative at every row [input units per unit].
    queries : int
        Points at which the identifiability is computed.
    bandwidth : float
        Neighbourhood width in local cell widths.
    max_width : float
        Cap on the neighbourhood width [input standard deviations].
    max_data : int
        Data points (evenly subsampled from ``X_fit``) for the neighbourhoods.

    Returns
    -------
    dict of str -> ndarray, shape (n,)
        Identifiability in [0, 1] per direction.
    """
    act = np.asarray(model.active_)
    if act.size == 0:
        return {k: np.zeros(X.shape[0]) for k in directions}
    sd = np.asarray(model.x_scale_, dtype=float)
    mean = np.asarray(model.x_mean_, dtype=float)
    z_all = (X[:, act] - mean) / sd
    stride = max(1, X_fit.shape[0] // max_data)
    z_fit = (X_fit[::stride, act] - mean) / sd
    n = X.shape[0]
    q_idx = np.unique(np.linspace(0, n - 1, min(queries, n)).round().astype(int))
    widths = model.local_cell_widths(X[q_idx])[:, act] / sd * bandwidth
    # the path bends in standardised inputs (alpha ~ phi^2): keep the neighbourhood
    # below the bend's scale so that its tangent is not taken for a twin
    widths = np.minimum(widths, max_width)
    names = list(directions)
    dirs = np.stack([directions[k][q_idx][:, act] / sd for k in names], axis=1)
    # kinematic twins: products of the rig's angles, and of an angle with a rate
    inputs = [model.feature_names_[j] for j in act]
    angles = np.array([name in ANGLE_INPUTS for name in inputs])
    ident_q = twin_identifiability(z_fit, z_all[q_idx], dirs, widths, quadratic=angles)
    # every row takes the value of its nearest query point (standardised inputs)
    _, nearest = cKDTree(z_all[q_idx]).query(z_all)
    return {k: ident_q[nearest, j] for j, k in enumerate(names)}
