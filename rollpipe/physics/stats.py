"""Regression statistics for coloured residuals: robust fits and HAC covariances.

- bandwidth rules of the Bartlett kernel: :func:`acf_bandwidth` (residual
  autocorrelation) and :func:`andrews_bandwidth` (Andrews' AR(1) plug-in);
- :func:`hac_covariance`, the one Newey-West sandwich (bandwidth a number or a rule);
- :func:`spectral_covariance`, the sandwich from the smoothed residual periodogram;
- :func:`huber_fit`, a robust linear regression.
"""

from __future__ import annotations

import math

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


def andrews_bandwidth(scores: ArrayLike) -> float:
    """Automatic Bartlett-kernel bandwidth of Andrews (1991), AR(1) plug-in.

    Parameters
    ----------
    scores : array_like, shape (n,) or (n, p)
        Score series ``x_t e_t`` (regressor times residual), one column per parameter.

    Returns
    -------
    bandwidth : float
        Lag truncation ``S`` [samples] of the Bartlett kernel ``w_j = 1 - j/(S+1)``.

    Notes
    -----
    Each column gets an AR(1) fit ``rho_a, sigma_a``; with equal weights,
    ``alpha(1) = sum 4 rho^2 sigma^4 / ((1-rho)^6 (1+rho)^2) / sum sigma^4/(1-rho)^4``
    and ``S = 1.1447 (alpha(1) n)^(1/3)``, capped at ``n/2``. Too short a bandwidth
    when white noise rides on coloured noise (use :func:`acf_bandwidth` or
    :func:`spectral_covariance` there).
    """
    z = np.asarray(scores, dtype=float)
    if z.ndim == 1:
        z = z[:, None]
    n = z.shape[0]
    num = den = 0.0
    for col in z.T:
        c = col - col.mean()
        d = float(np.dot(c[:-1], c[:-1]))
        if d <= 0:
            continue
        rho = float(np.clip(np.dot(c[1:], c[:-1]) / d, -0.97, 0.97))
        s2 = float(np.mean((c[1:] - rho * c[:-1]) ** 2))
        num += 4 * rho**2 * s2**2 / ((1 - rho) ** 6 * (1 + rho) ** 2)
        den += s2**2 / (1 - rho) ** 4
    if den <= 0:
        return 0.0
    return float(min(1.1447 * (num / den * n) ** (1.0 / 3.0), n / 2))


BANDWIDTH_RULES = ("acf", "andrews")


def hac_covariance(
    design: ArrayLike,
    resid: ArrayLike,
    bandwidth: float | str,
    weights: ArrayLike | None = None,
    *,
    small_sample: bool = False,
    pseudo_inverse: bool = False,
) -> NDArray:
    """Newey-West (Bartlett kernel) covariance of least-squares coefficients.

    Parameters
    ----------
    design : array_like, shape (n, k)
        Regressors as used in the fit (weights not applied), or the Jacobian of the
        model output with respect to the parameters at the solution [units of y per
        unit parameter].
    resid : array_like, shape (n,)
        Residuals ``y - model`` at the solution, in time order [units of y].
    bandwidth : float or {"acf", "andrews"}
        Kernel bandwidth ``L`` [samples]; lags ``1..floor(L)`` get weights
        ``1 - l/(L+1)``. A rule name chooses it from the data: ``"acf"`` is
        :func:`acf_bandwidth` of the residuals, ``"andrews"`` is
        :func:`andrews_bandwidth` of the scores ``u_t``.
    weights : array_like, shape (n,), optional
        IRLS weights of a robust fit (applied to rows of the design and residuals).
    small_sample : bool
        Multiply by ``n / (n - k)``, as in OLS (default off).
    pseudo_inverse : bool
        Invert ``X'WX`` by the Moore-Penrose pseudo-inverse, which tolerates a
        rank-deficient Jacobian (default: the ordinary inverse).

    Returns
    -------
    cov : ndarray, shape (k, k)
        Coefficient covariance [units of parameter squared].

    Notes
    -----
    ``V = (X'WX)^-1 S (X'WX)^-1``, ``S = G_0 + sum_l w_l (G_l + G_l')``,
    ``G_l = sum_t u_t u_{t-l}'``, ``u_t = w_t x_t e_t``. Valid for coloured
    (autocorrelated), stationary residuals; with ``bandwidth = 0`` it reduces to
    White's heteroscedasticity-consistent estimator.
    """
    x = np.asarray(design, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    e = np.asarray(resid, dtype=float)
    n, k = x.shape
    if weights is None:
        xw, u = x, x * e[:, None]
    else:
        w = np.asarray(weights, dtype=float)
        xw, u = x * w[:, None], x * (w * e)[:, None]
    if isinstance(bandwidth, str):
        if bandwidth == "acf":
            bandwidth = acf_bandwidth(e)
        elif bandwidth == "andrews":
            bandwidth = andrews_bandwidth(u)
        else:
            raise ValueError(f"bandwidth rule must be one of {BANDWIDTH_RULES}, got {bandwidth!r}")
    gram = x.T @ xw
    bread = np.linalg.pinv(gram) if pseudo_inverse else np.linalg.inv(gram)
    meat = u.T @ u
    # lags of n and beyond have no pairs (zero terms): stop at n - 1
    for lag in range(1, min(int(np.floor(bandwidth)), n - 1) + 1):
        g = u[lag:].T @ u[:-lag]
        meat += (1.0 - lag / (bandwidth + 1.0)) * (g + g.T)
    cov = bread @ meat @ bread
    if small_sample:
        cov = cov * n / max(n - k, 1)
    return cov


def spectral_covariance(
    design: ArrayLike,
    residuals: ArrayLike,
    half_width: int = 8,
    mask: ArrayLike | None = None,
) -> NDArray:
    """Sandwich covariance of least-squares parameters from the residual spectrum.

    Parameters
    ----------
    design : array_like, shape (n, p)
        Design matrix or Jacobian on a uniform time grid (all ``n`` samples).
    residuals : array_like, shape (n,)
        Residuals in time order; only samples in ``mask`` are used.
    half_width : int
        Half-width ``m`` [lines] of the Daniell window smoothing the residual
        periodogram (the centre line is left out).
    mask : array_like of bool, optional
        Samples that entered the fit (default all).

    Returns
    -------
    cov : ndarray, shape (p, p)
        ``(J'J)^-1 M (J'J)^-1`` with ``M = (1/n) sum_k Re(Jk Jk^H) f_k``, ``Jk`` the DFT of
        the (masked) design columns and ``f_k`` the smoothed residual periodogram.

    Notes
    -----
    ``var(sum_t J_t e_t) = integral |J(w)|^2 f_e(w) dw`` for stationary, coloured noise
    ``e``: this is a HAC estimator whose lag window is set in frequency (``m`` lines,
    i.e. a bandwidth of about ``n / m`` lags) rather than by a parametric plug-in, so it
    also holds for noise that is a sum of coloured and white parts (where an AR(1)
    plug-in bandwidth is far too short). For a sinusoid at ``w0``,
    ``var(a) = var(b) ~ 2 f_e(w0) / n``. Leaving out the centre line avoids the line
    the fit itself emptied; a small-sample factor ``n/(n-p)`` is applied.
    """
    J = np.asarray(design, dtype=float)
    e = np.asarray(residuals, dtype=float)
    if J.ndim == 1:
        J = J[:, None]
    n, p = J.shape
    m = np.ones(n, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    Jm = np.where(m[:, None], J, 0.0)
    em = np.where(m, e, 0.0)
    n_used = int(m.sum())
    pgram = np.abs(np.fft.fft(em)) ** 2 / n_used  # two-sided periodogram, per-sample units
    hw = max(1, int(half_width))
    ker = np.ones(2 * hw + 1)
    ker[hw] = 0.0
    ker /= ker.sum()
    padded = np.concatenate([pgram[-hw:], pgram, pgram[:hw]])
    f = np.convolve(padded, ker, mode="valid")
    Jf = np.fft.fft(Jm, axis=0)
    M = (Jf.conj().T * f) @ Jf / n
    M = M.real
    bread = np.linalg.pinv(Jm.T @ Jm)
    return bread @ M @ bread * n_used / max(n_used - p, 1)


#: the median absolute deviation of a normal sample over its standard deviation, inverted
MAD_TO_SD = 1.4826


def mad_scale(x: ArrayLike) -> float:
    """Robust standard deviation: ``1.4826 x`` the median absolute deviation from the
    median (the standard deviation for normal data; spikes barely move it)."""
    v = np.asarray(x, dtype=float)
    return MAD_TO_SD * float(np.median(np.abs(v - np.median(v))))


def fourier_shift(x: ArrayLike, shift: float, pad: int = 256) -> NDArray:
    """``x`` moved by ``shift`` samples, ``y[k] = x(k + shift)`` (a positive shift reads
    later samples), by a phase ramp on its spectrum: an all-pass move, so white noise
    stays white (linear interpolation averages two samples and colours it, which a
    filter or a whiteness test then reads as structure). Both ends are padded by
    reflection (``pad`` samples or more) so that the circular move wraps the mirror, not
    the other end; the Nyquist bin keeps its real part."""
    x = np.asarray(x, dtype=float)
    if shift == 0.0 or x.size < 2:
        return x.copy()
    m = min(max(pad, int(math.ceil(4 * abs(shift))) + 16), x.size - 1)
    ext = np.concatenate([x[m:0:-1], x, x[-2 : -m - 2 : -1]])
    n = ext.size
    spec = np.fft.rfft(ext)
    ramp = np.exp(2j * np.pi * np.fft.rfftfreq(n) * shift)
    if n % 2 == 0:
        ramp[-1] = math.cos(math.pi * shift)
    moved = np.fft.irfft(spec * ramp, n)
    return moved[m : m + x.size]


def despike(x: np.ndarray, width: int = 7, z: float = 8.0) -> np.ndarray:
    """Replace isolated spikes (robust z above ``z`` against a running median) by it."""
    from scipy.ndimage import median_filter

    med = median_filter(x, size=width, mode="nearest")
    dev = x - med
    mad = mad_scale(dev)
    if mad <= 0:
        return x
    return np.where(np.abs(dev) > z * mad, med, x)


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
        scale = mad_scale(r)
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


def ljung_box(x: ArrayLike, lags: int) -> float:
    """Ljung-Box portmanteau statistic of ``x`` over ``lags`` lags (chi-square with
    ``lags`` degrees of freedom for white noise): ``n (n + 2) sum r_k^2 / (n - k)``."""
    x = np.asarray(x, dtype=float)
    x = x - x.mean()
    n = x.size
    c0 = float(x @ x)
    q = 0.0
    for k in range(1, lags + 1):
        r = float(x[k:] @ x[:-k]) / c0
        q += r * r / (n - k)
    return n * (n + 2) * q
