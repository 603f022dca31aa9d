"""Comparison of the derivative model and the ATF: held-out time blocks, the cross plot.

- :func:`holdout_time_rms`: residual RMS of time-domain fits on contiguous held-out
  time blocks (block cross-validation, the motion known throughout);
- :class:`CrossPlotEstimate`, :func:`cross_plot_estimate`: the paper's graphical
  estimate (Eq. 21), dynamic against static derivative, a line of slope ``-T`` for one
  lag without a rate term.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from rollpipe.models.atf import QuasiSteadyModel, TransferFunctionModel
from rollpipe.models.blocks import contiguous_blocks

__all__ = ["CrossPlotEstimate", "cross_plot_estimate", "holdout_time_rms"]


# --------------------------------------------------------------------------------------
# Held-out time-domain comparison
# --------------------------------------------------------------------------------------
def holdout_time_rms(
    time_s: ArrayLike,
    motion_rad: ArrayLike,
    response: ArrayLike,
    models: dict[str, Callable[[], QuasiSteadyModel | TransferFunctionModel]],
    *,
    velocity_mps: float,
    length_m: float,
    n_blocks: int = 5,
) -> dict[str, dict]:
    """Residual RMS of time-domain fits on contiguous held-out time blocks.

    Parameters
    ----------
    time_s, motion_rad, response : array_like
        Time [s], motion [rad], response [-].
    models : dict
        Name to a factory returning an unfitted model (``fit_time`` is used).
    velocity_mps, length_m : float
        ``V`` [m/s], ``l`` [m].
    n_blocks : int
        Number of contiguous blocks; each is held out once (block cross-validation).

    Returns
    -------
    dict
        Per model: ``rms`` (over all held-out samples) [-], ``block_rms`` (list), and
        ``models`` (the fitted models, one per fold).

    Notes
    -----
    The motion is known throughout, so each model is simulated over the whole record
    and only the response samples of the held-out block are hidden from the fit.
    """
    t = np.asarray(time_s, dtype=float)
    x = np.asarray(motion_rad, dtype=float)
    y = np.asarray(response, dtype=float)
    blocks = contiguous_blocks(t.size, n_blocks)
    out: dict[str, dict] = {}
    for name, make in models.items():
        sse, cnt, brms, fitted = 0.0, 0, [], []
        for b in blocks:
            mask = np.ones(t.size, dtype=bool)
            mask[b] = False
            mdl = make().fit_time(t, x, y, velocity_mps=velocity_mps, length_m=length_m, mask=mask)
            pred = mdl.simulate(t, x, velocity_mps=velocity_mps, length_m=length_m)
            e = y[b] - pred[b]
            e = e[np.isfinite(e)]
            sse += float(e @ e)
            cnt += e.size
            brms.append(float(np.sqrt(np.mean(e**2))))
            fitted.append(mdl)
        out[name] = {"rms": math.sqrt(sse / max(cnt, 1)), "block_rms": brms, "models": fitted}
    return out


# --------------------------------------------------------------------------------------
# Cross plot (the paper's Eq. 21)
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CrossPlotEstimate:
    """Line ``dynamic = slope * static + intercept`` and what it implies.

    Attributes
    ----------
    time_constant, time_constant_se : float
        ``T = -slope`` and its standard error [units of l/2V].
    c_att, c_att_se : float
        Intercept on the static axis ``C_att = -intercept / slope`` [per rad].
    slope, intercept : float
        The fitted line.
    """

    time_constant: float
    time_constant_se: float
    c_att: float
    c_att_se: float
    slope: float
    intercept: float


def cross_plot_estimate(
    static_deriv: ArrayLike, dynamic_deriv: ArrayLike, dynamic_se: ArrayLike | None = None
) -> CrossPlotEstimate:
    """The paper's cross-plot estimate of a single lag (no rate term).

    Parameters
    ----------
    static_deriv, dynamic_deriv : array_like
        Measured derivatives at several frequencies [per rad].
    dynamic_se : array_like, optional
        Standard errors of the dynamic derivatives (weights ``1/se^2``).

    Returns
    -------
    CrossPlotEstimate

    Notes
    -----
    First-order lag with ``C_xdot = 0`` (Eq. 21):
    ``C_xdot,Omega = -T (C_x,Omega - C_att)``, a straight line of slope ``-T`` crossing
    the static axis at ``C_att``. Weighted least squares of dynamic on static; the
    standard error of ``C_att`` by the delta method. Errors in the static derivative are
    ignored (as in the paper's graphical method), so with noisy static derivatives the
    slope is biased toward zero (attenuation).
    """
    x = np.asarray(static_deriv, dtype=float)
    y = np.asarray(dynamic_deriv, dtype=float)
    w = np.ones_like(y) if dynamic_se is None else 1.0 / np.asarray(dynamic_se, float) ** 2
    A = np.column_stack([x, np.ones_like(x)])
    sw = np.sqrt(w)
    coef, *_ = np.linalg.lstsq(A * sw[:, None], y * sw, rcond=None)
    r = (y - A @ coef) * sw
    dof = max(x.size - 2, 1)
    cov = np.linalg.pinv((A * sw[:, None]).T @ (A * sw[:, None])) * float(r @ r) / dof
    b, a = coef
    T = -b
    c_att = -a / b
    grad = np.array([a / b**2, -1.0 / b])
    return CrossPlotEstimate(
        time_constant=float(T),
        time_constant_se=float(np.sqrt(cov[0, 0])),
        c_att=float(c_att),
        c_att_se=float(np.sqrt(grad @ cov @ grad)),
        slope=float(b),
        intercept=float(a),
    )
