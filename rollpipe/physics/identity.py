"""The balance-vs-inertia identity: which rig effect the measurement carries.

On the free-to-roll rig ``I_true phi'' = qbar S b Cl_aero - T_friction``, and the
balance reads ``Cl_balance(t) = Cl_aero(t - tau)`` (a lag ``tau`` between balance and
encoder). With the metadata inertia ``I``, the residual of the ideal identity

    r = I phi'' - qbar S b Cl_balance
      = (I - I_true) phi'' - T_friction + qbar S b tau dCl_balance/dt   (first order in tau)

is regressed on the four candidate terms

| term | regressor | parameter |
|---|---|---|
| inertia error | ``phi''`` | ``ixx_ratio = I_true / I = 1 - a / I`` |
| Coulomb friction | ``-sign(p) N`` | ``mu r`` [m] (N: radial load) |
| viscous friction | ``-p`` | ``c_v`` [N m s] |
| time skew | ``qbar S b dCl_balance/dt`` | ``tau`` [s] (balance behind the encoder: > 0) |

plus a constant (a balance zero offset). The aerodynamic model does not enter: an
aerodynamic effect (a lag, a missing variable, a stiffness change) is measured by the
balance and leaves the identity intact, which is how the identity separates an
inertia error from a stiffness change, and a skew from aerodynamic damping, where a
simulation alone confounds them (DOMAIN.md). On a pure single-frequency cycle the
skew and viscous regressors are nearly collinear (``dCl/dt ~ p`` when ``Cl ~ phi``);
broadband content (turbulence) separates them; the estimates' correlation says how
far (``corr`` in the result).

Every term passes through one zero-phase low-pass filter (roll-angle derivatives are
taken *of* the filtered angle), so the identity holds term by term after filtering.
Standard errors: HAC (Newey-West) with the residual's correlation length, Huber
weights against spikes. Stretches where the bearing is stuck (``|p|`` below
``stick_rate`` for ``min_stick_s``) are left out: a stuck bearing holds whatever
torque balances the moment.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.signal import butter, sosfiltfilt

from rollpipe.physics.differentiate import central_difference
from rollpipe.physics.stats import (
    acf_bandwidth,
    fourier_shift,
    hac_covariance,
    huber_fit,
    r2_score,
)

TERMS = ("inertia", "coulomb", "viscous", "skew")


@dataclass(frozen=True)
class IdentityFit:
    """Result of :func:`identity_regression`."""

    #: parameter per term: ixx_ratio [-], mu r [m], c_v [N m s], tau [s]
    value: dict[str, float]
    se: dict[str, float]
    #: |estimate| / SE of the raw regression coefficient
    t_stat: dict[str, float]
    #: correlation matrix of the estimates (terms in TERMS order)
    corr: NDArray[np.float64]
    #: R^2 of the residual torque explained by the terms
    r2: float
    n_used: int
    #: residual torque of the ideal identity, filtered [N m] (all samples)
    residual_nm: NDArray[np.float64]


def _stuck(slow: NDArray[np.bool_], min_len: int) -> NDArray[np.bool_]:
    """Samples in runs of at least ``min_len`` consecutive ``slow`` samples."""
    out = np.zeros(slow.size, dtype=bool)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], slow.astype(np.int8), [0]])))
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        if b - a >= min_len:
            out[a:b] = True
    return out


def identity_regression(
    t: NDArray[np.float64],
    phi: NDArray[np.float64],
    cl_balance: NDArray[np.float64],
    scale_nm: NDArray[np.float64] | float,
    ixx_kgm2: float,
    radial_load_n: NDArray[np.float64] | None,
    cutoff_hz: float,
    use: NDArray[np.bool_] | None = None,
    stick_rate_rad_s: float = np.deg2rad(0.5),
    terms: tuple[str, ...] = TERMS,
    min_stick_s: float = 0.05,
) -> IdentityFit:
    """Regress the ideal identity's residual on the candidate rig terms (module doc).

    Parameters
    ----------
    t, phi, cl_balance : ndarray
        Time [s], roll angle [rad], balance rolling-moment coefficient [-].
    scale_nm : ndarray or float
        ``qbar S b`` per sample [N m].
    ixx_kgm2 : float
        The metadata inertia [kg m^2].
    radial_load_n : ndarray, optional
        Bearing radial load [N]; without it the Coulomb term is per unit load (N = 1).
    cutoff_hz : float
        Corner of the zero-phase 4th-order Butterworth applied to every term.
    use : ndarray of bool, optional
        Samples allowed in the fit (e.g. a training block); default all.
    stick_rate_rad_s, min_stick_s : float
        A stretch at least ``min_stick_s`` long slower than ``stick_rate_rad_s`` is a
        stuck bearing and left out, with a filter width either side; a rate reversal
        passing through zero is not.
    terms : tuple of str
        Candidate terms fitted (a subset of ``TERMS``).
    """
    t = np.asarray(t, dtype=float)
    dt = float(np.median(np.diff(t)))
    sos = butter(4, min(cutoff_hz * 2.0 * dt, 0.9), output="sos")

    def smooth(x: NDArray[np.float64]) -> NDArray[np.float64]:
        return sosfiltfilt(sos, x)

    scale = np.broadcast_to(np.asarray(scale_nm, dtype=float), t.shape)
    phi_s = smooth(np.asarray(phi, dtype=float))
    p = central_difference(phi_s, dt)
    pdot = central_difference(p, dt)
    moment = smooth(scale * np.asarray(cl_balance, dtype=float))
    resid_nm = ixx_kgm2 * pdot - moment
    load = np.ones(t.size) if radial_load_n is None else np.asarray(radial_load_n, dtype=float)
    regressors = {
        "inertia": pdot,
        "coulomb": -smooth(np.sign(p) * load),
        "viscous": -p,
        "skew": central_difference(moment, dt),
    }
    x = np.column_stack([regressors[k] for k in terms] + [np.ones(t.size)])
    ok = ~_stuck(np.abs(p) < stick_rate_rad_s, max(2, int(round(min_stick_s / dt))))
    # the filter smears a stuck stretch's torque into its neighbours: keep clear of it
    reach = min(int(np.ceil(1.0 / (cutoff_hz * dt))), int(round(0.5 / dt)))
    if reach > 0 and (~ok).any():
        ok &= np.convolve((~ok).astype(float), np.ones(2 * reach + 1), mode="same") == 0
    half = int(np.ceil(3.0 / (cutoff_hz * dt))) + 4  # filter start-up at the ends
    ok[:half] = False
    ok[-half:] = False
    if use is not None:
        ok &= np.asarray(use, dtype=bool)
    if ok.sum() < 10 * x.shape[1]:
        raise ValueError(
            f"identity regression: expected at least {10 * x.shape[1]} moving samples, "
            f"found {int(ok.sum())}"
        )
    # scale columns to unit RMS for conditioning
    col = np.sqrt(np.mean(x[ok] ** 2, axis=0))
    col[col == 0] = 1.0
    xs = x[ok] / col
    coef, res, w = huber_fit(xs, resid_nm[ok])
    cov = hac_covariance(xs, res, acf_bandwidth(res), w)
    coef = coef / col
    cov = cov / np.outer(col, col)
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    k = len(terms)
    sub = cov[:k, :k]
    d = np.sqrt(np.maximum(np.diag(sub), 1e-300))
    corr = sub / np.outer(d, d)
    value, err, tstat = {}, {}, {}
    for i, name in enumerate(terms):
        c, s = float(coef[i]), float(se[i])
        tstat[name] = abs(c) / s if s > 0 else float("inf")
        if name == "inertia":  # a = I - I_true
            value[name], err[name] = 1.0 - c / ixx_kgm2, s / ixx_kgm2
        else:
            value[name], err[name] = c, s
    y = resid_nm[ok]
    return IdentityFit(value, err, tstat, corr, r2_score(y, y - res, w), int(ok.sum()), resid_nm)


def identity_at_skew(
    t: NDArray[np.float64],
    phi: NDArray[np.float64],
    cl_balance: NDArray[np.float64],
    *args: Any,
    max_iter: int = 5,
    t_stop: float = 2.0,
    **kwargs: Any,
) -> IdentityFit:
    """:func:`identity_regression` with the skew taken to its end (issue 13).

    The regression's skew term is the first-order one, ``M(t - tau) = M - tau M'``: a
    large skew leaves its remainder (``tau^2 M'' / 2`` and on) to the other terms. On the
    wing-rock run with a 30 ms skew the regression read 25.9 ms, and with it an inertia
    ratio of 1.063 and a viscous term of 2.18 N m s/rad that the rig does not have. So
    the regression is repeated on the balance moved back by the skew found so far
    (:func:`rollpipe.physics.stats.fourier_shift`), the remainder added, until the remainder's t is below
    ``t_stop`` (at most ``max_iter`` times); on that run: 25.9, 29.69, 29.74 ms, the
    inertia 0.9995 and the viscous term 0.08. The skew's value is the total move plus
    the last remainder, its SE and every other term the last regression's."""
    fit = identity_regression(t, phi, cl_balance, *args, **kwargs)
    if "skew" not in fit.value:
        return fit
    tau = 0.0
    balance = np.asarray(cl_balance, dtype=float)
    dt = float(np.median(np.diff(np.asarray(t, dtype=float))))
    for _ in range(max_iter):
        if not fit.t_stat["skew"] >= t_stop:
            break
        tau += fit.value["skew"]
        moved = fourier_shift(balance, tau / dt)
        fit = identity_regression(t, phi, moved, *args, **kwargs)
    if tau == 0.0:
        return fit
    skew = tau + fit.value["skew"]
    se = fit.se["skew"]
    t_skew = abs(skew) / se if se > 0 else float("inf")
    return replace(fit, value={**fit.value, "skew": skew}, t_stat={**fit.t_stat, "skew": t_skew})
