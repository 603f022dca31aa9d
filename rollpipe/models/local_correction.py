"""A correction of stiffness and damping that may differ along the roll angle (issue 12).

:class:`rollpipe.models.fuzzy_filter.FuzzyFilterML` corrects the equation-error model by one
``dK``, ``dD`` and trim ``c0`` over the whole record. What the turbulence biases is the
split of the moment between the response and the forcing, and on a run that visits
several regions that split is biased differently in each: on a roll-off run (released
at 16 deg, dwelling in the 25 deg well) least squares' damping runs from -0.26 at 12 deg
to +0.06 at 27 deg where the truth is -0.033 to -0.057; a uniform shift fitted over the
transient and the well is a compromise between them (the well's damping 0.72 of the truth
in session 9's grid, where the same shift on the true table gives 0.97).

Here the correction is local: knots ``x_j`` along the roll angle, and

    m(phi)  = cubic Hermite through values ``c_j`` with slopes ``-dK_j`` at the knots
    dD(phi) = piecewise linear through ``dD_j``

added to the table as ``m(phi) + dD(phi) beta p``. At a knot the stiffness correction is
``dK_j`` and the damping's ``dD_j`` exactly; beyond the end knots ``m`` continues with its
end slope and ``dD`` is constant. One knot is the uniform correction (``c0 - dK (phi - x) +
dD beta p``), so the local model nests it and a likelihood-ratio test says whether the
record needs the shape. The knots are the table's own equilibria within the data (where
the targets of a test team sit: wells and barriers) and the data's ends
(:func:`equilibrium_knots`), with knots added evenly into any gap wider than
:data:`MAX_GAP` (:func:`knots_for`). A knot the record barely visits gets a wide standard
error: the correction says so rather than borrowing the shape from the rest of the run.

The table itself is first replaced by its projection onto the same space
(:func:`projection`: least squares over the record's states), so the fitted model is this
module's form everywhere, ``m(phi) + dD(phi) p_hat`` with its parameters the projection's
plus the correction's, and least squares' table is its start. Why (session 13,
docs/IDENTIFICATION.md): least squares' hat memberships over collinear inputs (``phi`` and
``beta`` are one variable on the rig; ``p_hat`` and ``alphadot_hat`` another) put a slope
kink at every node. Two nodes 0.6 deg apart at a wing drop's barrier made a spike, K
-0.144 against -0.011, which no smooth correction can cancel; nodes in ``p_hat`` made the
damping in a well run from +0.041 to +0.074 to -0.015 across the rates, which one damping
per knot cannot undo. And with knots only at the equilibria the shape between them was
least squares', so the barrier's K came with an SE (0.006) that assumed it right. The form
is the quasi-steady one (the moment linear in the rate, with angle-dependent
coefficients), which every model of rollpipe's simulator has.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

#: knots closer than this are merged [rad] (1.5 deg)
MIN_SPACING = math.radians(1.5)
#: the data's ends: these quantiles of the roll angle
END_QUANTILES = (0.005, 0.995)
#: the widest gap between knots [rad] (8 deg: two cubic segments or more between a wing
#: drop's wells and its barrier, 11-14 deg apart in the sample aerodynamics)
MAX_GAP = math.radians(8.0)
#: the projection: weight of the table's grid points within the data's range against the
#: data's samples (a segment the record never visits follows the table)
GRID_WEIGHT = 0.01


def equilibrium_knots(phi_grid: NDArray, moment: NDArray, phi_data: NDArray) -> NDArray:
    """Knots at the zeros of ``moment(phi)`` (the table at ``p = 0``, on ``phi_grid``)
    within the data's ends, and at those ends; any two closer than :data:`MIN_SPACING`
    merged (an equilibrium kept over an end)."""
    lo, hi = np.quantile(np.asarray(phi_data, dtype=float), END_QUANTILES)
    g = np.asarray(phi_grid, dtype=float)
    m = np.asarray(moment, dtype=float)
    s = np.sign(m)
    idx = np.flatnonzero(s[:-1] * s[1:] < 0)
    zeros = [g[i] - m[i] * (g[i + 1] - g[i]) / (m[i + 1] - m[i]) for i in idx]
    zeros += [float(g[i]) for i in np.flatnonzero(s == 0)]  # on a grid point
    eq = sorted(float(z) for z in zeros if lo < z < hi)
    knots: list[float] = []
    for x in eq:
        if not knots or x - knots[-1] >= MIN_SPACING:
            knots.append(x)
    out = []
    if not knots or knots[0] - lo >= MIN_SPACING:
        out.append(float(lo))
    out += knots
    if not knots or hi - knots[-1] >= MIN_SPACING:
        out.append(float(hi))
    return np.array(out)


def fill_knots(knots: NDArray, max_gap: float) -> NDArray:
    """``knots`` (sorted) with knots added evenly into every gap wider than ``max_gap``."""
    x = np.sort(np.asarray(knots, dtype=float))
    if not (max_gap > 0):
        raise ValueError(f"fill_knots: expected a positive max_gap, found {max_gap!r}")
    out = [float(x[0])] if x.size else []
    for b in x[1:]:
        a = out[-1]
        n = max(1, int(math.ceil((b - a) / max_gap - 1e-9)))
        out += [a + (b - a) * k / n for k in range(1, n)] + [float(b)]
    return np.array(out)


def knots_for(
    phi_grid: NDArray, moment: NDArray, phi_data: NDArray, max_gap: float = MAX_GAP
) -> NDArray:
    """The local correction's knots: :func:`equilibrium_knots`, then :func:`fill_knots`."""
    return fill_knots(equilibrium_knots(phi_grid, moment, phi_data), max_gap)


def design(knots: NDArray, phi: NDArray, p_hat: NDArray) -> NDArray:
    """The model ``m(phi) + dD(phi) p_hat`` at the points ``(phi, p_hat)`` is ``design @
    theta`` for the parameters ``theta = [c, dK, dD]`` (n, 3 nk)."""
    nk = len(knots)
    B, _, L, _ = basis(knots, phi)
    return np.hstack([B[:, :nk], -B[:, nk:], L * np.asarray(p_hat, dtype=float)[:, None]])


def projection(
    knots: NDArray, phi: NDArray, p_hat: NDArray, value: NDArray, weight=None
) -> NDArray:
    """The parameters ``[c, dK, dD]`` of the model of this module's form nearest ``value``
    at the points ``(phi, p_hat)``, in least squares with the points' ``weight`` (default
    1)."""
    A = design(knots, np.asarray(phi, dtype=float), np.asarray(p_hat, dtype=float))
    b = np.asarray(value, dtype=float)
    if weight is not None:
        w = np.sqrt(np.asarray(weight, dtype=float))
        A, b = A * w[:, None], b * w
    theta, *_ = np.linalg.lstsq(A, b, rcond=None)
    return theta


def basis(knots: NDArray, phi: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Design matrices at ``phi`` for the parameters ``(c, s)`` of ``m`` (``s_j`` its slope
    at knot j, ``= -dK_j``) and ``d`` of ``dD``: ``(B, B')`` (n, 2 nk) with ``m = B @ [c, s]``,
    ``m' = B' @ [c, s]``; ``(L, L')`` (n, nk) with ``dD = L @ d``, ``dD' = L' @ d``."""
    x = np.asarray(knots, dtype=float)
    ph = np.atleast_1d(np.asarray(phi, dtype=float))
    nk, n = x.size, ph.size
    B = np.zeros((n, 2 * nk))
    Bd = np.zeros((n, 2 * nk))
    L = np.zeros((n, nk))
    Ld = np.zeros((n, nk))
    if nk == 1:
        B[:, 0], B[:, 1], Bd[:, 1], L[:, 0] = 1.0, ph - x[0], 1.0, 1.0
        return B, Bd, L, Ld
    left, right = ph < x[0], ph > x[-1]
    for end, mask in ((0, left), (nk - 1, right)):
        B[mask, end] = 1.0
        B[mask, nk + end] = ph[mask] - x[end]
        Bd[mask, nk + end] = 1.0
        L[mask, end] = 1.0
    inside = ~(left | right)
    j = np.clip(np.searchsorted(x, ph[inside], side="right") - 1, 0, nk - 2)
    h = x[j + 1] - x[j]
    t = (ph[inside] - x[j]) / h
    rows = np.flatnonzero(inside)
    t2, t3 = t * t, t * t * t
    B[rows, j] = 2 * t3 - 3 * t2 + 1
    B[rows, nk + j] = (t3 - 2 * t2 + t) * h
    B[rows, j + 1] = -2 * t3 + 3 * t2
    B[rows, nk + j + 1] = (t3 - t2) * h
    Bd[rows, j] = (6 * t2 - 6 * t) / h
    Bd[rows, nk + j] = 3 * t2 - 4 * t + 1
    Bd[rows, j + 1] = (-6 * t2 + 6 * t) / h
    Bd[rows, nk + j + 1] = 3 * t2 - 2 * t
    L[rows, j] = 1 - t
    L[rows, j + 1] = t
    Ld[rows, j] = -1 / h
    Ld[rows, j + 1] = 1 / h
    return B, Bd, L, Ld


def unpack(theta: NDArray, nk: int) -> tuple[NDArray, NDArray, NDArray]:
    """``(c, dK, dD)`` per knot from the correction's parameters ``[c, dK, dD]``."""
    return theta[:nk], theta[nk : 2 * nk], theta[2 * nk : 3 * nk]


def tables(
    knots: NDArray, theta: NDArray, phi_grid: NDArray, p_grid: NDArray, beta: float
) -> tuple[NDArray, NDArray, NDArray]:
    """The correction on the table's grid: (value, d/dphi, d/dp), each (n_phi, n_p)."""
    nk = len(knots)
    c, dk, dd = unpack(np.asarray(theta, dtype=float), nk)
    B, Bd, L, Ld = basis(knots, phi_grid)
    cs = np.concatenate([c, -dk])
    m, dm = B @ cs, Bd @ cs
    d, dd_phi = L @ dd, Ld @ dd
    p = np.asarray(p_grid, dtype=float)[None, :]
    value = m[:, None] + d[:, None] * beta * p
    d_phi = dm[:, None] + dd_phi[:, None] * beta * p
    d_p = np.repeat(d[:, None] * beta, p.shape[1], axis=1)
    return value, d_phi, d_p


def at(knots: NDArray, phi: float) -> tuple[NDArray, NDArray]:
    """Gradients of the stiffness correction ``-m'(phi)`` and of ``dD(phi)`` with respect
    to the parameters ``[c, dK, dD]`` (3 nk): the correction at ``phi`` and, with the
    parameters' covariance ``C``, its variance ``g' C g``."""
    nk = len(knots)
    _, Bd, L, _ = basis(knots, [phi])
    gk = np.zeros(3 * nk)
    gk[:nk] = -Bd[0, :nk]  # -m' in c
    gk[nk : 2 * nk] = Bd[0, nk:]  # -m' in dK (s = -dK)
    gd = np.zeros(3 * nk)
    gd[2 * nk :] = L[0]
    return gk, gd


class LocalCorrection:
    """A fitted local correction: knots [rad] and parameters ``[c, dK, dD]`` per knot, as a
    function of the roll angle [rad] and the reduced rate ``p_hat`` (= beta p)."""

    def __init__(self, knots, theta, base=None) -> None:
        self.knots = np.asarray(knots, dtype=float)
        self.theta = np.asarray(theta, dtype=float)
        #: the projection's parameters (:func:`projection`): with them the correction is the
        #: whole model (``replaces``), its parameters ``base + theta``; None: it is added
        self.base = None if base is None else np.asarray(base, dtype=float)
        for name, v in (("theta", self.theta), ("base", self.base)):
            if v is not None and (v.size != 3 * self.knots.size or self.knots.size == 0):
                raise ValueError(
                    f"LocalCorrection: expected 3 parameters per knot in {name} "
                    f"({self.knots.size} knots), found {v.size}"
                )

    @property
    def replaces(self) -> bool:
        """Whether this is the whole model (least squares' table projected, then corrected)."""
        return self.base is not None

    def _parts(self, phi):
        theta = self.theta if self.base is None else self.theta + self.base
        c, dk, dd = unpack(theta, self.knots.size)
        B, Bd, L, Ld = basis(self.knots, phi)
        cs = np.concatenate([c, -dk])
        return B @ cs, Bd @ cs, L @ dd, Ld @ dd

    def value(self, phi, p_hat) -> NDArray:
        """The correction's moment [cl] at ``(phi, p_hat)`` (with ``base``: the model's)."""
        m, _, d, _ = self._parts(phi)
        return m + d * np.asarray(p_hat, dtype=float)

    def gradient(self, phi, p_hat) -> tuple[NDArray, NDArray]:
        """``(d/dphi, d/dp_hat)`` of :meth:`value`."""
        _, dm, d, dd = self._parts(phi)
        return dm + dd * np.asarray(p_hat, dtype=float), d

    def as_lists(self) -> tuple[list[float], list[float]]:
        """(knots, theta) as plain lists (the artifact's scalars)."""
        return [float(x) for x in self.knots], [float(v) for v in self.theta]
