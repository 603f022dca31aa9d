"""Linear algebra of the Takagi-Sugeno model: design, normal equations, LMS iteration.

Private helpers of :mod:`rollpipe.models.fuzzy`. Notation: ``n`` samples, ``q = d+1``
consequent regressors ``zt = [1, z_1..z_d]`` (standardised inputs), ``K = 2**P``
active rules per sample (``P`` premise inputs), ``R`` rules.

Coefficient layout of the *solve*: a global affine block ``g`` (``q`` values)
followed by one deviation block ``d_r`` per rule (``q`` values each); rule ``r``'s
consequent is ``g + d_r``. Because the rule weights sum to one, the global block's
design columns are exactly ``zt``. Only the deviations (and, weakly, the global
slopes) are penalised, so a rule with few or no samples shrinks to the global affine
model rather than to zero.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from numpy.typing import NDArray


def design_matrix(
    zt: NDArray[np.float64],
    rules: NDArray[np.intp],
    weights: NDArray[np.float64],
    n_rules: int,
    augmented: bool = True,
) -> sp.csr_matrix:
    """Sparse design matrix, ``n x q(R+1)`` (augmented) or ``n x qR`` (rules only).

    Row ``i`` holds ``zt_i`` in the global block (augmented) and ``w_ir zt_i`` in the
    block of each active rule ``r``: at most ``(2**P + 1) q`` non-zeros per row.
    """
    n, q = zt.shape
    k = rules.shape[1]
    off = q if augmented else 0
    cols = (off + q * rules[:, :, None] + np.arange(q)[None, None, :]).reshape(n, k * q)
    vals = (weights[:, :, None] * zt[:, None, :]).reshape(n, k * q)
    if augmented:
        cols = np.concatenate([np.broadcast_to(np.arange(q), (n, q)), cols], axis=1)
        vals = np.concatenate([zt, vals], axis=1)
    width = cols.shape[1]
    indptr = np.arange(0, n * width + 1, width)
    ncol = off + q * n_rules
    mat = sp.csr_matrix((vals.ravel(), cols.ravel(), indptr), shape=(n, ncol))
    mat.sum_duplicates()
    return mat


class GramAccumulator:
    """Per-block normal equations ``A_b^T A_b`` and ``A_b^T y_b`` of the augmented design.

    Samples are grouped by (block, cell): all samples of one premise cell activate
    the same ``2**P`` rules, so their rows of the design share one dense column set
    and each group's Gram is one dense BLAS product, scattered into the full matrix.
    This is ``A^T A`` of :func:`design_matrix` computed without forming ``A``.
    """

    def __init__(
        self,
        zt: NDArray[np.float64],
        rules: NDArray[np.intp],
        weights: NDArray[np.float64],
        y: NDArray[np.float64],
        n_rules: int,
        labels: NDArray[np.intp],
        sample_weight: NDArray[np.float64] | None = None,
    ) -> None:
        self.zt, self.rules, self.weights, self.y = zt, rules, weights, y
        self.sample_weight = sample_weight
        self.q = zt.shape[1]
        self.n_coef = self.q * (n_rules + 1)
        self.labels = labels
        self.block_ids = np.unique(labels)
        cell = rules[:, 0]
        key = np.searchsorted(self.block_ids, labels).astype(np.int64) * (n_rules + 1) + cell
        order = np.argsort(key, kind="stable")
        ks = key[order]
        cuts = np.flatnonzero(np.diff(ks)) + 1
        self._by_block: list[list[NDArray[np.intp]]] = [[] for _ in self.block_ids]
        for rows, g0 in zip(np.split(order, cuts), np.r_[0, cuts], strict=True):
            self._by_block[int(ks[g0]) // (n_rules + 1)].append(rows)

    def block(self, b: int) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
        """Gram matrix, right-hand side and sample count (weight sum) of block ``b``.

        With sample weights ``s``: ``A_b^T S A_b``, ``A_b^T S y_b`` and ``sum(s_b)``.
        """
        q = self.q
        gram = np.zeros((self.n_coef, self.n_coef))
        rhs = np.zeros(self.n_coef)
        count = 0.0
        base = np.arange(q)
        for rows in self._by_block[b]:
            z = self.zt[rows]
            f = np.concatenate(
                [z, (self.weights[rows][:, :, None] * z[:, None, :]).reshape(rows.size, -1)],
                axis=1,
            )
            cols = np.concatenate([base, (q * (1 + self.rules[rows[0]])[:, None] + base).ravel()])
            if self.sample_weight is None:
                fw = f.T
                count += rows.size
            else:
                sw = self.sample_weight[rows]
                fw = (f * sw[:, None]).T
                count += float(sw.sum())
            gram[np.ix_(cols, cols)] += fw @ f
            rhs[cols] += fw @ self.y[rows]
        return gram, rhs, count


def penalty_diagonal(q: int, n_rules: int, ridge: float, ridge_affine: float) -> NDArray:
    """Diagonal of the Tikhonov penalty: intercept free, global slopes, rule deviations."""
    pen = np.full(q * (n_rules + 1), ridge)
    pen[0] = 0.0
    pen[1:q] = ridge_affine
    return pen


def solve_normal(
    gram: NDArray[np.float64],
    rhs: NDArray[np.float64],
    count: float,
    pen: NDArray[np.float64],
    want_cond: bool = True,
) -> tuple[NDArray[np.float64], float]:
    """Solve ``(A^T A / n + diag(pen)) c = A^T y / n`` by Cholesky.

    Returns the coefficients and the 1-norm condition estimate (LAPACK ``dpocon``) of
    the damped normal matrix (NaN unless ``want_cond``). Falls back to an SVD
    least-squares solve, with a warning, if the matrix is not numerically positive
    definite. ``gram`` is not modified.
    """
    mat = gram / count
    mat[np.diag_indices_from(mat)] += pen
    b = rhs / count
    anorm = float(np.max(np.sum(np.abs(mat), axis=0))) if want_cond else 0.0
    try:
        factor = sla.cho_factor(mat, lower=False, overwrite_a=True, check_finite=False)
    except np.linalg.LinAlgError:
        warnings.warn(
            "fuzzy model: damped normal matrix not positive definite; using an SVD "
            "solve (increase ridge)",
            RuntimeWarning,
            stacklevel=3,
        )
        mat = gram / count
        mat[np.diag_indices_from(mat)] += pen
        coef, *_ = sla.lstsq(mat, b, check_finite=False)
        return coef, float("inf")
    coef = sla.cho_solve(factor, b, check_finite=False)
    if not want_cond:
        return coef, float("nan")
    rcond, info = sla.lapack.dpocon(factor[0], anorm, uplo="U")
    cond = 1.0 / rcond if info == 0 and rcond > 0 else float("inf")
    return coef, cond


def solve_lsmr(
    design: sp.csr_matrix,
    y: NDArray[np.float64],
    pen: NDArray[np.float64],
    count: float | None = None,
) -> NDArray[np.float64]:
    """Same damped problem by LSMR on the sparse design with appended penalty rows.

    ``count`` is the sample count (weight sum) the penalty is relative to (default:
    the number of rows); weighted rows come in already scaled by ``sqrt(weight)``.
    """
    n = design.shape[0] if count is None else count
    damp_rows = sp.diags(np.sqrt(n * pen), format="csr")
    stacked = sp.vstack([design, damp_rows], format="csr")
    rhs = np.concatenate([y, np.zeros(design.shape[1])])
    sol = sp.linalg.lsmr(stacked, rhs, atol=1e-12, btol=1e-12, maxiter=20 * design.shape[1])
    return sol[0]


def combine(coef_aug: NDArray[np.float64], q: int) -> NDArray[np.float64]:
    """Rule consequents ``(R, q)`` = global block + deviation blocks."""
    blocks = coef_aug.reshape(-1, q)
    return blocks[1:] + blocks[0]


def evaluate(
    coef: NDArray[np.float64],
    zt: NDArray[np.float64],
    rules: NDArray[np.intp],
    weights: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Model output ``sum_r w_r (c_r . zt)`` (weights already sum to one)."""
    out = np.zeros(zt.shape[0])
    for k in range(rules.shape[1]):
        out += weights[:, k] * np.einsum("ij,ij->i", coef[rules[:, k]], zt)
    return out


def lipschitz(design: sp.csr_matrix, n_iter: int = 50) -> float:
    """Largest eigenvalue of ``A^T A / n`` by power iteration (fixed seed)."""
    n, m = design.shape
    v = np.random.default_rng(0).standard_normal(m)
    lam = 0.0
    for _ in range(n_iter):
        w = design.T @ (design @ v) / n
        lam = float(np.linalg.norm(w))
        if lam == 0.0:
            return 1.0
        v = w / lam
    return lam


def lms_iterate(
    design: sp.csr_matrix,
    y: NDArray[np.float64],
    max_iter: int,
    patience: int,
    tol: float,
    target_r2: float | None = None,
) -> tuple[NDArray[np.float64], list[tuple[int, float]], int]:
    """Batch gradient (LMS) iterations on the rule consequents, from zero.

    ``c <- c - (1/L) A^T (A c - y) / n`` with ``L`` the largest eigenvalue of
    ``A^T A / n``. ``y`` is standardised (mean 0, variance 1), so
    ``R^2 = 1 - mean(r^2)``. Stops when R^2 gained less than ``tol`` over the last
    ``patience`` iterations, or, if ``target_r2`` is given, only when R^2 reaches it;
    always after ``max_iter``.

    Returns coefficients, the history ``[(iteration, R^2), ...]`` (every ``patience``
    iterations and at the end) and the iteration count.
    """
    step = 1.0 / (1.01 * lipschitz(design))
    n = design.shape[0]
    design_t = design.T.tocsr()
    coef = np.zeros(design.shape[1])
    resid = -y.copy()
    ss_tot = float(y @ y)
    history: list[tuple[int, float]] = []
    last_r2 = -np.inf
    it = 0
    r2 = 1.0 - float(resid @ resid) / ss_tot
    while it < max_iter:
        coef -= (step / n) * (design_t @ resid)
        resid = design @ coef - y
        it += 1
        r2 = 1.0 - float(resid @ resid) / ss_tot
        if target_r2 is not None and r2 >= target_r2:
            break
        if it % patience == 0:
            history.append((it, r2))
            if target_r2 is None and r2 - last_r2 < tol:
                break
            last_r2 = r2
    history.append((it, r2))
    return coef, history, it
