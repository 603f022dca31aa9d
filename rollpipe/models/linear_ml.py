"""Maximum likelihood of the linear roll model on a stationary, turbulence-driven stretch.

The rig (per unit inertia, ``alpha = qbar S b / I``, ``beta = b / 2V``)::

    phi'' = alpha Cl_aero + u,        Cl_aero = -K phi + D beta phi' + w

with ``u = -T_f / I`` the bearing's torque (a known input, from the friction stage:
never folded into an equivalent viscous term) and ``w`` the turbulence: a Gauss-Markov
process of order 1 (``S_w = s / (omega^2 + a^2)``) or 2
(``S_w = s / ((omega_w^2 - omega^2)^2 + (2 zeta_w omega_w omega)^2)``). The encoder
measures ``phi + e1``, the balance ``Cl_aero + e2`` (``e1``, ``e2`` white, each its
own level). ``K`` is the path stiffness (``-dcl_dphi_total``, per rad) and ``D`` the
aerodynamic damping (``damping_total``, per p_hat, the bearing excluded).

Why not least squares: in a stationary record ``E[phi'' p] = E[phi p] = 0``, so a
regression of ``cl`` on ``(phi, p)`` from zero-lag covariances returns a damping fixed
by the bearing and a stiffness ``I E[p^2] / (qSb E[phi^2])``, whatever the aerodynamics
(issue 11). The balance fixes the inertia (``cl = (phi'' - u) / alpha``), not how the
moment splits into response and forcing: that split is in the *shape* of the spectra
against a model of the forcing, which is what this likelihood uses.

The likelihood is Whittle's on the two channels' discrete Fourier transforms (a 10 %
Tukey taper) over a band. With the input removed,
``Z1 = Y1 - G U = alpha G W + E1`` and ``Z2 = Y2 - (-K + i omega D beta) G U
= -omega^2 G W + E2`` with ``G = 1 / (alpha K - omega^2 - i omega alpha D beta)``: a
rank-one signal plus diagonal noise, so the 2x2 determinant and inverse are closed form
and one evaluation costs O(n_freq). Maximum likelihood is consistent and efficient
for a Gaussian stationary process whose model holds in the band (Whittle 1953;
Brillinger, *Time Series*, ch. 5 and 7); standard errors are the inverse observed
information (Cramer-Rao), inflated by the taper's variance factor. Goodness of fit:
under the model ``Z^H Sigma^-1 Z`` is Gamma(2, 1) at every frequency; ``fit_p`` is the
Kolmogorov-Smirnov p-value of the band's values against it (a misfit is said, not
hidden).

References: Maine & Iliff, NASA RP-1138 (1986) ch. 5; Jategaonkar, *Flight Vehicle
System Identification* (2006) ch. 5-6; Whittle, Ark. Mat. 2 (1953) 423-434.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import optimize, stats
from scipy.signal.windows import tukey

from rollpipe.errors import NotFittedError

#: the simplex's iterations and tolerances before quasi-Newton finishes (session 11: 1500
#: and 1e-6 took 2000-2300 evaluations per start, 70 % of a fit, and left two of seven
#: starts in worse optima that quasi-Newton then kept; 300 and 1e-4 hand every start on)
SIMPLEX_MAXITER, SIMPLEX_TOL = 300, 1e-4
#: parameter names by forcing order (log-parameters are positive quantities)
PARAMS = {
    1: ("K", "D", "log_a", "log_s", "log_n1", "log_n2"),
    2: ("K", "D", "log_wf", "log_zf", "log_s", "log_n1", "log_n2"),
}


@dataclass(frozen=True)
class RigConstants:
    """What the metadata fixes: ``alpha = qbar S b / I`` [1/s^2], ``beta = b / 2V`` [s]."""

    alpha: float
    beta: float

    @classmethod
    def from_meta(cls, meta: dict[str, Any], qbar_pa: float | None = None) -> RigConstants:
        q = float(qbar_pa if qbar_pa is not None else meta["qbar_pa"])
        qsb = q * float(meta["area_m2"]) * float(meta["span_m"])
        return cls(
            alpha=qsb / float(meta["ixx_kgm2"]),
            beta=float(meta["span_m"]) / (2.0 * float(meta["velocity_mps"])),
        )


@dataclass
class _Spectra:
    omega: NDArray[np.float64]  #: band frequencies [rad/s]
    y1: NDArray[np.complex128]  #: encoder DFT
    y2: NDArray[np.complex128]  #: balance DFT
    u: NDArray[np.complex128]  #: input DFT
    taper_factor: float


def _dft(x: NDArray, h: NDArray) -> NDArray[np.complex128]:
    return np.fft.rfft(h * x) / math.sqrt(float(np.sum(h * h)))


def spectra(
    dt_s: float,
    phi_rad: NDArray,
    cl: NDArray,
    u_rad_s2: NDArray | None,
    band_hz: tuple[float, float],
) -> _Spectra:
    """Tapered DFTs of the demeaned channels over ``band_hz``."""
    n = phi_rad.size
    h = tukey(n, 0.1)
    f = np.fft.rfftfreq(n, dt_s)
    keep = (f >= band_hz[0]) & (f <= band_hz[1])
    u = np.zeros(n) if u_rad_s2 is None else np.asarray(u_rad_s2, dtype=float)
    y1 = _dft(phi_rad - phi_rad.mean(), h)[keep]
    y2 = _dft(cl - cl.mean(), h)[keep]
    uu = _dft(u - u.mean(), h)[keep]
    factor = n * float(np.sum(h**4)) / float(np.sum(h**2)) ** 2
    return _Spectra(2.0 * math.pi * f[keep], y1, y2, uu, factor)


def _exp(x: float) -> float:
    return math.exp(min(max(float(x), -700.0), 700.0))


def _forcing_psd(order: int, theta: NDArray, w: NDArray) -> NDArray:
    if order == 1:
        a, s = _exp(theta[2]), _exp(theta[3])
        return s / (w * w + a * a)
    wf, zf, s = _exp(theta[2]), _exp(theta[3]), _exp(theta[4])
    return s / ((wf * wf - w * w) ** 2 + (2.0 * zf * wf * w) ** 2)


def rig_response(K: float, D: float, omega: NDArray, rig: RigConstants) -> NDArray:
    """``G = 1 / (alpha K - omega^2 - i omega alpha D beta)``: roll angle per unit
    ``alpha``-scaled moment of the linear rig (module doc)."""
    return 1.0 / (rig.alpha * K - omega * omega - 1j * omega * rig.alpha * D * rig.beta)


def _terms(order: int, theta: NDArray, sp: _Spectra, rig: RigConstants):
    K, D = theta[0], theta[1]
    n1, n2 = _exp(theta[-2]), _exp(theta[-1])
    w = sp.omega
    G = rig_response(K, D, w, rig)
    v1, v2 = rig.alpha * G, -(w * w) * G
    z1 = sp.y1 - G * sp.u
    z2 = sp.y2 - (-K + 1j * w * D * rig.beta) * G * sp.u
    S = _forcing_psd(order, theta, w)
    # Sigma = diag(n1, n2) + S v v^H, in the form without cancellation (all terms >= 0)
    a1, a2 = np.abs(v1) ** 2, np.abs(v2) ** 2
    det = n1 * n2 + S * (n1 * a2 + n2 * a1)
    num = n2 * np.abs(z1) ** 2 + n1 * np.abs(z2) ** 2 + S * np.abs(v2 * z1 - v1 * z2) ** 2
    return np.log(det), num / det


def neg_log_likelihood(order: int, theta: NDArray, sp: _Spectra, rig: RigConstants) -> float:
    """Whittle's negative log-likelihood (constants dropped)."""
    with np.errstate(all="ignore"):
        logdet, quad = _terms(order, theta, sp, rig)
        value = float(np.sum(logdet + quad))
    return value if math.isfinite(value) else 1e300


def _from_z(z: NDArray, rig: RigConstants) -> NDArray:
    """(log w_n, log zeta, rest) -> (K, D, rest): well-scaled, and stable (zeta > 0)."""
    wn, zeta = _exp(z[0]), _exp(z[1])
    head = [wn * wn / rig.alpha, -2.0 * zeta * wn / (rig.alpha * rig.beta)]
    return np.concatenate([head, z[2:]])


def _to_z(theta: NDArray, rig: RigConstants) -> NDArray:
    """Inverse of :func:`_from_z` (a stable ``theta``: K > 0, D < 0)."""
    wn = math.sqrt(max(theta[0] * rig.alpha, 1e-12))
    zeta = max(-theta[1] * rig.alpha * rig.beta / (2.0 * wn), 1e-9)
    return np.concatenate([[math.log(wn), math.log(zeta)], theta[2:]])


def _hessian(fun, x: NDArray, rel: float = 1e-4) -> NDArray:
    """Central-difference Hessian with steps scaled to each (well-scaled) parameter."""
    k = x.size
    h = rel * np.maximum(np.abs(x), 1.0)
    H = np.empty((k, k))
    f0 = fun(x)
    for i in range(k):
        ei = np.zeros(k)
        ei[i] = h[i]
        H[i, i] = (fun(x + ei) - 2 * f0 + fun(x - ei)) / h[i] ** 2
        for j in range(i + 1, k):
            ej = np.zeros(k)
            ej[j] = h[j]
            H[i, j] = H[j, i] = (
                fun(x + ei + ej) - fun(x + ei - ej) - fun(x - ei + ej) + fun(x - ei - ej)
            ) / (4 * h[i] * h[j])
    return H


@dataclass
class OrderFit:
    """One forcing order's maximum-likelihood fit."""

    order: int
    theta: NDArray[np.float64]
    nll: float
    cov: NDArray[np.float64] = field(repr=False)
    fit_p: float


class LinearRollML:
    """Maximum-likelihood stiffness and damping of a turbulence-driven stretch.

    Parameters
    ----------
    band_hz : (float, float), optional
        Frequency band of the likelihood [Hz]; default from ``2 / T`` to
        ``min(0.25 fs, 15 Hz)`` (below the balance's structural line and the
        differentiator's roll-off).
    orders : tuple of int
        Forcing orders tried; order 2 is kept when the likelihood-ratio test against
        order 1 has ``p < order_p``.
    order_p : float
        Level of that test.

    Attributes
    ----------
    stiffness_, stiffness_se_ : float
        ``K`` [-/rad] and its Cramer-Rao standard error.
    damping_, damping_se_ : float
        ``D`` (``damping_total``, per p_hat) and its standard error.
    forcing_order_ : int
    fit_p_ : float
        Goodness-of-fit p-value of the chosen order (module doc).
    fits_ : dict
        Every order's :class:`OrderFit`.
    """

    def __init__(
        self,
        band_hz: tuple[float, float] | None = None,
        orders: tuple[int, ...] = (1, 2),
        order_p: float = 0.01,
    ) -> None:
        self.band_hz = band_hz
        self.orders = orders
        self.order_p = order_p

    def fit(
        self,
        time_s: NDArray,
        phi_rad: NDArray,
        cl: NDArray,
        rig: RigConstants,
        u_rad_s2: NDArray | None = None,
        start: tuple[float, float] | None = None,
    ) -> LinearRollML:
        """Fit on one stationary record.

        Parameters
        ----------
        time_s, phi_rad, cl : ndarray
            Uniform time [s], encoder roll angle [rad], balance coefficient [-].
        rig : RigConstants
        u_rad_s2 : ndarray, optional
            Known input ``-T_f / I`` [rad/s^2] (the bearing), if any.
        start : (K, D), optional
            Starting values; default from the roll spectrum's peak.
        """
        t = np.asarray(time_s, dtype=float)
        phi = np.asarray(phi_rad, dtype=float)
        y = np.asarray(cl, dtype=float)
        dt = float(np.median(np.diff(t)))
        duration = float(t[-1] - t[0])
        band = self.band_hz or (2.0 / duration, min(0.25 / dt, 15.0))
        sp = spectra(dt, phi, y, u_rad_s2, band)
        if sp.omega.size < 20:
            raise ValueError(f"band {band} Hz holds {sp.omega.size} frequencies: too few")
        K0, D0 = start if start is not None else self._start(sp, rig)
        self.fits_ = {}
        for order in self.orders:
            self.fits_[order] = self._fit_order(order, sp, rig, K0, D0)
        chosen = self.fits_[min(self.fits_)]
        for order in sorted(self.fits_)[1:]:
            cand = self.fits_[order]
            lr = 2.0 * (chosen.nll - cand.nll)  # Whittle nll is -log L (complex: no 1/2)
            dof = len(PARAMS[order]) - len(PARAMS[chosen.order])
            if stats.chi2.sf(max(lr, 0.0), dof) < self.order_p:
                chosen = cand
        self.forcing_order_ = chosen.order
        self.stiffness_, self.damping_ = float(chosen.theta[0]), float(chosen.theta[1])
        se = np.sqrt(np.clip(np.diag(chosen.cov), 0.0, None))
        self.stiffness_se_, self.damping_se_ = float(se[0]), float(se[1])
        self.fit_p_ = chosen.fit_p
        self.chosen_ = chosen
        self.band_hz_ = band
        self.n_frequencies_ = int(sp.omega.size)
        return self

    @staticmethod
    def _start(sp: _Spectra, rig: RigConstants) -> tuple[float, float]:
        """The roll spectrum's peak as an undamped frequency, 10 % critical damping."""
        power = np.abs(sp.y1) ** 2
        smooth = np.convolve(power, np.ones(5) / 5, mode="same")
        wn = float(sp.omega[int(np.argmax(smooth))])
        K0 = wn * wn / rig.alpha
        D0 = -2.0 * 0.1 * wn / (rig.alpha * rig.beta)
        return K0, D0

    def _fit_order(
        self,
        order: int,
        sp: _Spectra,
        rig: RigConstants,
        K0: float,
        D0: float,
    ) -> OrderFit:
        def natural(z: NDArray) -> NDArray:
            return _from_z(z, rig)

        def fun(theta: NDArray) -> float:
            return neg_log_likelihood(order, theta, sp, rig)

        w = sp.omega
        wn0 = math.sqrt(max(rig.alpha * K0, 1e-6))
        zeta0 = max(-D0 * rig.alpha * rig.beta / (2.0 * wn0), 1e-3)
        high = w > 3 * wn0
        n1 = float(np.median(np.abs(sp.y1[high]) ** 2)) if np.any(high) else 1e-12
        n2 = float(np.median(np.abs(sp.y2) ** 2))
        forcing_starts = (
            [(math.log(f * wn0),) for f in (0.5, 2.0, 5.0)]
            if order == 1
            else [(math.log(f * wn0), math.log(z)) for f in (1.0, 3.0) for z in (0.3, 1.0)]
        )
        best = None
        for start in forcing_starts:
            z0 = np.array(
                [
                    math.log(wn0),
                    math.log(zeta0),
                    *start,
                    0.0,
                    math.log(max(n1, 1e-30)),
                    math.log(n2),
                ]
            )
            z0[-3] = self._level(order, natural(z0), sp, rig)
            # simplex first (robust far from the optimum: quasi-Newton alone stopped at a
            # singular point on the stable sample run), then quasi-Newton
            # (SIMPLEX_MAXITER)
            res = optimize.minimize(
                lambda z: fun(natural(z)),
                z0,
                method="Nelder-Mead",
                options={"maxiter": SIMPLEX_MAXITER, "xatol": SIMPLEX_TOL, "fatol": SIMPLEX_TOL},
            )
            res = optimize.minimize(lambda z: fun(natural(z)), res.x, method="BFGS")
            if best is None or res.fun < best.fun:
                best = res
        z = best.x
        theta = natural(z)
        # observed information in the well-scaled coordinates; a nuisance the band cannot
        # see (an encoder noise below the signal everywhere) is a flat direction: the
        # pseudo-inverse leaves it out instead of blowing up, and it does not correlate
        # with (K, D)
        H = _hessian(lambda zz: fun(natural(zz)), z)
        cov_z = np.linalg.pinv(0.5 * (H + H.T), rcond=1e-10, hermitian=True) * sp.taper_factor
        jac = np.eye(z.size)
        jac[0, 0] = 2.0 * theta[0]  # dK / dlog w_n
        jac[1, 0], jac[1, 1] = theta[1], theta[1]  # D = -2 zeta w_n / (alpha beta): dD/dlog = D
        cov = jac @ cov_z @ jac.T
        with np.errstate(all="ignore"):
            _, quad = _terms(order, theta, sp, rig)
        fit_p = float(stats.kstest(quad, stats.gamma(2.0).cdf).pvalue)
        return OrderFit(order, theta, float(best.fun), cov, fit_p)

    @staticmethod
    def _level(order: int, theta: NDArray, sp: _Spectra, rig: RigConstants) -> float:
        th = theta.copy()
        th[-3] = 0.0
        S1 = _forcing_psd(order, th, sp.omega)
        K, D = th[0], th[1]
        w = sp.omega
        G = rig_response(K, D, w, rig)
        model = S1 * np.abs(w * w * G) ** 2
        ratio = np.median(np.abs(sp.y2) ** 2) / max(float(np.median(model)), 1e-300)
        return math.log(max(ratio, 1e-300))

    def _check(self) -> None:
        if not hasattr(self, "damping_"):
            raise NotFittedError("LinearRollML is not fitted yet: call fit first")

    def summary(self) -> dict[str, Any]:
        """Scalars for an artifact (issue 11's names)."""
        self._check()
        return {
            "damping_ml": self.damping_,
            "damping_ml_se": self.damping_se_,
            "stiffness_ml": self.stiffness_,
            "stiffness_ml_se": self.stiffness_se_,
            "forcing_order": self.forcing_order_,
            "ml_fit_p": self.fit_p_,
        }
