"""Regression statistics for coloured residuals: robust fits and HAC covariances."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def acf_bandwidth(resid: ArrayLike, threshold: float = 0.05, max_fraction: float = 0.25) -> int:
    """Lag [samples] beyond which the residual autocorrelation stays below ``threshold``.

    Used as the Bartlett-kernel bandwidth of :func:`hac_covariance`, so that strongly
    coloured residuals (lag-1 correlation above 0.9 in tunnel data) get a window that
    spans their correlation time. Computed by FFT; capped at ``max_fraction`` of the
    record.
    """
    e = np.asarray(resid, dtype=float)
    e = e - e.mean()
    n = e.size
    if n < 4 or not np.any(e):
        return 1
    spec = np.fft.rfft(e, 2 * n)
    acf = np.fft.irfft(spec * np.conj(spec))[:n]
    acf = acf / acf[0]
    cap = max(1, int(max_fraction * n))
    below = np.flatnonzero(np.abs(acf[1:cap]) < threshold)
    if below.size == 0:
        return cap
    # first lag after which it stays small for a while (not a single zero crossing)
    lag = int(below[0]) + 1
    return int(min(cap, max(1, 2 * lag)))


def hac_covariance(
    design: ArrayLike, resid: ArrayLike, bandwidth: int, weights: ArrayLike | None = None
) -> NDArray:
    """Newey-West (Bartlett kernel) covariance of least-squares coefficients.

    Parameters
    ----------
    design : array_like, shape (n, k)
        Regressors (as used in the fit, weights not applied).
    resid : array_like, shape (n,)
        Residuals.
    bandwidth : int
        Kernel bandwidth ``L`` [samples]; lags ``1..L`` get weights ``1 - l/(L+1)``.
    weights : array_like, shape (n,), optional
        IRLS weights of a robust fit (applied to rows of the design and residuals).

    Notes
    -----
    ``V = (X'WX)^-1 S (X'WX)^-1``, ``S = G_0 + sum_l w_l (G_l + G_l')``,
    ``G_l = sum_t u_t u_{t-l}'``, ``u_t = w_t x_t e_t``.
    """
    x = np.asarray(design, dtype=float)
    e = np.asarray(resid, dtype=float)
    w = np.ones_like(e) if weights is None else np.asarray(weights, dtype=float)
    u = x * (w * e)[:, None]
    bread = np.linalg.inv(x.T @ (x * w[:, None]))
    meat = u.T @ u
    for lag in range(1, int(bandwidth) + 1):
        g = u[lag:].T @ u[:-lag]
        meat += (1.0 - lag / (bandwidth + 1.0)) * (g + g.T)
    return bread @ meat @ bread


def huber_fit(
    design: ArrayLike, y: ArrayLike, c: float = 1.345, n_iter: int = 20
) -> tuple[NDArray, NDArray, NDArray]:
    """Huber M-estimate of a linear regression by iteratively reweighted least squares.

    Returns the coefficients, the residuals and the final weights. The scale is the
    normalised median absolute deviation of the residuals; rare balance spikes get
    weights far below one instead of pulling the fit.
    """
    x = np.asarray(design, dtype=float)
    yv = np.asarray(y, dtype=float)
    w = np.ones_like(yv)
    coef = np.linalg.lstsq(x, yv, rcond=None)[0]
    for _ in range(n_iter):
        r = yv - x @ coef
        scale = 1.4826 * np.median(np.abs(r - np.median(r)))
        if scale <= 0:
            break
        a = np.abs(r) / (c * scale)
        w_new = np.where(a <= 1.0, 1.0, 1.0 / np.maximum(a, 1e-12))
        sw = np.sqrt(w_new)
        coef_new = np.linalg.lstsq(x * sw[:, None], yv * sw, rcond=None)[0]
        done = np.allclose(coef_new, coef, rtol=1e-8, atol=1e-14)
        coef, w = coef_new, w_new
        if done:
            break
    return coef, yv - x @ coef, w


def r2_score(y: ArrayLike, pred: ArrayLike, weight: ArrayLike | None = None) -> float:
    """Coefficient of determination ``1 - SS_res / SS_tot`` (NaN for a constant ``y``).

    Parameters
    ----------
    y, pred : array_like, shape (n,)
        Observations and predictions [any one unit].
    weight : array_like, shape (n,), optional
        Non-negative row weights: ``SS = sum w (.)^2`` about the weighted mean.
        Without weights every row counts once (the plain sums, not unit weights).

    Returns
    -------
    float
        ``R^2`` [-]; NaN when ``SS_tot`` is not positive.
    """
    yv = np.asarray(y, dtype=float)
    pv = np.asarray(pred, dtype=float)
    if weight is None:
        ss = float(np.sum((yv - yv.mean()) ** 2))
        return 1.0 - float(np.sum((yv - pv) ** 2)) / ss if ss > 0 else float("nan")
    w = np.asarray(weight, dtype=float)
    mean = float(np.sum(w * yv) / np.sum(w))
    ss = float(np.sum(w * (yv - mean) ** 2))
    return 1.0 - float(np.sum(w * (yv - pv) ** 2)) / ss if ss > 0 else float("nan")
