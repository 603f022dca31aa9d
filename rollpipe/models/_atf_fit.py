"""Fitting internals of :mod:`rollpipe.models.atf`: exact lag simulation, frequency- and
time-domain least squares, order-choice criteria. Pure functions on arrays."""

from __future__ import annotations

import itertools
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares
from scipy.signal import lfilter

from rollpipe.physics.stats import hac_covariance, spectral_covariance


def model_response(om: ArrayLike, c_att: float, c_dot: float, c_sep, T) -> NDArray:
    """``G(i om) = C_att + C_xdot i om + sum_i C_sep,i / (1 + i om T_i)`` [per rad]."""
    s = 1j * np.asarray(om, dtype=float)
    g = c_att + c_dot * s
    for c, t in zip(np.atleast_1d(c_sep), np.atleast_1d(T), strict=True):
        g = g + c / (1.0 + t * s)
    return g


# --------------------------------------------------------------------------------------
# Time-domain pieces
# --------------------------------------------------------------------------------------
def lag_response(time_s: ArrayLike, x: ArrayLike, tau_s: float, hold: str = "foh") -> NDArray:
    """Exact discrete response of ``tau z' + z = x`` to a sampled input.

    Parameters
    ----------
    time_s : array_like
        [s], increasing (uniform or not).
    x : array_like
        Input samples [any unit].
    tau_s : float
        Time constant [s], > 0.
    hold : {"foh", "zoh"}
        Input between samples: piecewise linear (first-order hold, default) or
        piecewise constant (zero-order hold).

    Returns
    -------
    z : ndarray
        Lag state [unit of x], starting in steady state ``z_0 = x_0``.

    Notes
    -----
    With ``a = exp(-h/tau)`` over a step ``h``: ZOH ``z+ = a z + (1-a) x_k``; FOH
    ``z+ = a z + (1-c) x_{k+1} + (c-a) x_k``, ``c = tau (1-a)/h``. Both are exact for
    their hold, not approximations of the ODE.
    """
    t = np.asarray(time_s, dtype=float)
    xx = np.asarray(x, dtype=float)
    h = np.diff(t)
    if tau_s <= 0:
        raise ValueError(f"tau_s must be > 0, got {tau_s!r}")
    hm = float(np.median(h))
    z = np.empty_like(xx)
    if np.allclose(h, hm, rtol=1e-6):
        a = math.exp(-hm / tau_s)
        if hold == "foh":
            c = tau_s * (1.0 - a) / hm
            b = [1.0 - c, c - a]
        elif hold == "zoh":
            b = [0.0, 1.0 - a]
        else:
            raise ValueError(f"hold must be 'foh' or 'zoh', got {hold!r}")
        # direct form II transposed: z_0 = b0 x_0 + zi, so zi = (1 - b0) x_0 starts steady
        zi = np.array([xx[0] * (1.0 - b[0])])
        z, _ = lfilter(b, [1.0, -a], xx, zi=zi)
        return z
    a = np.exp(-h / tau_s)
    z[0] = xx[0]
    if hold == "foh":
        c = tau_s * (1.0 - a) / h
        for k in range(h.size):
            z[k + 1] = a[k] * z[k] + (1 - c[k]) * xx[k + 1] + (c[k] - a[k]) * xx[k]
    elif hold == "zoh":
        for k in range(h.size):
            z[k + 1] = a[k] * z[k] + (1 - a[k]) * xx[k]
    else:
        raise ValueError(f"hold must be 'foh' or 'zoh', got {hold!r}")
    return z


def _rate_hat(time_s: NDArray, x: NDArray, velocity_mps: float, length_m: float) -> NDArray:
    """Nondimensional rate ``xdot l / 2V`` by second-order central differences."""
    return np.gradient(x, time_s, edge_order=2) * length_m / (2.0 * velocity_mps)


# --------------------------------------------------------------------------------------
# Fitting internals
# --------------------------------------------------------------------------------------
def _lag_basis(om: NDArray, Ts: ArrayLike) -> tuple[NDArray, NDArray]:
    """Static and dynamic parts of ``1/(1 + i W T)`` per lag: shapes (n_freq, n_lag)."""
    T = np.asarray(Ts, dtype=float)[None, :]
    d = 1.0 + (om[:, None] * T) ** 2
    return 1.0 / d, -T / d


def _design_freq(om, ss, ds, Ts, rate):
    bs, bd = _lag_basis(om, Ts)
    one, zero = np.ones_like(om), np.zeros_like(om)
    cols_s = [one] + ([zero] if rate else []) + list(bs.T)
    cols_d = [zero] + ([one] if rate else []) + list(bd.T)
    A = np.vstack([np.column_stack(cols_s) / ss[:, None], np.column_stack(cols_d) / ds[:, None]])
    return A


def _fit_freq(om, st, dy, ss, ds, n, rate, lo, hi) -> dict:
    b = np.concatenate([st / ss, dy / ds])

    def vp_cost(logT):
        A = _design_freq(om, ss, ds, np.exp(logT), rate)
        coef, *_ = np.linalg.lstsq(A, b, rcond=None)
        r = b - A @ coef
        return float(r @ r), coef

    grid = np.linspace(np.log(lo), np.log(hi), 80 if n == 1 else 30)
    best = (np.inf, None, None)
    combos = ([(g,) for g in grid]) if n == 1 else itertools.combinations(grid, 2)
    for lt in combos:
        c, coef = vp_cost(np.array(lt))
        if c < best[0]:
            best = (c, np.array(lt), coef)
    _, lt0, coef0 = best
    k = 1 + int(rate)
    p0 = np.concatenate([coef0, lt0])

    def resid(p):
        lin, lt = p[: k + n], p[k + n :]
        A = _design_freq(om, ss, ds, np.exp(lt), rate)
        return A @ lin - b

    lb = np.concatenate([np.full(k + n, -np.inf), np.full(n, np.log(lo) - 2)])
    ub = np.concatenate([np.full(k + n, np.inf), np.full(n, np.log(hi) + 2)])
    p0 = np.clip(p0, lb + 1e-9, ub - 1e-9)
    sol = least_squares(resid, p0, bounds=(lb, ub), x_scale="jac", method="trf")
    p = sol.x
    r = sol.fun
    chi2 = float(r @ r)
    m = b.size
    npar = p.size
    J = sol.jac.copy()
    T = np.exp(p[k + n :])
    J[:, k + n :] = J[:, k + n :] / T[None, :]  # d/dT = d/dlogT / T
    s2 = chi2 / max(m - npar, 1)
    cov = np.linalg.pinv(J.T @ J) * s2
    return {
        "c_att": p[0],
        "c_dot": p[1] if rate else 0.0,
        "c_sep": p[k : k + n].copy(),
        "T": T,
        "rate": rate,
        "cov": cov,
        "chi2": chi2,
        "n_params": npar,
    }


def _lags_significant(res: dict, z: float = 2.0) -> bool:
    """Every lag gain and time constant at least ``z`` standard errors from zero, and
    distinct lags (time constants apart by more than their combined errors)."""
    n = len(res["T"])
    k = 1 + int(res["rate"])
    se = np.sqrt(np.clip(np.diag(res["cov"]), 0, None))
    c_se, t_se = se[k : k + n], se[k + n : k + 2 * n]
    if np.any(np.abs(res["c_sep"]) < z * c_se) or np.any(res["T"] < z * t_se):
        return False
    if n == 2 and abs(res["T"][0] - res["T"][1]) < z * math.hypot(*t_se):
        return False
    return True


def _lags_resolved(Ts: NDArray, om: NDArray) -> bool:
    """Every lag's corner ``1/T`` inside the tested band widened by about a decade below
    (``T omega_max >= 0.3``) and above (``T omega_min <= 10``); a faster lag acts as an
    extra gain plus a rate term over the band and cannot be told from ``C_xdot s``."""
    pos = om[om > 0]
    return bool(np.all(Ts * pos.max() >= 0.3) and np.all(Ts * pos.min() <= 10.0))


def _info_criterion(kind: str, chi2: float, m: int, p: int, known_scale: bool) -> float:
    # known_scale: the weights are calibrated standard errors, -2 log L = chi2;
    # otherwise the common noise scale is profiled out, -2 log L = m log(chi2/m)
    ll = chi2 if known_scale else m * math.log(max(chi2, 1e-300) / m)
    if kind == "bic":
        return ll + p * math.log(m)
    # AICc
    return ll + 2 * p + (2 * p * (p + 1)) / max(m - p - 1, 1)


def _loo_score(om, st, dy, ss, ds, n, rate, lo, hi) -> float:
    err = 0.0
    for i in range(om.size):
        keep = np.arange(om.size) != i
        f = _fit_freq(om[keep], st[keep], dy[keep], ss[keep], ds[keep], n, rate, lo, hi)
        g = model_response(om[i : i + 1], f["c_att"], f["c_dot"], f["c_sep"], f["T"])
        err += float(
            ((g.real[0] - st[i]) / ss[i]) ** 2 + ((g.imag[0] / om[i] - dy[i]) / ds[i]) ** 2
        )
    return err / om.size


def _coloured_cov(t: NDArray, J: NDArray, e: NDArray, m: NDArray) -> NDArray:
    """Parameter covariance allowing for coloured residuals: the spectral sandwich on a
    uniform grid, Newey-West (Andrews bandwidth) otherwise."""
    dt = np.diff(t)
    if np.allclose(dt, np.median(dt), rtol=0.01):
        return spectral_covariance(J, np.where(m, e, 0.0), mask=m)
    return hac_covariance(J[m], e[m], "andrews", small_sample=True, pseudo_inverse=True)


def _fit_time(t, x, xh, y, m, n, rate, k, t_bounds, hold, cov: bool) -> dict:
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
        C = _coloured_cov(t, J, y - pred, m)
        # reorder to [c_att, (c_dot), c_sep..., T...] and keep bias separately
        keep = list(range(1, J.shape[1]))
        out["cov"] = C[np.ix_(keep, keep)]
        out["bias_se"] = float(np.sqrt(C[0, 0]))
    return out
