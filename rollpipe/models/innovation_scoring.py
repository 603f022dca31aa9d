"""Fisher scoring on an innovations likelihood (the filter-error method's Gauss-Newton).

``run(z) -> (nll, v, S)`` evaluates a Kalman filter at the parameters ``z``: the negative
log-likelihood, the innovations ``v`` (n, 2) and their covariances ``S`` as (S00, S01,
S11) (n, 3). Maine & Iliff (NASA RP-1138, ch. 5) and Jategaonkar (*Flight Vehicle System
Identification*, ch. 5): the sensitivities of ``v`` and ``S`` by finite differences, one
filter pass per parameter; the Fisher information from them is also the Cramer-Rao
covariance's inverse at the optimum.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy import stats

from rollpipe.physics.stats import ljung_box


def scoring(
    run,
    z0: NDArray,
    iterations: int = 30,
    tol: float = 1e-3,
    fixed: tuple = (),
    stop_above: float | None = None,
    diff_step: float | NDArray = 1e-5,
):
    """Fisher scoring on the innovations likelihood (Maine & Iliff's filter-error
    Gauss-Newton with the covariance terms): per iteration one filter pass per
    parameter for forward-difference sensitivities of the innovations ``v`` and their
    covariances ``S``; information ``sum dv' S^-1 dv + tr(S^-1 dS S^-1 dS) / 2``,
    gradient from the same sensitivities; Levenberg-Marquardt damping, a step kept
    only where the likelihood falls; the parameters ``fixed`` (indices) stay at ``z0``
    (a profile likelihood). Converged where the Newton decrement ``g' F^-1 g / 2`` (the
    nll still to gain, to second order) is below ``tol`` in nll units, or where a
    near-Newton step gained less than ``tol``: a likelihood ratio is read to ~0.01 (a stop
    on the relative change of a nll of ~1e5 left profile points 0.1-1 nll short, and a
    broad likelihood looked like several optima).
    ``stop_above`` (a profile point's use): stop, converged, once the nll is surely above
    it, ``nll - 3 x decrement > stop_above`` (Gauss-Newton's tail here shrinks the
    decrement by ~0.3-0.7 per iteration, so what is left to gain is a few decrements):
    a point far outside a confidence bound need not be read to 0.001.
    ``diff_step``: the sensitivities' relative difference step, one for all or one per
    parameter (:func:`information`'s ``step``).
    Returns (z, nll, information of the free ones, converged)."""
    z = np.asarray(z0, dtype=float).copy()
    free = np.array([i for i in range(z.size) if i not in fixed])
    f, v, sv = run(z)
    lam = 1e-3
    converged = False
    grad, info = information(run, z, v, sv, free, diff_step)
    for _ in range(iterations):
        if not (np.all(np.isfinite(grad)) and np.all(np.isfinite(info))):
            break  # a sensitivity left the model's domain: not converged here
        decrement = 0.5 * float(grad @ np.linalg.pinv(info, hermitian=True) @ grad)
        if decrement < tol or (stop_above is not None and f - 3.0 * decrement > stop_above):
            converged = True
            break
        step = None
        for _ in range(12):
            # Marquardt's scaling, floored: a parameter gone flat (a log scale run to its
            # boundary, its sensitivities 0) made M singular and stopped every search
            M = info + lam * np.diag(np.diag(info) + 1e-9 * float(np.max(np.diag(info))))
            try:
                cand = z.copy()
                cand[free] -= np.linalg.solve(M, grad)
            except np.linalg.LinAlgError:
                lam *= 10.0
                continue
            fc_, vc, sc = run(cand)
            if fc_ < f:
                step = cand
                break
            lam *= 10.0
        if step is None:
            # no step lowers the nll: round-off in the sensitivities near the optimum (then
            # within 0.01 of it) or a boundary of the model's domain
            converged = decrement < 10.0 * tol
            break
        improvement = f - fc_
        z, f, v, sv = step, fc_, vc, sc
        grad, info = information(run, z, v, sv, free, diff_step)
        # a parameter at a boundary of its log scale (a noise or a damping going to 0):
        # the decrement there stays put while the gain left goes to 0, so a near-Newton
        # step (small damping) that gained less than tol also ends the search
        if improvement < tol and lam <= 1e-2:
            converged = True
            break
        lam = max(lam / 10.0, 1e-6)
    else:
        if np.all(np.isfinite(grad)) and np.all(np.isfinite(info)):
            # out of iterations: converged where within 10 tol of the optimum
            decrement = 0.5 * float(grad @ np.linalg.pinv(info, hermitian=True) @ grad)
            converged = decrement < 10.0 * tol
    return z, f, info, converged


def information(
    run,
    z: NDArray,
    v: NDArray,
    sv: NDArray,
    free: NDArray | None = None,
    step: float | NDArray = 1e-5,
):
    """Gradient and Fisher information of the nll at ``z`` (see :func:`scoring`)::

    g_i = sum_k dv_i' S^-1 v + tr(S^-1 dS_i) / 2 - v' S^-1 dS_i S^-1 v / 2
    F_ij = sum_k dv_i' S^-1 dv_j + tr(S^-1 dS_i S^-1 dS_j) / 2

    On the 2 x 2 matrices' components, the sums over samples as two matrix products
    (session 11: the stacked (n, 2, 2) products and einsums took a third of a fit)."""
    if free is None:
        free = np.arange(z.size)
    det = sv[:, 0] * sv[:, 2] - sv[:, 1] ** 2
    i00, i01, i11 = sv[:, 2] / det, -sv[:, 1] / det, sv[:, 0] / det
    w0 = i00 * v[:, 0] + i01 * v[:, 1]  # S^-1 v
    w1 = i01 * v[:, 0] + i11 * v[:, 1]
    p, n = free.size, v.shape[0]
    dv = np.empty((p, 2, n))  # the innovations' sensitivities
    su = np.empty((p, 2, n))  # S^-1 dv
    m1 = np.empty((p, 4, n))  # S^-1 dS as (a, b, c, d) = [[a, b], [c, d]]
    grad = np.empty(p)
    for k, i in enumerate(free):
        zi = z.copy()
        hi = float(np.broadcast_to(step, z.shape)[i]) * max(1.0, abs(z[i]))
        zi[i] += hi
        _, vi, si = run(zi)
        d0, d1 = (vi[:, 0] - v[:, 0]) / hi, (vi[:, 1] - v[:, 1]) / hi
        e00, e01, e11 = ((si[:, j] - sv[:, j]) / hi for j in range(3))
        dv[k, 0], dv[k, 1] = d0, d1
        su[k, 0], su[k, 1] = i00 * d0 + i01 * d1, i01 * d0 + i11 * d1
        m1[k] = (
            i00 * e00 + i01 * e01,
            i00 * e01 + i01 * e11,
            i01 * e00 + i11 * e01,
            i01 * e01 + i11 * e11,
        )
        wsw = e00 * w0 * w0 + 2.0 * e01 * w0 * w1 + e11 * w1 * w1
        grad[k] = float(np.sum(d0 * w0 + d1 * w1 + 0.5 * (m1[k, 0] + m1[k, 3]) - 0.5 * wsw))
    # tr(M_i M_j) = a_i a_j + b_i c_j + c_i b_j + d_i d_j
    m2 = m1[:, [0, 2, 1, 3]]
    info = dv.reshape(p, -1) @ su.reshape(p, -1).T + 0.5 * (m1.reshape(p, -1) @ m2.reshape(p, -1).T)
    return grad, 0.5 * (info + info.T)


def standardised(v: NDArray, sv: NDArray) -> NDArray:
    """The innovations ``v`` (n, 2) whitened by the Cholesky factor of their covariances
    ``(S00, S01, S11)``: (n, 2), unit variance and uncorrelated where the model holds."""
    l00 = np.sqrt(sv[:, 0])
    l10 = sv[:, 1] / l00
    l11 = np.sqrt(np.maximum(sv[:, 2] - l10 * l10, 1e-300))
    return np.column_stack([v[:, 0] / l00, (v[:, 1] - l10 * v[:, 0] / l00) / l11])


def whiteness_p(inn: NDArray, lags: int = 20) -> tuple[float, list[float]]:
    """Ljung-Box over ``lags`` lags on each standardised channel, Bonferroni over the
    two: ``(p, per-channel p)``."""
    ps = [float(stats.chi2.sf(ljung_box(inn[:, c], lags), lags)) for c in range(inn.shape[1])]
    return float(min(1.0, inn.shape[1] * min(ps))), ps
