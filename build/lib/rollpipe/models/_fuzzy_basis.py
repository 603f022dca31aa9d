"""The rule basis of :class:`~rollpipe.models.fuzzy.FuzzyModel`: scalings and regressors.

A structure (node positions per active input) and the fit data's input scalings fix
the basis: for every sample, the ``2**P`` active rules, their weights (products of
the hat memberships of :mod:`rollpipe.models._membership`) and the standardised
consequent regressors ``zt = [1, z_1..z_d]``. Everything works on the *active*
inputs (constant ones already dropped), in input units.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rollpipe.models._membership import cell_widths, corners, hat_cells, rule_strides


@dataclass(frozen=True)
class Scalings:
    """Input and output scalings of one fit (:func:`scalings`)."""

    #: columns of X that vary (the active inputs), in column order
    active: NDArray[np.intp]
    #: mean and scale of each active input [input units] (0 and 1 without standardising)
    x_mean: NDArray[np.float64]
    x_scale: NDArray[np.float64]
    #: fit-data range of each active input [input units]
    x_min: NDArray[np.float64]
    x_max: NDArray[np.float64]
    #: (weighted) mean and standard deviation of the output [output units]
    y_mean: float
    y_scale: float


def scalings(
    X: NDArray[np.float64],
    y: NDArray[np.float64],
    sample_weight: NDArray[np.float64] | None,
    const_tol: float,
    standardize: bool,
) -> Scalings:
    """Drop constant inputs and scale the rest and the output.

    Parameters
    ----------
    X : ndarray, shape (n, d)
        Inputs [input units].
    y : ndarray, shape (n,)
        Output [output units].
    sample_weight : ndarray, shape (n,), optional
        Row weights of the output's mean and spread (the inputs use all rows).
    const_tol : float
        An input whose range is at most ``const_tol * max(1, max|x|)`` is constant.
    standardize : bool
        Scale the active inputs to zero mean and unit variance (else 0 and 1).
    """
    span = X.max(axis=0) - X.min(axis=0)
    scale = np.maximum(1.0, np.abs(X).max(axis=0))
    active = np.flatnonzero(span > const_tol * scale)
    xa = X[:, active]
    if standardize and active.size:
        x_mean, x_scale = xa.mean(axis=0), xa.std(axis=0)
    else:
        x_mean, x_scale = np.zeros(active.size), np.ones(active.size)
    w = np.ones_like(y) if sample_weight is None else sample_weight
    y_mean = float(np.sum(w * y) / np.sum(w))
    y_scale = float(np.sqrt(np.sum(w * (y - y_mean) ** 2) / np.sum(w))) or 1.0
    return Scalings(active, x_mean, x_scale, xa.min(axis=0), xa.max(axis=0), y_mean, y_scale)


class RuleBasis:
    """Rules and consequent regressors of one structure.

    Parameters
    ----------
    nodes : sequence of array_like
        Strictly increasing node positions of each active input [input units]; an
        input with one node is not in the premise (it enters the consequents only).
    x_mean, x_scale : ndarray, shape (n_active,)
        Input scalings of the consequent regressors ``z = (x - x_mean) / x_scale``.

    Attributes
    ----------
    nodes : list of ndarray
        The node positions, as float arrays.
    premise : list of int
        Active-input indices with two or more nodes (the premise inputs), in order.
    strides : ndarray of int
        C-order strides of the rule grid over the premise inputs.
    n_rules : int
        Number of rules (product of the premise node counts; 1 without a premise).
    n_coef : int
        Consequent coefficients, ``n_rules * (1 + n_active)``.
    """

    def __init__(
        self,
        nodes: Sequence[ArrayLike],
        x_mean: NDArray[np.float64],
        x_scale: NDArray[np.float64],
    ) -> None:
        self.nodes = [np.asarray(t, dtype=float) for t in nodes]
        self.premise = [a for a, t in enumerate(self.nodes) if t.size >= 2]
        counts = [self.nodes[a].size for a in self.premise]
        self.strides = rule_strides(counts)
        self.n_rules = int(np.prod(counts)) if counts else 1
        self.n_coef = self.n_rules * (1 + len(self.nodes))
        self.x_mean, self.x_scale = x_mean, x_scale

    def regressors(
        self, xa: NDArray[np.float64], derivative_of: int | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.intp], NDArray[np.float64]]:
        """Consequent regressors and active rules of every sample.

        Parameters
        ----------
        xa : ndarray, shape (n, n_active)
            Active inputs [input units].
        derivative_of : int, optional
            Premise position ``p`` (index into :attr:`premise`): return the weights'
            derivative with respect to that input [1/input units] instead.

        Returns
        -------
        zt : ndarray, shape (n, 1 + n_active)
            ``[1, z_1..z_d]``, the standardised inputs.
        rules : ndarray of int, shape (n, 2**P)
            Flat indices of the sample's active rules.
        weights : ndarray, shape (n, 2**P)
            Their weights (summing to one per row), or the weight derivatives.
        """
        n = xa.shape[0]
        zt = np.empty((n, 1 + xa.shape[1]))
        zt[:, 0] = 1.0
        zt[:, 1:] = (xa - self.x_mean) / self.x_scale
        cells = [hat_cells(xa[:, a], self.nodes[a]) for a in self.premise]
        rules, weights = corners(cells, self.strides, n, derivative_of)
        return zt, rules, weights

    def widths(self, xa: NDArray[np.float64], span: NDArray[np.float64]) -> NDArray[np.float64]:
        """Width of the cell holding each sample, per active input [input units].

        Parameters
        ----------
        xa : ndarray, shape (n, n_active)
            Active inputs [input units].
        span : ndarray, shape (n_active,)
            Fit-data range of each input [input units]: the width of a linear-only
            input (one node).
        """
        out = np.empty(xa.shape)
        for a, t in enumerate(self.nodes):
            out[:, a] = cell_widths(xa[:, a], t) if t.size >= 2 else span[a]
        return out
