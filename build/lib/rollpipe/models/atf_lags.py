"""Time-domain pieces of the ATF: exact lag simulation and the nondimensional rate.

Both the estimators' ``simulate`` and the time-domain fits run the lag states
``tau z' + z = x`` on a measured motion (:func:`lag_response`) and the rate term on
``xdot l / 2V`` (:func:`rate_hat`). Pure functions on arrays.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.signal import lfilter

from rollpipe.physics.kinematics import nondim_rate

__all__ = ["lag_response", "rate_hat"]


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


def rate_hat(time_s: ArrayLike, x: ArrayLike, velocity_mps: float, length_m: float) -> NDArray:
    """Nondimensional rate of a sampled motion.

    Parameters
    ----------
    time_s : array_like
        [s], increasing.
    x : array_like
        Motion [rad].
    velocity_mps, length_m : float
        ``V`` [m/s], ``l`` [m].

    Returns
    -------
    ndarray
        ``xdot l / 2V`` [rad] (:func:`~rollpipe.physics.kinematics.nondim_rate`),
        ``xdot`` by second-order central differences (second-order one-sided at the
        ends).
    """
    return nondim_rate(np.gradient(x, time_s, edge_order=2), length_m, velocity_mps)
