"""Wing-drop criteria on the roll-stiffness time histories (DOMAIN.md stage 6).

Two criteria, reported side by side:

- :func:`paper_criterion`, the first paper's (its Eq. 4 and conditions 1-2): at a
  point, the relative stiffness ``C_phi = Clphi + Cl_alpha_phi alpha`` has the sign
  *against* the rest of the run (against the sign most points have), and the two
  contributions to Cl, ``Delta(Cl)_alpha_phi`` and ``Delta(Cl)_phi``, have the same
  sign with one of them small (``|.| <= small_cl``, Cl units). The paper gives no
  number for "small"; the default 0.005 is the smallest round value that reproduces
  all of its instants (run 376 at t = 19.74 s has 0.00326 beside 0.00871). Within one
  run these partials are not determined by the data (DOMAIN.md), so this criterion
  inherits the model structure's split.
- :func:`stiffness_against_run`, rollpipe's: the *total* stiffness along the rig's
  path ``K = -dcl_dphi_total``, which one run does determine, has the sign against
  the run, beyond ``n_se`` of its standard error where one is given. A departure of
  the motion from one roll well to another must cross such points (the barrier
  between two wells has ``K < 0``); the classify stage pairs the two.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def majority_sign(values: NDArray[np.float64]) -> float:
    """The sign most finite, nonzero values have (+1 on a tie or with none)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v) & (v != 0)]
    return -1.0 if v.size and np.sum(v < 0) > np.sum(v > 0) else 1.0


def paper_criterion(
    c_phi: NDArray[np.float64],
    dcl_alphaphi: NDArray[np.float64],
    dcl_phi: NDArray[np.float64],
    small_cl: float,
    run_sign: float | None = None,
) -> NDArray[np.bool_]:
    """The paper's wing-drop condition per point (module doc).

    Parameters
    ----------
    c_phi : ndarray
        Relative stiffness ``C_phi`` per point [1/rad].
    dcl_alphaphi, dcl_phi : ndarray
        The contributions ``Delta(Cl)_alpha_phi``, ``Delta(Cl)_phi`` per point [-].
    small_cl : float
        "Small" in Cl units.
    run_sign : float, optional
        The sign of ``C_phi`` over the rest of the run; default the majority sign of
        ``c_phi`` itself.

    Returns
    -------
    ndarray of bool
        True where both conditions hold; False at NaN points.
    """
    c_phi = np.asarray(c_phi, dtype=float)
    a = np.asarray(dcl_alphaphi, dtype=float)
    b = np.asarray(dcl_phi, dtype=float)
    sign = majority_sign(c_phi) if run_sign is None else float(np.sign(run_sign) or 1.0)
    against = np.sign(c_phi) == -sign
    same = np.sign(a) * np.sign(b) > 0
    small = np.minimum(np.abs(a), np.abs(b)) <= small_cl
    out = against & same & small
    return out & np.isfinite(c_phi) & np.isfinite(a) & np.isfinite(b)


def stiffness_against_run(
    stiffness_k: NDArray[np.float64],
    se: NDArray[np.float64] | None = None,
    n_se: float = 2.0,
) -> tuple[NDArray[np.bool_], float]:
    """Points where ``K`` has the sign against the run's majority, beyond ``n_se`` SEs.

    Returns the mask (False at NaN points) and the run's sign of ``K``.
    """
    k = np.asarray(stiffness_k, dtype=float)
    sign = majority_sign(k)
    margin = 0.0 if se is None else n_se * np.nan_to_num(np.asarray(se, dtype=float), nan=0.0)
    return (k * sign < -margin) & np.isfinite(k), sign


def instants(
    t: NDArray[np.float64], flags: NDArray[np.bool_], merge_s: float
) -> list[tuple[float, float]]:
    """Group flagged samples into episodes (gaps up to ``merge_s``): (start, end) times."""
    t = np.asarray(t, dtype=float)
    idx = np.flatnonzero(np.asarray(flags, dtype=bool))
    if idx.size == 0:
        return []
    out: list[tuple[float, float]] = []
    start = prev = t[idx[0]]
    for ti in t[idx[1:]]:
        if ti - prev > merge_s:
            out.append((float(start), float(prev)))
            start = ti
        prev = ti
    out.append((float(start), float(prev)))
    return out
