"""The compiled filter of :mod:`rollpipe.models.coulomb_filter` (numba, built at first use).

Kept apart so that the estimator's module stays readable; see its docstring for the model.
The same kernel carries a tabulated nonlinear aerodynamic moment ``T(phi, p)`` for
:mod:`rollpipe.models.fuzzy_filter` (the extended Kalman filter of issue 12): a third
operator in the split step, ``p += h ga (T + c0)`` with its Jacobian on the covariance,
and ``T + c0`` with its gradient in the balance's prediction. ``ga = 0`` (:data:`NO_AERO`)
is the linear filter, to the bit. A sample whose encoder reads NaN is predicted through
without an update or a likelihood term (the loop's held-out folds); one whose balance
alone reads NaN (a spike the loop gated) is updated and scored by the encoder alone.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

SQRT2 = math.sqrt(2.0)
SQRT_2_PI = math.sqrt(2.0 / math.pi)


def _bilinear_py(tab, grid, phi, p):  # pragma: no cover - compiled by numba
    """``tab`` at ``(phi, p)``, bilinear on the grid ``(phi0, dphi, p0, dp)``, clamped."""
    u = min(max((phi - grid[0]) / grid[1], 0.0), tab.shape[0] - 1.000001)
    v = min(max((p - grid[2]) / grid[3], 0.0), tab.shape[1] - 1.000001)
    i = int(u)
    j = int(v)
    fu = u - i
    fv = v - j
    a = tab[i, j] * (1.0 - fv) + tab[i, j + 1] * fv
    b = tab[i + 1, j] * (1.0 - fv) + tab[i + 1, j + 1] * fv
    return a * (1.0 - fu) + b * fu


def _filter_py(  # pragma: no cover - compiled by numba (see _kernel)
    y1, y2, Phi, Q, H, r1, r2, x0, P0, nsub, h, ip, fc, nskip, out_v, out_s,
    tab, tab_phi, tab_p, grid, ga, c0,
):  # fmt: skip
    """Innovations negative log-likelihood (module doc).

    Between samples ``nsub`` steps of: the aerodynamic table where ``ga != 0`` (``p +=
    h ga (T(phi, p) + c0)``, the covariance through its Jacobian ``T_phi, T_p``), the
    bearing (its expected torque over ``h`` on the rate's mean, its slope on the
    covariance), then the linear part exactly (``Phi``, ``Q`` for one step ``h``). ``H``
    (2, n) maps the states to (encoder, balance); the balance also reads ``T + c0``
    (linearised at the prediction). Writes the innovations into ``out_v`` (n_samples, 2)
    and their covariances ``(S00, S01, S11)`` into ``out_s`` (n_samples, 3).
    """
    n = y1.size
    ns = x0.size
    x = x0.copy()
    P = P0.copy()
    T = np.zeros((ns, ns))
    xn = np.zeros(ns)
    ph0 = np.zeros(ns)
    ph1 = np.zeros(ns)
    h1 = np.zeros(ns)
    nll = 0.0
    for k in range(n):
        if k > 0:
            for _ in range(nsub):
                if ga != 0.0:
                    g0 = h * ga * _bilinear(tab_phi, grid, x[0], x[ip])
                    g1 = h * ga * _bilinear(tab_p, grid, x[0], x[ip])
                    x[ip] += h * ga * (_bilinear(tab, grid, x[0], x[ip]) + c0)
                    # P <- G P G', G = I + e_ip (g0 e_0 + g1 e_ip)'
                    for i in range(ns):
                        xn[i] = P[ip, i] + g0 * P[0, i] + g1 * P[ip, i]
                    for i in range(ns):
                        P[ip, i] = xn[i]
                    for i in range(ns):
                        xn[i] = P[i, ip] + g0 * P[i, 0] + g1 * P[i, ip]
                    for i in range(ns):
                        P[i, ip] = xn[i]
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
            h1[i] = H[1, i]
        if ga != 0.0:
            m1 += _bilinear(tab, grid, x[0], x[ip]) + c0
            h1[0] += _bilinear(tab_phi, grid, x[0], x[ip])
            h1[ip] += _bilinear(tab_p, grid, x[0], x[ip])
        for i in range(ns):
            a0 = 0.0
            a1 = 0.0
            for j in range(ns):
                a0 += P[i, j] * H[0, j]
                a1 += P[i, j] * h1[j]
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
            s11 += h1[i] * ph1[i]
        det = s00 * s11 - s01 * s01
        if not (det > 0.0) or not (s00 > 0.0):
            return 1e300
        v0 = y1[k] - m0
        v1 = y2[k] - m1
        if v0 == v0 and not (v1 == v1):
            # the balance alone missing (a gated spike): the encoder's scalar update and
            # likelihood term; a zero balance innovation of unit variance, uncorrelated,
            # leaves the scoring's sums of the balance untouched
            if k >= nskip:
                nll += 0.5 * (math.log(s00) + v0 * v0 / s00)
            out_v[k, 0] = v0
            out_v[k, 1] = 0.0
            out_s[k, 0] = s00
            out_s[k, 1] = 0.0
            out_s[k, 2] = 1.0
            for i in range(ns):
                T[i, 0] = ph0[i] / s00
                x[i] += T[i, 0] * v0
            for i in range(ns):
                for j in range(i, ns):
                    val = P[i, j] - T[i, 0] * ph0[j]
                    P[i, j] = val
                    P[j, i] = val
            continue
        if not (v0 == v0 and v1 == v1):
            # a missing sample (NaN): predict through it, no update, no likelihood term;
            # unit covariances and zero innovations leave the scoring's sums untouched
            out_v[k, 0] = 0.0
            out_v[k, 1] = 0.0
            out_s[k, 0] = 1.0
            out_s[k, 1] = 0.0
            out_s[k, 2] = 1.0
            continue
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
_bilinear = _bilinear_py

#: the kernel's last six arguments for the linear filter: no aerodynamic table
NO_AERO = (
    np.zeros((2, 2)),
    np.zeros((2, 2)),
    np.zeros((2, 2)),
    np.array([0.0, 1.0, 0.0, 1.0]),
    0.0,
    0.0,
)


def _kernel() -> Any:
    """The compiled filter, built at first use (numba's import ~0.3 s)."""
    if not _KERNEL:
        from numba import njit

        global _bilinear  # the kernel calls the compiled one
        _bilinear = njit(inline="always")(_bilinear_py)
        _KERNEL.append(njit(cache=True)(_filter_py))
    return _KERNEL[0]
