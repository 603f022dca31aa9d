"""Frequency-domain fits of the derivative model and the ATF (weighted least squares).

The data are the measured static and dynamic derivatives versus reduced frequency
``omega_hat`` (a :class:`~rollpipe.physics.oscillation.FrequencyResponse` or the same
arrays), with their standard errors as weights. Here:

- :func:`frequency_data`: the checked arrays of a fit;
- :func:`fit_quasi_steady_frequency`: ``C_x + C_xdot s`` (weighted means);
- :func:`order_candidates`, :func:`fit_transfer_function_frequency`: the ATF for each
  candidate order (variable projection then Levenberg-Marquardt) and the choice among
  them (BIC, AICc or leave-one-frequency-out, eligibility of two lags).

Pure functions on arrays; the estimators of :mod:`rollpipe.models.atf` call them and
keep the results as their fitted state.
"""

from __future__ import annotations

import itertools
import math
import warnings

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from rollpipe.models.atf_forms import transfer_function_response
from rollpipe.physics.oscillation import FrequencyResponse

__all__ = [
    "fit_quasi_steady_frequency",
    "fit_transfer_function_frequency",
    "frequency_data",
    "order_candidates",
]

_NAMES = ["omega_hat", "static_deriv", "dynamic_deriv", "static_se", "dynamic_se"]


def frequency_data(*args, **kwargs) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray, bool]:
    """The arrays of a frequency-domain fit, checked.

    Parameters
    ----------
    *args, **kwargs
        One :class:`~rollpipe.physics.oscillation.FrequencyResponse`, or
        ``omega_hat, static_deriv, dynamic_deriv[, static_se, dynamic_se]`` (positional
        or by name): reduced frequency [-], derivatives [per rad], their standard
        errors [per rad] (optional).

    Returns
    -------
    omega_hat, static, dynamic, static_se, dynamic_se : ndarray
        1-D float arrays of one length; standard errors of 1 where not given.
    known_scale : bool
        Whether both standard errors were given (calibrated weights).

    Raises
    ------
    TypeError
        Without ``omega_hat``, ``static_deriv`` and ``dynamic_deriv``.
    ValueError
        Shapes that differ, or a standard error not finite and > 0.
    """
    if len(args) == 1 and isinstance(args[0], FrequencyResponse):
        fr = args[0]
        vals = [fr.omega_hat, fr.static_deriv, fr.dynamic_deriv, fr.static_se, fr.dynamic_se]
    else:
        if len(args) > 5:
            raise TypeError(f"fit takes at most 5 arrays, got {len(args)}")
        vals = list(args) + [None] * (5 - len(args))
        for i, n in enumerate(_NAMES):
            if n in kwargs:
                vals[i] = kwargs[n]
        if vals[0] is None or vals[1] is None or vals[2] is None:
            raise TypeError(
                "fit needs omega_hat, static_deriv, dynamic_deriv (or a FrequencyResponse)"
            )
    known = vals[3] is not None and vals[4] is not None
    om = np.asarray(vals[0], dtype=float)
    st = np.asarray(vals[1], dtype=float)
    dy = np.asarray(vals[2], dtype=float)
    if not (om.shape == st.shape == dy.shape) or om.ndim != 1:
        raise ValueError(
            f"omega_hat, static and dynamic must be 1-D of one length, got shapes "
            f"{om.shape}, {st.shape}, {dy.shape}"
        )
    ss = np.ones_like(st) if vals[3] is None else np.asarray(vals[3], dtype=float)
    ds = np.ones_like(dy) if vals[4] is None else np.asarray(vals[4], dtype=float)
    if np.any(~(ss > 0)) or np.any(~(ds > 0)):
        raise ValueError("standard errors must be finite and > 0")
    return om, st, dy, ss, ds, known


# --------------------------------------------------------------------------------------
# Derivative model
# --------------------------------------------------------------------------------------
def fit_quasi_steady_frequency(
    omega_hat: NDArray, static: NDArray, dynamic: NDArray, static_se: NDArray, dynamic_se: NDArray
) -> dict:
    """Weighted least squares of ``G(s) = C_x + C_xdot s`` over frequency.

    Parameters
    ----------
    omega_hat, static, dynamic, static_se, dynamic_se : ndarray
        As returned by :func:`frequency_data`.

    Returns
    -------
    dict
        ``c_x``, ``c_x_se``, ``c_xdot``, ``c_xdot_se`` [per rad] and ``chi2`` [-].

    Notes
    -----
    ``Re G = C_x`` and ``Im G / omega_hat = C_xdot`` at every frequency, so the fit is
    the weighted mean (weights ``1/se^2``) of each derivative; standard errors scaled by
    the scatter (reduced chi-square), which is what exposes a frequency dependence the
    model cannot follow.
    """
    out = []
    for v, s in ((static, static_se), (dynamic, dynamic_se)):
        w = 1.0 / s**2
        mean = float(np.sum(w * v) / np.sum(w))
        chi2 = float(np.sum(w * (v - mean) ** 2))
        nu = max(v.size - 1, 1)
        out.append((mean, math.sqrt(chi2 / nu / np.sum(w))))
    (c_x, c_x_se), (c_xdot, c_xdot_se) = out
    chi2 = float(np.sum(((static - c_x) / static_se) ** 2 + ((dynamic - c_xdot) / dynamic_se) ** 2))
    return {"c_x": c_x, "c_x_se": c_x_se, "c_xdot": c_xdot, "c_xdot_se": c_xdot_se, "chi2": chi2}


# --------------------------------------------------------------------------------------
# Aerodynamic transfer function
# --------------------------------------------------------------------------------------
def order_candidates(n_lags: int | str, rate_term: bool | str) -> list[tuple[int, bool]]:
    """The ``(n_lags, rate_term)`` orders an ATF fit tries.

    Parameters
    ----------
    n_lags : {1, 2, "auto"}
        ``"auto"`` tries 1 and 2.
    rate_term : {True, False, "auto"}
        ``"auto"`` tries without and with ``C_xdot s``.

    Returns
    -------
    list of (int, bool)
    """
    ns = [1, 2] if n_lags == "auto" else [int(n_lags)]
    rs = [False, True] if rate_term == "auto" else [bool(rate_term)]
    return list(itertools.product(ns, rs))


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
    """One order: grid over ``log T`` (variable projection), then trust-region LM."""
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
    """Leave-one-frequency-out mean squared weighted error of one order."""
    err = 0.0
    for i in range(om.size):
        keep = np.arange(om.size) != i
        f = _fit_freq(om[keep], st[keep], dy[keep], ss[keep], ds[keep], n, rate, lo, hi)
        g = transfer_function_response(om[i : i + 1], f["c_att"], f["c_dot"], f["c_sep"], f["T"])
        err += float(
            ((g.real[0] - st[i]) / ss[i]) ** 2 + ((g.imag[0] / om[i] - dy[i]) / ds[i]) ** 2
        )
    return err / om.size


def _t_bounds(om: NDArray, t_bounds: tuple[float, float] | None) -> tuple[float, float]:
    """Search range of ``T``: given, or ``(0.05/omega_max, 50/omega_min)``."""
    if t_bounds is not None:
        return float(t_bounds[0]), float(t_bounds[1])
    pos = om[om > 0]
    return 0.05 / pos.max(), 50.0 / pos.min()


def fit_transfer_function_frequency(
    omega_hat: NDArray,
    static: NDArray,
    dynamic: NDArray,
    static_se: NDArray,
    dynamic_se: NDArray,
    candidates: list[tuple[int, bool]],
    *,
    selection: str = "bic",
    t_bounds: tuple[float, float] | None = None,
    known_scale: bool = True,
) -> tuple[dict, list[dict]]:
    """Joint weighted nonlinear least squares of the ATF over frequency, order chosen.

    Parameters
    ----------
    omega_hat, static, dynamic, static_se, dynamic_se : ndarray
        As returned by :func:`frequency_data`.
    candidates : list of (int, bool)
        Orders ``(n_lags, rate_term)`` to try (:func:`order_candidates`).
    selection : {"bic", "aicc", "cv"}
        Order criterion: Schwarz's BIC, corrected AIC, or leave-one-frequency-out
        cross-validation.
    t_bounds : (float, float), optional
        Search range of ``T`` [units of l/2V]; default ``(0.05/omega_max, 50/omega_min)``.
    known_scale : bool
        The standard errors are calibrated (``-2 log L = chi2``); otherwise the noise
        scale is profiled out (``m log(chi2/m)``).

    Returns
    -------
    fit : dict
        The chosen order: ``c_att``, ``c_dot`` [per rad], ``c_sep`` [per rad] and ``T``
        [l/2V] (arrays, in fit order), ``rate``, ``cov`` (order
        ``[c_att, (c_dot), c_sep..., T...]``), ``chi2``, ``n_params``.
    rows : list of dict
        One per candidate: ``n_lags``, ``rate_term``, ``chi2``, ``n_params``, ``score``,
        ``significant``, ``resolved``, ``chosen``.

    Notes
    -----
    First order, per lag: in-phase ``C_att + C_sep/(1 + W^2 T^2)``, quadrature/W
    ``C_xdot - C_sep T/(1 + W^2 T^2)`` (``W = omega_hat``). The weighted residuals of
    both derivatives are minimised jointly. The model is linear in the gains for fixed
    ``T``: a grid over ``log T`` (variable projection) gives the start, then
    Levenberg-Marquardt on all parameters (``log T``). Covariance ``s^2 (J'J)^-1`` with
    ``J`` the weighted Jacobian and ``s^2`` the reduced chi-square. A two-lag candidate
    is only eligible when every lag is significant (gains and ``T`` at least 2 standard
    errors from zero, the two ``T`` apart by 2 combined errors) and resolved by the band
    (``T omega_max >= 0.3``, ``T omega_min <= 10``). With too few frequencies to choose
    (``2 n_freq <= 7``) only one-lag candidates are tried, with a warning.
    """
    om, st, dy, ss, ds = omega_hat, static, dynamic, static_se, dynamic_se
    if om.size < 3:
        raise ValueError(
            f"a transfer-function fit needs at least 3 frequencies, got {om.size} "
            "(a lone sine run gives its derivatives only)"
        )
    lo, hi = _t_bounds(om, t_bounds)
    cands = list(candidates)
    if len(cands) > 1 and 2 * om.size <= 1 + 1 + 4 + 1:
        warnings.warn(
            f"only {om.size} frequencies: too few to choose the order; using 1 lag",
            stacklevel=3,
        )
        cands = [c for c in cands if c[0] == 1]
    rows, fits = [], []
    for n, rate in cands:
        res = _fit_freq(om, st, dy, ss, ds, n, rate, lo, hi)
        fits.append(res)
        p = res["n_params"]
        m = 2 * om.size
        row = {"n_lags": n, "rate_term": rate, "chi2": res["chi2"], "n_params": p}
        if selection == "cv":
            row["score"] = _loo_score(om, st, dy, ss, ds, n, rate, lo, hi)
        else:
            row["score"] = _info_criterion(selection, res["chi2"], m, p, known_scale)
        row["significant"] = _lags_significant(res)
        row["resolved"] = _lags_resolved(res["T"], om)
        rows.append(row)
    eligible = [
        i for i, r in enumerate(rows) if r["n_lags"] == 1 or (r["significant"] and r["resolved"])
    ]
    best = min(eligible, key=lambda i: rows[i]["score"])
    for i, r in enumerate(rows):
        r["chosen"] = i == best
    return fits[best], rows
