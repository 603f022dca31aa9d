"""Triangular (hat) membership functions, node placement and rule corners.

Private helpers of :mod:`rollpipe.models.fuzzy`. Everything here works on raw
(unstandardised) input values; the nodes are in the input's own units.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

PLACEMENTS = ("uniform", "quantile")


def place_nodes(x: ArrayLike, n_nodes: int, placement: str = "uniform") -> NDArray[np.float64]:
    """Node positions for one input, spanning the range of ``x``.

    Parameters
    ----------
    x : array_like, shape (n,)
        Samples of the input [input units].
    n_nodes : int
        Number of nodes (>= 1). One node means the input is not in the premise.
    placement : {"uniform", "quantile"}
        ``"uniform"``: equally spaced from ``min(x)`` to ``max(x)``.
        ``"quantile"``: at the quantiles ``linspace(0, 1, n_nodes)`` of ``x`` (so the
        end nodes are still the minimum and maximum); if ties make two quantile nodes
        closer than 1e-6 of the range, the uniform nodes are used instead.

    Returns
    -------
    ndarray, shape (n_nodes,)
        Strictly increasing nodes [input units]; ``[mean(x)]`` for one node.
    """
    x = np.asarray(x, dtype=float)
    if n_nodes < 1:
        raise ValueError(f"n_nodes must be >= 1, got {n_nodes}")
    if placement not in PLACEMENTS:
        raise ValueError(f"placement must be one of {PLACEMENTS}, got {placement!r}")
    if n_nodes == 1:
        return np.array([float(np.mean(x))])
    lo, hi = float(np.min(x)), float(np.max(x))
    uniform = np.linspace(lo, hi, n_nodes)
    if placement == "uniform":
        return uniform
    q = np.quantile(x, np.linspace(0.0, 1.0, n_nodes))
    q[0], q[-1] = lo, hi
    if np.min(np.diff(q)) <= 1e-6 * (hi - lo):
        return uniform
    return q


def hat_cells(
    x: NDArray[np.float64], nodes: NDArray[np.float64]
) -> tuple[NDArray[np.intp], NDArray[np.float64], NDArray[np.float64]]:
    """Locate samples in the cells of one input's nodes.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Input values [input units].
    nodes : ndarray, shape (m,), m >= 2
        Strictly increasing nodes.

    Returns
    -------
    lower : ndarray of int, shape (n,)
        Index ``i`` of the cell ``[t_i, t_{i+1}]`` holding each sample (0..m-2).
    mu_upper : ndarray, shape (n,)
        Membership of node ``i+1``; node ``i`` has ``1 - mu_upper``.
    dmu_dx : ndarray, shape (n,)
        Derivative of ``mu_upper`` with respect to ``x`` [1/input units].

    Notes
    -----
    Hat functions: ``mu_i(x) = max(0, 1 - |x - t_i| / h)`` with ``h`` the width of the
    cell on the side of ``x``, so the memberships of each input sum to one (a
    partition of unity). Outside ``[t_0, t_{m-1}]`` the value is clamped to the end
    node (membership derivative zero there), so the model extrapolates with the
    affine consequents of the boundary rules. A sample exactly on an interior node is
    put in the cell to its right, so ``dmu_dx`` is the right-hand derivative there.
    """
    m = nodes.size
    xc = np.clip(x, nodes[0], nodes[-1])
    lower = np.searchsorted(nodes, xc, side="right") - 1
    np.clip(lower, 0, m - 2, out=lower)
    width = nodes[lower + 1] - nodes[lower]
    mu_upper = (xc - nodes[lower]) / width
    inside = (x >= nodes[0]) & (x <= nodes[-1])
    dmu_dx = np.where(inside, 1.0 / width, 0.0)
    return lower, mu_upper, dmu_dx


def cell_widths(x: NDArray[np.float64], nodes: NDArray[np.float64]) -> NDArray[np.float64]:
    """Width of the cell holding each sample [input units] (``nodes`` has >= 2 entries)."""
    lower, _, _ = hat_cells(x, nodes)
    return nodes[lower + 1] - nodes[lower]


def rule_strides(n_nodes: list[int]) -> NDArray[np.intp]:
    """C-order strides of the rule grid over the premise inputs."""
    strides = np.ones(len(n_nodes), dtype=np.intp)
    for j in range(len(n_nodes) - 2, -1, -1):
        strides[j] = strides[j + 1] * n_nodes[j + 1]
    return strides


def corners(
    cells: list[tuple[NDArray[np.intp], NDArray[np.float64], NDArray[np.float64]]],
    strides: NDArray[np.intp],
    n: int,
    derivative_of: int | None = None,
) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """Active rules and their weights (or weight derivatives) for every sample.

    Parameters
    ----------
    cells : list of (lower, mu_upper, dmu_dx)
        :func:`hat_cells` output for each premise input, in premise order.
    strides : ndarray of int
        :func:`rule_strides` of the premise node counts.
    n : int
        Number of samples.
    derivative_of : int, optional
        If given, return ``d w / d x_j`` for premise input ``j`` instead of ``w``.

    Returns
    -------
    rules : ndarray of int, shape (n, 2**P)
        Flat rule index of each of the ``2**P`` corners of the sample's cell.
    weights : ndarray, shape (n, 2**P)
        Rule weights ``w_r = prod_j mu_j`` (they sum to one per row), or their
        derivative with respect to premise input ``derivative_of``.
    """
    rules = np.zeros((n, 1), dtype=np.intp)
    weights = np.ones((n, 1))
    for j, (lower, mu, dmu) in enumerate(cells):
        base = (lower * strides[j])[:, None]
        rules = np.concatenate([rules + base, rules + base + strides[j]], axis=1)
        if derivative_of == j:
            lo_f, hi_f = -dmu, dmu
        else:
            lo_f, hi_f = 1.0 - mu, mu
        weights = np.concatenate([weights * lo_f[:, None], weights * hi_f[:, None]], axis=1)
    return rules, weights
