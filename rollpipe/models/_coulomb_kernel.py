"""The compiled filter of :mod:`rollpipe.models.coulomb_filter` (numba, built at first use).

Kept apart so that the estimator's module stays readable; see its docstring for the model.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

SQRT2 = math.sqrt(2.0)
SQRT_2_PI = math.sqrt(2.0 / math.pi)


def _filter_py(  # pragma: no cover - compiled by numba (see _kernel)
    y1, y2, Phi, Q, H, r1, r2, x0, P0, nsub, h, ip, fc, nskip, out_v, out_s
):
    """Innovations negative log-likelihood (module doc).

    Between samples ``nsub`` steps of: the bearing (its expected torque over ``h`` on the
    rate's mean, its slope on the covariance), then the linear part exactly (``Phi``,
    ``Q`` for one step ``h``). ``H`` (2, n) maps the states to (encoder, balance). Writes
    the innovations into ``out_v`` (n_samples, 2) and their covariances ``(S00, S01,
    S11)`` into ``out_s`` (n_samples, 3).
    """
    n = y1.size
    ns = x0.size
    x = x0.copy()
    P = P0.copy()
    T = np.zeros((ns, ns))
    xn = np.zeros(ns)
    ph0 = np.zeros(ns)
    ph1 = np.zeros(ns)
    nll = 0.0
    for k in range(n):
        if k > 0:
            for _ in range(nsub):
                if fc > 0.0:
                    s = math.sqrt(max(P[ip, ip], 1e-30))
                    u = x[ip] / (SQRT2 * s)
                    drop = h * fc * math.erf(u)
                    c = 1.0 - min(h * fc * SQRT_2_PI / s * math.exp(-u * u), 1.0)
                    if abs(drop) > abs(x[ip]) and c == 0.0:
                        drop = x[ip]
                    x[ip] -= drop
                    for i in range(ns):
                        P[ip, i] *= c
                        P[i, ip] *= c
                for i in range(ns):
                    acc = 0.0
                    for m in range(ns):
                        acc += Phi[i, m] * x[m]
                    xn[i] = acc
                for i in range(ns):
                    x[i] = xn[i]
                for i in range(ns):
                    for j in range(ns):
                        acc = 0.0
                        for m in range(ns):
                            acc += Phi[i, m] * P[m, j]
                        T[i, j] = acc
                for i in range(ns):
                    for j in range(i, ns):
                        acc = Q[i, j]
                        for m in range(ns):
                            acc += T[i, m] * Phi[j, m]
                        P[i, j] = acc
                        P[j, i] = acc
        m0 = 0.0
        m1 = 0.0
        for i in range(ns):
            a0 = 0.0
            a1 = 0.0
            for j in range(ns):
                a0 += P[i, j] * H[0, j]
                a1 += P[i, j] * H[1, j]
            ph0[i] = a0
            ph1[i] = a1
            m0 += H[0, i] * x[i]
            m1 += H[1, i] * x[i]
        s00 = r1
        s01 = 0.0
        s11 = r2
        for i in range(ns):
            s00 += H[0, i] * ph0[i]
            s01 += H[0, i] * ph1[i]
            s11 += H[1, i] * ph1[i]
        det = s00 * s11 - s01 * s01
        if not (det > 0.0) or not (s00 > 0.0):
            return 1e300
        v0 = y1[k] - m0
        v1 = y2[k] - m1
        i00 = s11 / det
        i01 = -s01 / det
        i11 = s00 / det
        if k >= nskip:
            nll += 0.5 * (math.log(det) + v0 * (i00 * v0 + i01 * v1) + v1 * (i01 * v0 + i11 * v1))
        out_v[k, 0] = v0
        out_v[k, 1] = v1
        out_s[k, 0] = s00
        out_s[k, 1] = s01
        out_s[k, 2] = s11
        for i in range(ns):
            g0 = ph0[i] * i00 + ph1[i] * i01
            g1 = ph0[i] * i01 + ph1[i] * i11
            x[i] += g0 * v0 + g1 * v1
            T[i, 0] = g0
            T[i, 1] = g1
        for i in range(ns):
            for j in range(i, ns):
                val = P[i, j] - (T[i, 0] * ph0[j] + T[i, 1] * ph1[j])
                P[i, j] = val
                P[j, i] = val
    return nll


_KERNEL: list[Any] = []


def _kernel() -> Any:
    """The compiled filter, built at first use (numba's import ~0.3 s)."""
    if not _KERNEL:
        from numba import njit

        _KERNEL.append(njit(cache=True)(_filter_py))
    return _KERNEL[0]
