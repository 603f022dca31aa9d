"""Fisher scoring on an innovations likelihood (the filter-error method's Gauss-Newton).

``run(z) -> (nll, v, S)`` evaluates a Kalman filter at the parameters ``z``: the negative
log-likelihood, the innovations ``v`` (n, 2) and their covariances ``S`` as (S00, S01,
S11) (n, 3). Maine & Iliff (NASA RP-1138, ch. 5) and Jategaonkar (*Flight Vehicle System
Identification*, ch. 5): the sensitivities of ``v`` and ``S`` by finite differences, one
filter pass per parameter; the Fisher information from them is also the Cramer-Rao
covariance's inverse at the optimum.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def scoring(run, z0: NDArray, iterations: int = 30, tol: float = 1e-6):
    """Fisher scoring on the innovations likelihood (Maine & Iliff's filter-error
    Gauss-Newton with the covariance terms): per iteration one filter pass per
    parameter for forward-difference sensitivities of the innovations ``v`` and their
    covariances ``S``; information ``sum dv' S^-1 dv + tr(S^-1 dS S^-1 dS) / 2``,
    gradient from the same sensitivities; Levenberg-Marquardt damping, a step kept
    only where the likelihood falls. Returns (z, nll, information, converged)."""
    z = np.asarray(z0, dtype=float).copy()
    f, v, sv = run(z)
    lam = 1e-3
    converged = False
    info = np.eye(z.size)
    for _ in range(iterations):
        grad, info = information(run, z, v, sv)
        step = None
        for _ in range(12):
            M = info + lam * np.diag(np.diag(info))
            try:
                cand = z - np.linalg.solve(M, grad)
            except np.linalg.LinAlgError:
                lam *= 10.0
                continue
            fc_, vc, sc = run(cand)
            if fc_ < f:
                step = cand
                break
            lam *= 10.0
        if step is None:
            converged = bool(np.sqrt(grad @ np.linalg.pinv(info) @ grad) < 1e-2)
            break
        dz = step - z
        improvement = f - fc_
        z, f, v, sv = step, fc_, vc, sc
        lam = max(lam / 10.0, 1e-6)
        if improvement < tol * max(1.0, abs(f)) or float(np.max(np.abs(dz))) < 1e-5:
            converged = True
            break
    grad, info = information(run, z, v, sv)
    return z, f, info, converged


def information(run, z, v, sv, step: float = 1e-5):
    """Gradient and Fisher information of the nll at ``z`` (see :meth:`_scoring`)."""
    det = sv[:, 0] * sv[:, 2] - sv[:, 1] ** 2
    inv = np.stack([sv[:, 2] / det, -sv[:, 1] / det, sv[:, 0] / det], axis=1)
    dv, ds = [], []
    for i in range(z.size):
        zi = z.copy()
        hi = step * max(1.0, abs(z[i]))
        zi[i] += hi
        _, vi, si = run(zi)
        dv.append((vi - v) / hi)
        ds.append((si - sv) / hi)

    def quad(x, y):  # x' S^-1 y per sample
        return x[:, 0] * (inv[:, 0] * y[:, 0] + inv[:, 1] * y[:, 1]) + x[:, 1] * (
            inv[:, 1] * y[:, 0] + inv[:, 2] * y[:, 1]
        )

    def mat(d):  # S^-1 dS as (n, 2, 2)
        m = np.empty((d.shape[0], 2, 2))
        S_inv = np.stack(
            [np.stack([inv[:, 0], inv[:, 1]], 1), np.stack([inv[:, 1], inv[:, 2]], 1)], 1
        )
        dS = np.stack([np.stack([d[:, 0], d[:, 1]], 1), np.stack([d[:, 1], d[:, 2]], 1)], 1)
        m[:] = S_inv @ dS
        return m

    ms = [mat(d) for d in ds]
    w = np.stack(
        [inv[:, 0] * v[:, 0] + inv[:, 1] * v[:, 1], inv[:, 1] * v[:, 0] + inv[:, 2] * v[:, 1]],
        axis=1,
    )  # S^-1 v
    p = z.size
    grad = np.empty(p)
    info = np.empty((p, p))
    for i in range(p):
        dSi = np.stack(
            [np.stack([ds[i][:, 0], ds[i][:, 1]], 1), np.stack([ds[i][:, 1], ds[i][:, 2]], 1)], 1
        )
        wSw = np.einsum("na,nab,nb->n", w, dSi, w)
        grad[i] = float(
            np.sum(np.sum(dv[i] * w, axis=1) + 0.5 * np.trace(ms[i], axis1=1, axis2=2) - 0.5 * wSw)
        )
        for j in range(i, p):
            val = float(
                np.sum(quad(dv[i], dv[j])) + 0.5 * np.sum(np.einsum("nab,nba->n", ms[i], ms[j]))
            )
            info[i, j] = info[j, i] = val
    return grad, info
