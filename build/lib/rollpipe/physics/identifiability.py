"""How far the data separate a derivative's direction from its kinematic twins.

On the free-to-roll rig the inputs of a roll model are tied: within one run alpha,
beta and phi are functions of phi, ``betadot_hat = sin(alpha) p_hat`` and
``alphadot_hat = (dalpha/dphi) p_hat``. A model's partial derivative along input
``j`` is fixed by the data only where ``x_j`` varies independently of the other
inputs; otherwise the split between twins comes from the model's structure and
damping (DOMAIN.md, "What the data can and cannot tell").

Measure (:func:`twin_identifiability`): at a query point ``z_q``, in inputs
standardised by their spread, over the data near the query (Gaussian weights with
per-input widths tied to the model's cell widths, i.e. at the model's resolution),
look for a *twin relation* ``g(z) ~ 0`` that the data obey and whose slope ``s``
along the direction ``c`` at the query is not zero: such a relation ties ``c`` to
the other directions, and the data cannot tell a change of the model along ``c``
from one along the relation's other terms. The relations tried are the data's
*functions*, one solved for each coordinate in turn:

- ``u = c.(z - z_q)`` as a quadratic function of the coordinates ``v`` orthogonal
  to it (``s = 1``): the variance-inflation view;
- each input ``z_m`` as a quadratic function of the other inputs
  (``g = z_m - f_m``, slope ``s = c_m - grad f_m . c``). This catches the run's own
  ``alpha = f(beta^2)`` (``tan alpha = cos phi tan theta``), which the first misses
  over a roll that crosses wings level because ``beta = +-sqrt(.)`` is not a function
  of alpha there. Its slope along beta is ``-2 k beta``: beta is determined at wings
  level (where the roll stiffness is ``Clbeta sin theta``) and tied to alpha elsewhere.
  Measured on single simulated runs in sustained motion (theta 2-10 deg, campaign fit
  in (alpha, beta, p_hat)): the regression of beta alone gave ``clbeta`` an
  identifiability of 0.52-0.80 where its pointwise RMS error was 18-42 % of the truth
  (truth with a cubic beta term), and 0.05-0.82 where it was 0.5-67 % (linear in beta:
  right only where the searched structure happened to be linear in beta); with the
  solved relations it is 0.03-0.09 on every run. The five runs together: 0.78-0.97,
  errors 3-4 %.

The identifiability in [0, 1] is the smallest mean square of ``g / s`` over the data
(ridge-penalised, below) divided by the variance of ``u`` (the trivial relation), but
no smaller than the unexplained fraction ``1 - R^2`` of the relation's own input (a
loose fit with a steep coefficient ties nothing): 1
when the data move along ``c`` independently of everything else, 0 when some relation
involving ``c`` holds exactly. Only functions count: the union of two runs' curves at
different theta is a (degenerate) quadratic relation, but no coordinate is a function
of the others on it, and the model, smooth across the gap, does separate there.

Kinematic twins only: ``quadratic`` marks the inputs whose products with each other
enter the quadratics (the rig's angles). Products of two rates are left out, so a
*dynamic* relation such as the ellipse ``phi^2/A^2 + p^2/(A w)^2 = 1`` of a steady
limit cycle does not count: the kinematic ``betadot_hat = sin(alpha) p_hat`` needs only
angle x rate products, which stay in.

Ridge: variation below ``negligible`` times the neighbourhood's spread does not
count. Each regression is a ridge regression with penalty ``negligible**2 *
spread**2`` on each non-constant term, the relation's cost carries that penalty on
its coefficients (so near wings level, where the relation above needs ``1/(2 k
beta)``, the penalty takes over), and the value is scaled by ``var_u / (var_u +
that)``, so a direction along which the data near the query barely move (alpha near
phi = 0 in one run) is not determined. Caveat: noise in measured inputs makes twins
look separated (the measure sees scatter, not its cause).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def _complement(c: NDArray[np.float64]) -> NDArray[np.float64]:
    """Orthonormal basis (rows) of the complement of the unit vector ``c``."""
    d = c.size
    q, _ = np.linalg.qr(np.column_stack([c, np.eye(d)]))
    return q[:, 1:d].T


def _quadratic(v: NDArray[np.float64], quad: NDArray[np.bool_]) -> NDArray[np.float64]:
    """``[1, v, v_i v_j]`` per row, the products of two unmarked columns left out."""
    iu, ju = np.triu_indices(v.shape[1])
    keep = quad[iu] | quad[ju]
    iu, ju = iu[keep], ju[keep]
    return np.column_stack([np.ones(v.shape[0]), v, v[:, iu] * v[:, ju]])


def _ridge(
    basis: NDArray[np.float64], target: NDArray[np.float64], w: NDArray[np.float64], eps: float
) -> tuple[NDArray[np.float64], float]:
    """Weighted ridge regression (constant unpenalised): coefficients, mean square residual."""
    bw = basis * w[:, None]
    gram = bw.T @ basis
    diag = np.diag_indices_from(gram)
    gram[diag] += eps
    gram[0, 0] += 1e-12 - eps
    coef = np.linalg.solve(gram, bw.T @ target)
    resid = target - basis @ coef
    return coef, float(w @ resid**2)


def twin_identifiability(
    z_data: NDArray[np.float64],
    z_query: NDArray[np.float64],
    directions: NDArray[np.float64],
    widths: NDArray[np.float64],
    max_neighbours: int = 3000,
    negligible: float = 0.1,
    quadratic: NDArray[np.bool_] | None = None,
) -> NDArray[np.float64]:
    """Identifiability in [0, 1] of each direction at each query point.

    Parameters
    ----------
    z_data : ndarray, shape (n, d)
        Standardised inputs of the fitted data [-].
    z_query : ndarray, shape (q, d)
        Standardised query points [-].
    directions : ndarray, shape (q, k, d)
        ``k`` directions per query in standardised coordinates (any length; a zero
        vector gives 0).
    widths : ndarray, shape (q, d)
        Gaussian neighbourhood widths per input at each query [standardised units].
    max_neighbours : int
        The neighbourhood is cut to this many highest-weight points.
    negligible : float
        Variation below this fraction of the neighbourhood's mean spread (standard
        deviation per input) does not count (module doc). Without it an exactly
        kinematic run makes *every* coordinate a (tiny, nonlinear) function of every
        other, the path tangent included.
    quadratic : ndarray of bool, shape (d,), optional
        Inputs whose products with each other enter the quadratics (default all);
        products of two unmarked inputs are left out (module doc: kinematic twins).

    Returns
    -------
    ndarray, shape (q, k)
        The relative cost of the best twin relation (module doc); 0 where the
        neighbourhood is too small or the data do not move along the direction.
    """
    n, d = z_data.shape
    q, k, _ = directions.shape
    out = np.zeros((q, k))
    quad = np.ones(d, dtype=bool) if quadratic is None else np.asarray(quadratic, dtype=bool)
    n_basis = 1 + (d - 1) + (d - 1) * d // 2
    others = [np.delete(np.arange(d), m) for m in range(d)]
    for i in range(q):
        dz = z_data - z_query[i]
        w = np.exp(-0.5 * np.sum((dz / widths[i]) ** 2, axis=1))
        near = w > 1e-4 * w.max() if w.max() > 0 else np.zeros(n, dtype=bool)
        dz, w = dz[near], w[near]
        if w.size > max_neighbours:
            keep = np.argpartition(w, w.size - max_neighbours)[w.size - max_neighbours :]
            dz, w = dz[keep], w[keep]
        if w.sum() <= 0 or w.sum() ** 2 / np.sum(w**2) < 2 * n_basis:
            continue
        w = w / w.sum()
        # the neighbourhood's own spread sets what "negligible" means
        spread = float(np.sum(w @ (dz - w @ dz) ** 2)) / d
        eps = negligible**2 * spread
        # each input as a function of the others: (gradient of g at the query, cost)
        solved = []
        for m in range(d):
            coef, ms = _ridge(_quadratic(dz[:, others[m]], quad[others[m]]), dz[:, m], w, eps)
            grad = np.zeros(d)
            grad[m] = 1.0
            grad[others[m]] = -coef[1:d]  # the products have no slope at the query
            var_m = float(w @ (dz[:, m] - w @ dz[:, m]) ** 2)
            loose = ms / var_m if var_m > 1e-14 else 1.0
            solved.append((grad, ms + eps * float(coef[1:] @ coef[1:]), loose))
        for j in range(k):
            c = directions[i, j]
            norm = np.linalg.norm(c)
            if norm == 0:
                continue
            c = c / norm
            u = dz @ c
            var_u = float(w @ (u - w @ u) ** 2)
            if var_u <= 1e-14:
                continue
            comp = _complement(c)
            _, best = _ridge(_quadratic(dz @ comp.T, np.abs(comp) @ quad > 0), u, w, eps)
            best /= var_u
            for grad, cost, loose in solved:
                slope = float(grad @ c)
                if slope**2 > 1e-12:
                    # a relation ties c no tighter than it holds for its own input
                    best = min(best, max((cost + eps) / slope**2 / var_u, loose))
            # data that barely move along c do not determine it either
            moving = var_u / (var_u + eps)
            out[i, j] = float(np.clip(best, 0.0, 1.0)) * moving
    return out
