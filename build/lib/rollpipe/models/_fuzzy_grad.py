"""Partial derivatives of a Takagi-Sugeno model on its rule basis (active inputs only)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from rollpipe.models._fuzzy_basis import RuleBasis


def gradient_analytic(
    basis: RuleBasis, coef: NDArray[np.float64], y_scale: float, xa: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``dy/dx`` of the active inputs ``xa`` (n, n_active), exact.

    Parameters
    ----------
    basis : RuleBasis
    coef : ndarray, shape (n_rules, 1 + n_active)
        Rule consequents in standardised units.
    y_scale : float
        Output scale [output units].
    xa : ndarray, shape (n, n_active)
        Active inputs [input units].

    Returns
    -------
    ndarray, shape (n, n_active)
        [output units / input units].

    Notes
    -----
    ``y = ybar + s_y sum_r w_r(x) f_r(z)``, so
    ``dy/dx_j = s_y [sum_r w_r c_rj / s_j + sum_r (dw_r/dx_j) f_r]``; the second sum
    only for premise inputs, with ``dw_r/dx_j`` the product of memberships with input
    ``j``'s hat replaced by its slope (right-hand on an interior node, zero outside
    the node range).
    """
    zt, rules, weights = basis.regressors(xa)
    n, q = zt.shape
    local = np.empty(rules.shape)
    slope = np.zeros((n, q - 1))
    for k in range(rules.shape[1]):
        c = coef[rules[:, k]]
        local[:, k] = np.einsum("ij,ij->i", c, zt)
        slope += weights[:, k, None] * c[:, 1:]
    grad = slope / basis.x_scale
    for p, a in enumerate(basis.premise):
        _, _, dweights = basis.regressors(xa, derivative_of=p)
        grad[:, a] += np.einsum("ik,ik->i", dweights, local)
    return y_scale * grad


def gradient_central(
    predict: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    basis: RuleBasis,
    widths: NDArray[np.float64],
    xa: NDArray[np.float64],
    rel_step: float,
) -> NDArray[np.float64]:
    """``dy/dx`` of the active inputs by central differences of the model output.

    Parameters
    ----------
    predict : callable
        Model output [output units] at active inputs, shape (n, n_active) -> (n,).
    basis : RuleBasis
        For the end nodes of the premise inputs.
    widths : ndarray, shape (n, n_active)
        Local cell widths (:meth:`RuleBasis.widths`) [input units].
    xa : ndarray, shape (n, n_active)
        Active inputs [input units].
    rel_step : float
        Step ``h`` as a fraction of the local cell width.

    Notes
    -----
    Within ``h`` of an end node the stencil stops at the node (one-sided there), so
    it never reaches into the clamped extrapolation.
    """
    grad = np.empty_like(xa)
    for a in range(xa.shape[1]):
        t = basis.nodes[a]
        x = xa[:, a]
        h = rel_step * widths[:, a]
        if t.size >= 2:
            hi = np.where(x <= t[-1], np.minimum(x + h, t[-1]), x + h)
            lo = np.where(x >= t[0], np.maximum(x - h, t[0]), x - h)
        else:
            hi, lo = x + h, x - h
        up, dn = xa.copy(), xa.copy()
        up[:, a], dn[:, a] = hi, lo
        grad[:, a] = (predict(up) - predict(dn)) / (hi - lo)
    return grad
