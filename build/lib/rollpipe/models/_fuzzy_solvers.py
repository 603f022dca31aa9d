"""Consequent solvers of :class:`~rollpipe.models.fuzzy.FuzzyModel` on a given rule basis.

Damped least squares by blockwise normal equations and Cholesky (with the held-out
predictions of the time-block folds), the LSMR cross-check, the paper's LMS
iterations and the instrumental-variable refit. Every solver takes a
:class:`~rollpipe.models._fuzzy_basis.RuleBasis`, the active inputs ``xa``
[input units] and the standardised output ``ys``; the linear algebra is in
:mod:`rollpipe.models._tsk_linalg`, whose coefficient layout (a global affine block
plus one deviation block per rule) the penalties refer to.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from rollpipe.models import _tsk_linalg as la
from rollpipe.models._fuzzy_basis import RuleBasis


def rms(resid: NDArray[np.float64], weight: NDArray[np.float64] | None = None) -> float:
    """(Weighted) root mean square."""
    if weight is None:
        return float(np.sqrt(np.mean(resid**2)))
    return float(np.sqrt(np.sum(weight * resid**2) / np.sum(weight)))


def fit_structure(
    basis: RuleBasis,
    xa: NDArray[np.float64],
    ys: NDArray[np.float64],
    labels: NDArray[np.intp],
    ridge: float,
    ridge_affine: float,
    sample_weight: NDArray[np.float64] | None = None,
    cv: bool = True,
    full: bool = True,
) -> dict[str, Any]:
    """Held-out predictions (``cv``) and the all-data solution (``full``) by Cholesky.

    Parameters
    ----------
    basis : RuleBasis
    xa : ndarray, shape (n, n_active)
        Active inputs [input units].
    ys : ndarray, shape (n,)
        Standardised output.
    labels : ndarray of int, shape (n,)
        Held-out block of each row (one fold per block).
    ridge, ridge_affine : float
        Damping of the rule deviations and of the global slopes.
    sample_weight : ndarray, shape (n,), optional
        Row weights of the loss and of the held-out RMS.
    cv, full : bool
        Compute the held-out predictions / the all-data coefficients.

    Returns
    -------
    dict
        ``cv_pred`` (held-out prediction of every row, standardised; None without
        ``cv``) and ``cv_rms``; with ``full``: ``coef`` (rule consequents, shape
        ``(n_rules, 1 + n_active)``) and ``cond`` (condition estimate).
    """
    zt, rules, weights = basis.regressors(xa)
    q = zt.shape[1]
    pen = la.penalty_diagonal(q, basis.n_rules, ridge, ridge_affine)
    acc = la.GramAccumulator(zt, rules, weights, ys, basis.n_rules, labels, sample_weight)
    parts = [acc.block(b) for b in range(acc.block_ids.size)]
    gram = parts[0][0].copy()
    rhs = parts[0][1].copy()
    for g_b, r_b, _ in parts[1:]:
        gram += g_b
        rhs += r_b
    total = float(sum(p[2] for p in parts))
    out: dict[str, Any] = {"cv_pred": None}
    if cv:
        pred = np.empty_like(ys)
        for b, (g_b, r_b, n_b) in enumerate(parts):
            if total - n_b <= 0:
                raise ValueError("a held-out fold leaves no rows with positive weight")
            coef_aug, _ = la.solve_normal(gram - g_b, rhs - r_b, total - n_b, pen, want_cond=False)
            rows = labels == acc.block_ids[b]
            coef = la.combine(coef_aug, q)
            pred[rows] = la.evaluate(coef, zt[rows], rules[rows], weights[rows])
        out["cv_pred"] = pred
        out["cv_rms"] = rms(ys - pred, sample_weight)
    if full:
        coef_aug, cond = la.solve_normal(gram, rhs, total, pen)
        out["coef"], out["cond"] = la.combine(coef_aug, q), cond
    return out


def _weighted_design(
    basis: RuleBasis,
    xa: NDArray[np.float64],
    sample_weight: NDArray[np.float64] | None,
    augmented: bool,
) -> tuple[sp.csr_matrix, NDArray[np.float64], int]:
    """Sparse design with rows scaled by ``sqrt(weight)``, the row scales, and ``q``."""
    zt, rules, weights = basis.regressors(xa)
    root = np.ones(xa.shape[0]) if sample_weight is None else np.sqrt(sample_weight)
    design = la.design_matrix(zt, rules, weights, basis.n_rules, augmented=augmented)
    design = sp.diags(root) @ design if sample_weight is not None else design
    return design.tocsr(), root, zt.shape[1]


def lsmr_coefficients(
    basis: RuleBasis,
    xa: NDArray[np.float64],
    ys: NDArray[np.float64],
    ridge: float,
    ridge_affine: float,
    sample_weight: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    """Rule consequents of the damped problem by LSMR (``solver="lsmr"``), shape (R, q)."""
    design, root, q = _weighted_design(basis, xa, sample_weight, augmented=True)
    count = float(xa.shape[0] if sample_weight is None else sample_weight.sum())
    pen = la.penalty_diagonal(q, basis.n_rules, ridge, ridge_affine)
    coef = la.solve_lsmr(design, root * ys, pen, count)
    return la.combine(coef, q)


def lms_coefficients(
    basis: RuleBasis,
    xa: NDArray[np.float64],
    ys: NDArray[np.float64],
    max_iter: int,
    patience: int,
    tol: float,
    target_r2: float | None = None,
    sample_weight: NDArray[np.float64] | None = None,
) -> tuple[NDArray[np.float64], list[tuple[int, float]], int]:
    """Rule consequents by the paper's LMS iterations (:func:`_tsk_linalg.lms_iterate`).

    Returns the consequents, shape (R, q), the history ``[(iteration, R^2), ...]``
    and the iteration count.
    """
    design, root, q = _weighted_design(basis, xa, sample_weight, augmented=False)
    coef, history, n_iter = la.lms_iterate(design, root * ys, max_iter, patience, tol, target_r2)
    return coef.reshape(basis.n_rules, q), history, n_iter


def iv_coefficients(
    basis: RuleBasis,
    xa: NDArray[np.float64],
    za: NDArray[np.float64],
    ys: NDArray[np.float64],
    ridge: float,
    ridge_affine: float,
) -> NDArray[np.float64]:
    """Rule consequents by instrumental variables, shape (R, q).

    Solves ``(B^T A / n + diag(pen)) c = B^T y / n`` with ``A`` and ``B`` the
    augmented designs of the inputs ``xa`` and of their instruments ``za`` (same
    rules, same penalty as the least-squares fit).
    """
    zt, rules, weights = basis.regressors(xa)
    design = la.design_matrix(zt, rules, weights, basis.n_rules, augmented=True)
    zt_i, rules_i, weights_i = basis.regressors(za)
    inst = la.design_matrix(zt_i, rules_i, weights_i, basis.n_rules, augmented=True)
    n = float(xa.shape[0])
    mat = (inst.T @ design).toarray() / n
    pen = la.penalty_diagonal(zt.shape[1], basis.n_rules, ridge, ridge_affine)
    mat[np.diag_indices_from(mat)] += pen
    coef = np.linalg.solve(mat, inst.T @ ys / n)
    return la.combine(coef, zt.shape[1])
