"""Time-domain fits of the derivative model and the ATF (output-error least squares).

The data are one time history: the measured motion ``x(t)`` [rad] and response
``y(t)`` [-]; the lag states are simulated on the whole motion
(:func:`~rollpipe.models.atf_lags.lag_response`) and only the residuals of the masked
samples enter a fit, so held-out blocks stay held out without breaking the state.
Here:

- :func:`time_data`: the checked arrays of a fit;
- :func:`coloured_covariance`: the parameter covariance allowing for coloured
  residuals;
- :func:`fit_quasi_steady_time`: ``y = bias + C_x x + C_xdot xdot l/2V``;
- :func:`fit_transfer_function_time`: the ATF (variable projection on ``log T``), the
  order chosen on held-out contiguous time blocks.

Pure functions on arrays; the estimators of :mod:`rollpipe.models.atf` call them and
keep the results as their fitted state.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from rollpipe.models.atf_lags import lag_response, rate_hat
from rollpipe.models.blocks import contiguous_blocks
from rollpipe.physics.stats import hac_covariance, spectral_covariance

__all__ = [
    "coloured_covariance",
    "fit_quasi_steady_time",
    "fit_transfer_function_time",
    "time_data",
]


def time_data(
    time_s: ArrayLike, motion_rad: ArrayLike, response: ArrayLike, mask: ArrayLike | None
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """The arrays of a time-domain fit, checked.

    Parameters
    ----------
    time_s, motion_rad, response : array_like
        Time [s], motion [rad], response [-], 1-D of one length; time and motion
        finite (the lag is simulated on them).
    mask : array_like of bool, optional
        Samples used in the fit (default all); non-finite responses are left out.

    Returns
    -------
    t, x, y : ndarray
        Float arrays.
    m : ndarray of bool
        Samples whose residuals enter the fit (at least 10).
    """
    t = np.asarray(time_s, dtype=float)
    x = np.asarray(motion_rad, dtype=float)
    y = np.asarray(response, dtype=float)
    if not (t.shape == x.shape == y.shape) or t.ndim != 1:
        raise ValueError(
            f"time_s, motion_rad and response must be 1-D of one length, got "
            f"{t.shape}, {x.shape}, {y.shape}"
        )
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(x))):
        raise ValueError("time_s and motion_rad must be finite (the lag is simulated on them)")
    m = np.isfinite(y) if mask is None else (np.asarray(mask, dtype=bool) & np.isfinite(y))
    if m.sum() < 10:
        raise ValueError(f"need at least 10 usable samples to fit, got {int(m.sum())}")
    return t, x, y, m


def coloured_covariance(t: NDArray, J: NDArray, e: NDArray, m: NDArray) -> NDArray:
    """Parameter covariance allowing for coloured residuals.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Time [s].
    J : ndarray, shape (n, p)
        Design matrix or Jacobian of the model output on all samples.
    e : ndarray, shape (n,)
        Residuals [-] (only the masked ones are used).
    m : ndarray of bool, shape (n,)
        Samples that entered the fit.

    Returns
    -------
    ndarray, shape (p, p)
        The spectral sandwich (:func:`~rollpipe.physics.stats.spectral_covariance`) on
        a uniform grid (steps within 1 % of their median); otherwise Newey-West with
        Andrews' bandwidth on the fitted samples
        (:func:`~rollpipe.physics.stats.hac_covariance`, ``bandwidth="andrews"``, with
        the ``n/(n-p)`` factor and the pseudo-inverse).
    """
    dt = np.diff(t)
    if np.allclose(dt, np.median(dt), rtol=0.01):
        return spectral_covariance(J, np.where(m, e, 0.0), mask=m)
    return hac_covariance(J[m], e[m], "andrews", small_sample=True, pseudo_inverse=True)


# --------------------------------------------------------------------------------------
# Derivative model
# --------------------------------------------------------------------------------------
def fit_quasi_steady_time(
    t: NDArray, x: NDArray, y: NDArray, m: NDArray, *, velocity_mps: float, length_m: float
) -> dict:
    """Least squares ``y = bias + C_x x + C_xdot xdot l/2V`` on the masked samples.

    Parameters
    ----------
    t, x, y, m : ndarray
        As returned by :func:`time_data`.
    velocity_mps, length_m : float
        ``V`` [m/s], ``l`` [m].

    Returns
    -------
    dict
        ``bias`` [-], ``c_x``, ``c_xdot`` [per rad] and their standard errors
        ``c_x_se``, ``c_xdot_se`` (:func:`coloured_covariance`).
    """
    X = np.column_stack([np.ones_like(x), x, rate_hat(t, x, velocity_mps, length_m)])
    coef, *_ = np.linalg.lstsq(X[m], y[m], rcond=None)
    cov = coloured_covariance(t, X, y - X @ coef, m)
    bias, c_x, c_xdot = (float(c) for c in coef)
    c_x_se, c_xdot_se = (float(np.sqrt(cov[i, i])) for i in (1, 2))
    return {"bias": bias, "c_x": c_x, "c_xdot": c_xdot, "c_x_se": c_x_se, "c_xdot_se": c_xdot_se}


# --------------------------------------------------------------------------------------
# Aerodynamic transfer function
# --------------------------------------------------------------------------------------
def _fit_time(t, x, xh, y, m, n, rate, k, t_bounds, hold, cov: bool) -> dict:
    """One order: variable projection (gains and bias linear) on ``log T``."""
    lo, hi = t_bounds

    def regressors(Ts):
        cols = [np.ones_like(x), x] + ([xh] if rate else [])
        cols += [lag_response(t, x, T * k, hold) for T in Ts]
        return np.column_stack(cols)

    def vp(logT):
        A = regressors(np.exp(logT))
        coef, *_ = np.linalg.lstsq(A[m], y[m], rcond=None)
        return A, coef

    def vp_resid(logT):
        A, coef = vp(logT)
        return y[m] - A[m] @ coef

    grid = np.linspace(np.log(lo), np.log(hi), 25 if n == 1 else 12)
    combos = ([(g,) for g in grid]) if n == 1 else itertools.combinations(grid, 2)
    best = (np.inf, None)
    for lt in combos:
        r = vp_resid(np.array(lt))
        c = float(r @ r)
        if c < best[0]:
            best = (c, np.array(lt))
    sol = least_squares(
        vp_resid,
        np.clip(best[1], np.log(lo) + 1e-9, np.log(hi) - 1e-9),
        bounds=(np.full(n, np.log(lo)), np.full(n, np.log(hi))),
        method="trf",
    )
    Ts = np.exp(sol.x)
    A, coef = vp(sol.x)
    pred = A @ coef
    nb = 2 + int(rate)
    c_sep = coef[nb:]
    out = {
        "bias": float(coef[0]),
        "c_att": float(coef[1]),
        "c_dot": float(coef[2]) if rate else 0.0,
        "c_sep": c_sep.copy(),
        "T": Ts,
        "rate": rate,
        "pred": pred,
    }
    if cov:
        # full Jacobian: linear regressors, then d y / d T_i = C_sep,i d z_i / d T_i
        dcols = []
        for i, T in enumerate(Ts):
            h = 1e-4 * T
            zp = lag_response(t, x, (T + h) * k, hold)
            zm = lag_response(t, x, (T - h) * k, hold)
            dcols.append(c_sep[i] * (zp - zm) / (2 * h))
        J = np.column_stack([A] + dcols)
        C = coloured_covariance(t, J, y - pred, m)
        # reorder to [c_att, (c_dot), c_sep..., T...] and keep bias separately
        keep = list(range(1, J.shape[1]))
        out["cov"] = C[np.ix_(keep, keep)]
        out["bias_se"] = float(np.sqrt(C[0, 0]))
    return out


def fit_transfer_function_time(
    t: NDArray,
    x: NDArray,
    y: NDArray,
    m: NDArray,
    candidates: list[tuple[int, bool]],
    *,
    velocity_mps: float,
    length_m: float,
    t_bounds: tuple[float, float] | None = None,
    hold: str = "foh",
    n_blocks: int = 4,
) -> tuple[dict, list[dict]]:
    """Output-error fit of the ATF to a time history, the order chosen on held-out blocks.

    Parameters
    ----------
    t, x, y, m : ndarray
        As returned by :func:`time_data`.
    candidates : list of (int, bool)
        Orders ``(n_lags, rate_term)`` to try
        (:func:`~rollpipe.models.atf_fit_freq.order_candidates`).
    velocity_mps, length_m : float
        ``V`` [m/s], ``l`` [m].
    t_bounds : (float, float), optional
        Range of ``T`` [l/2V]; default ``(2 dt, record length)`` in ``l/2V`` units.
    hold : {"foh", "zoh"}
        Discretisation of the lag (:func:`~rollpipe.models.atf_lags.lag_response`).
    n_blocks : int
        With several candidates: contiguous blocks of the fitted samples
        (:func:`~rollpipe.models.blocks.contiguous_blocks`), each held out once; the
        order with the least held-out mean squared residual is chosen.

    Returns
    -------
    fit : dict
        The chosen order fitted on all masked samples: ``bias``, ``bias_se`` [-],
        ``c_att``, ``c_dot`` [per rad], ``c_sep`` [per rad] and ``T`` [l/2V] (arrays,
        in fit order), ``rate``, ``cov`` (order ``[c_att, (c_dot), c_sep..., T...]``),
        ``pred`` (the simulated response [-]) and ``residual_rms`` [-].
    rows : list of dict
        One per candidate (``n_lags``, ``rate_term``, ``score``, ``chosen``), or the one
        order given.

    Notes
    -----
    ``y = bias + C_att x + C_xdot xdot l/2V + sum_i C_sep,i z_i``,
    ``T_i (l/2V) z_i' + z_i = x``. Variable projection: for given ``T`` the gains and the
    bias are linear least squares; ``log T`` is optimised on top. The covariance is the
    sandwich of the full Jacobian (gains and ``T``) on the fitted samples
    (:func:`coloured_covariance`), so coloured residuals are allowed for.
    """
    k = length_m / (2.0 * velocity_mps)
    if t_bounds is None:
        dt = float(np.median(np.diff(t)))
        t_bounds = (2 * dt / k, (t[-1] - t[0]) / k)
    xh = rate_hat(t, x, velocity_mps, length_m)
    cands = list(candidates)
    rows = []
    if len(cands) > 1:
        idx = np.flatnonzero(m)
        blocks = [idx[pos] for pos in contiguous_blocks(idx.size, n_blocks)]
        for n, rate in cands:
            sse = 0.0
            for b in blocks:
                mm = m.copy()
                mm[b] = False
                fit = _fit_time(t, x, xh, y, mm, n, rate, k, t_bounds, hold, cov=False)
                sse += float(np.sum((y[b] - fit["pred"][b]) ** 2))
            rows.append({"n_lags": n, "rate_term": rate, "score": sse / idx.size})
        best = int(np.argmin([r["score"] for r in rows]))
        n, rate = cands[best]
    else:
        n, rate = cands[0]
    f = _fit_time(t, x, xh, y, m, n, rate, k, t_bounds, hold, cov=True)
    for r in rows:
        r["chosen"] = (r["n_lags"], r["rate_term"]) == (n, rate)
    f["residual_rms"] = float(np.sqrt(np.mean((y[m] - f["pred"][m]) ** 2)))
    return f, rows or [{"n_lags": n, "rate_term": rate, "chosen": True}]
