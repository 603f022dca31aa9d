"""The filter-error method for the nonlinear model (issue 12): a stiffness and damping
correction of the equation-error fuzzy model, by maximum likelihood on the innovations.

Equation error cannot see the damping where turbulence drives the motion
(docs/IDENTIFICATION.md); the filter-error method can (:mod:`rollpipe.models.coulomb_filter`
for the linear rig). Here the rig's aerodynamics is the identified fuzzy model itself,
tabulated on the rig as ``T(phi, p)`` (:class:`rollpipe.models.replay.TabulatedAero`:
every model input is a function of the roll angle and rate on the rig), plus a
low-dimensional correction::

    phi' = p
    p'   = alpha (T(phi, p) + c0 - dK phi + dD beta p + w) - f_c E[sign p] - c_v p
    y1   = phi + e1                                     (encoder)
    y2   = T(phi, p) + c0 - dK phi + dD beta p + w + e2 (balance)

with the forcing ``w`` Gauss-Markov of order 1 or 2 (two real poles), the noises and the
balance's structural line as in the linear filter, and the bearing (``f_c``, ``c_v``) the
friction stage's. The extended Kalman filter linearises ``T`` at the state estimate (its
gradient tabulated beside it); the step between samples is split into the table's kick,
the bearing's expected torque and the exact linear part (one compiled kernel,
:mod:`rollpipe.models._coulomb_kernel`).

Why a correction and not every consequent: the fuzzy model has 10^2-10^3 consequents;
what the turbulence biases is the regression's split of the moment between the response
and the forcing along ``phi`` and ``p`` (docs/IDENTIFICATION.md: equation error returns
``E[T_f p] / (qSb E[p^2])`` for the damping and ``I E[p^2] / (qSb E[phi^2])`` for the
stiffness), i.e. the level of the stiffness and damping, not the shape of the moment over
the state space, which the equation-error fit holds from the data's spread in ``(phi,
p)``. Three parameters (``dK``, ``dD``, and the trim ``c0`` they move) keep the
likelihood well conditioned and its Fisher information a usable Cramer-Rao bound; EM over
all consequents with a smoother would hand the M-step back to the same weighted least
squares the bias came from, with the smoother's states in place of the measured rate. The
corrected model is again a fuzzy model (:func:`rollpipe.models.fuzzy_correction.plus_affine`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import linalg, stats

from rollpipe.errors import NotFittedError
from rollpipe.models import local_correction
from rollpipe.models._coulomb_kernel import _kernel
from rollpipe.models.balance_line import vibration_line
from rollpipe.models.coulomb_filter import (
    CHI2_1_99,
    _line_start,
    discretise,
    state_space,
    two_poles,
)
from rollpipe.models.innovation_scoring import scoring, standardised, whiteness_p
from rollpipe.models.linear_ml import RigConstants
from rollpipe.models.replay import TabulatedAero

#: the correction's scales (parameters are dK / K_scale, dD / D_SCALE, c0 / c0_scale)
D_SCALE = 0.05
#: forcing order 2 is kept only where its total stiffness is within this factor of order 1's
ORDER2_MAX_K_RATIO = 2.0
#: a balance sample whose standardised innovation exceeds this is a spike (module doc)
SPIKE_Z = 5.0
#: the encoder's and balance's log noise variances in ``z``, and how far (in log) below
#: its start one may fall before the fit is restarted with it put back (:func:`untrapped_fit`)
NOISE = (5, 6)
TRAP = math.log(1e4)


def gradient_tables(aero: TabulatedAero) -> tuple[NDArray, NDArray]:
    """``dT/dphi`` and ``dT/dp`` on the table's grid (central differences inside)."""
    d_phi, d_p = np.gradient(aero.table, aero.phi_grid, aero.p_grid)
    return np.ascontiguousarray(d_phi), np.ascontiguousarray(d_p)


def kernel_grid(aero: TabulatedAero) -> NDArray:
    """The table's grid as the kernel reads it: ``(phi0, dphi, p0, dp)``."""
    return np.array(
        [
            aero.phi_grid[0],
            aero.phi_grid[1] - aero.phi_grid[0],
            aero.p_grid[0],
            aero.p_grid[1] - aero.p_grid[0],
        ]
    )


class FuzzyFilterML:
    """``dK``, ``dD``, ``c0`` of a tabulated model on a record by filter error (module doc).

    Attributes
    ----------
    dK_, dD_, c0_ : float
        The correction (``K`` per rad, ``D`` per p_hat, ``c0`` in cl), and ``*_se_``
        their Cramer-Rao standard errors.
    stiffness_, damping_ : float
        The corrected model's median ``K = -dCl/dphi`` and ``D = dCl/dp_hat`` along the
        record (the table's plus the correction).
    forcing_order_, order_lr_ : int, float
    whiteness_p_ : float
        Ljung-Box p (20 lags, both standardised innovation channels, Bonferroni).
    converged_ : bool
    """

    def __init__(self, step_s: float = 1e-3, skip_s: float = 0.2) -> None:
        # the split step's kick is O(h): 2.5 ms read the benchmark record's D 3 % low, 1 ms
        # 1.1 % (+10 % time; docs/IDENTIFICATION.md, "Session 12, late")
        self.step_s = step_s
        self.skip_s = skip_s

    def fit(
        self,
        time_s: NDArray,
        phi_rad: NDArray,
        cl: NDArray,
        p_rad_s: NDArray,
        aero: TabulatedAero,
        rig: RigConstants,
        coulomb_rad_s2: float = 0.0,
        viscous_1_s: float = 0.0,
        orders: tuple[int, ...] = (1, 2),
        knots: NDArray | None = None,
    ) -> FuzzyFilterML:
        """Fit the correction (``knots`` None: one ``dK``, ``dD``, ``c0``; else the local
        correction of :mod:`rollpipe.models.local_correction` at those roll angles [rad])."""
        t = np.asarray(time_s, dtype=float)
        phi = np.ascontiguousarray(phi_rad, dtype=float)
        y = np.ascontiguousarray(cl, dtype=float)
        p_meas = np.asarray(p_rad_s, dtype=float)
        dt = float(np.median(np.diff(t)))
        fc, cv = float(coulomb_rad_s2), float(viscous_1_s)
        nsub = max(1, int(math.ceil(dt / self.step_s - 1e-9)))
        h = dt / nsub
        nskip = int(round(self.skip_s / dt))
        tab = np.ascontiguousarray(aero.table, dtype=float)
        t_phi, t_p = gradient_tables(aero)
        grid = kernel_grid(aero)
        # the table along the record: the equation-error model's own residual and slopes
        pts = np.column_stack([phi, p_meas])
        t_rec = _interp(aero, tab, pts)
        k_path = -_interp(aero, t_phi, pts)
        d_path = _interp(aero, t_p, pts) / rig.beta
        self.table_stiffness_ = float(np.median(k_path))
        self.table_damping_ = float(np.median(d_path))
        k_scale = max(abs(self.table_stiffness_), 1e-3)
        resid = y - t_rec
        c_scale = max(float(np.std(resid)), 1e-9)
        local = knots is not None
        self.knots_ = np.asarray(knots, dtype=float) if local else None
        nk = len(knots) if local else 0
        na = 3 * nk if local else 3
        self.n_aero_ = na
        scales = (
            np.repeat([c_scale, k_scale, D_SCALE], nk)
            if local
            else np.array([k_scale, D_SCALE, c_scale])
        )
        line = vibration_line(dt, resid, 15.0)
        vib = line is not None
        kern = _kernel()

        def objective(order: int, y: NDArray = y):
            def run(z: NDArray) -> tuple[float, NDArray, NDArray]:
                v = np.zeros((y.size, 2))
                sv = np.ones((y.size, 3))
                if not np.all(np.abs(z[na:]) < 60) or not np.all(np.abs(z[:na]) < 1e3):
                    return 1e300, v, sv
                A, Qc, H, r = self._system(z, scales, order, vib, rig, cv, na)
                Phi, Q = discretise(A, Qc, h)
                x0 = np.zeros(A.shape[0])
                x0[0], x0[1] = phi[0], p_meas[0]
                P0 = _initial_covariance(A, Qc, r[0], float(np.var(np.diff(p_meas))))
                if local:
                    dv, dphi, dp = local_correction.tables(
                        self.knots_, z[:na] * scales, aero.phi_grid, aero.p_grid, rig.beta
                    )
                    ta, tb, tc, c0 = tab + dv, t_phi + dphi, t_p + dp, 0.0
                else:
                    ta, tb, tc, c0 = tab, t_phi, t_p, z[2] * scales[2]
                value = kern(
                    phi, y, Phi, Q, H, r[0], r[1], x0, P0, nsub, h, 1, fc, nskip, v, sv,
                    ta, tb, tc, grid, rig.alpha, c0,
                )  # fmt: skip
                return (value if math.isfinite(value) else 1e300), v[nskip:], sv[nskip:]

            return run

        z1 = self._start(resid, phi, dt, line, na)
        fits = {1: untrapped_fit(objective(1), z1, z1, _noise(na, 1))}
        y, self.spikes_ = _despike_by_innovations(objective, fits[1][0], y, nskip)
        if self.spikes_:
            fits[1] = untrapped_fit(objective(1, y), fits[1][0], z1, _noise(na, 1))
        self.order_lr_ = math.nan
        order = 1
        # the stiffness correction the order test compares (local: the knots' mean)
        k_of = (
            (lambda z: float(np.mean(z[nk : 2 * nk])) * k_scale)
            if local
            else (lambda z: float(z[0]) * k_scale)
        )
        if 2 in orders:
            z2 = two_poles(fits[1][0], na)
            fit2 = untrapped_fit(objective(2, y), z2, two_poles(z1, na), _noise(na, 2))
            self.order_lr_ = 2.0 * (fits[1][1] - fit2[1])
            k1 = self.table_stiffness_ + k_of(fits[1][0])
            k2 = self.table_stiffness_ + k_of(fit2[0])
            ratio = k2 / k1 if k1 > 0 and k2 > 0 else math.inf
            if self.order_lr_ > CHI2_1_99 and 1 / ORDER2_MAX_K_RATIO < ratio < ORDER2_MAX_K_RATIO:
                fits[2] = fit2
                order = 2
        z, nll, info, converged = fits[order]
        cov = np.linalg.pinv(info, rcond=1e-12, hermitian=True)
        # the correction's parameters and their covariance (Cramer-Rao), in natural units
        self.theta_ = z[:na] * scales
        self.theta_cov_ = cov[:na, :na] * np.outer(scales, scales)
        if local:
            # the summary's dK, dD: the correction at the record's median roll angle
            gk, gd = local_correction.at(self.knots_, float(np.median(phi)))
            self.dK_, self.dD_ = float(gk @ self.theta_), float(gd @ self.theta_)
            self.dK_se_, self.dD_se_ = (
                float(math.sqrt(max(g @ self.theta_cov_ @ g, 0.0))) for g in (gk, gd)
            )
            self.c0_, self.c0_se_ = math.nan, math.nan
        else:
            se = np.sqrt(np.maximum(np.diag(cov)[:3], 0.0)) * scales
            self.dK_, self.dD_, self.c0_ = (float(v) for v in self.theta_)
            self.dK_se_, self.dD_se_, self.c0_se_ = (float(v) for v in se)
        self.stiffness_ = self.table_stiffness_ + self.dK_
        self.damping_ = self.table_damping_ + self.dD_
        self.forcing_order_, self.z_, self.nll_, self.converged_ = order, z, nll, converged
        _, v, sv = objective(order, y)(z)
        inn = standardised(v, sv)
        self.whiteness_p_, _ = whiteness_p(inn, 20)
        self.innovations_ = inn
        return self

    def correction_at(self, phi_rad: float) -> tuple[float, float, float, float]:
        """``(dK, dK_se, dD, dD_se)`` of the correction at a roll angle [rad] (the uniform
        correction's own values where it has no knots)."""
        if self.knots_ is None:
            return self.dK_, self.dK_se_, self.dD_, self.dD_se_
        gk, gd = local_correction.at(self.knots_, float(phi_rad))
        C = self.theta_cov_
        return (
            float(gk @ self.theta_),
            float(math.sqrt(max(gk @ C @ gk, 0.0))),
            float(gd @ self.theta_),
            float(math.sqrt(max(gd @ C @ gd, 0.0))),
        )

    def no_correction_test(self) -> tuple[float, int, float]:
        """``(W, dof, p)``: the Wald test that the correction is at most a constant moment
        (least squares right but for its trim), from the parameters and their Fisher
        covariance. Contrasts: ``dK``, ``dD`` (uniform, 2 dof); ``c_j - c_1``, ``dK_j``,
        ``dD_j`` (local, ``3 m - 1``). Chi-square under the null where the Cramer-Rao
        bound holds; the rank of the contrasts' covariance is the degrees of freedom."""
        theta, cov = self.theta_, self.theta_cov_
        if self.knots_ is None:
            R = np.eye(theta.size)[:2]
        else:
            nk = len(self.knots_)
            R = np.eye(3 * nk)[1:]
            R[: nk - 1, 0] = -1.0
        d = R @ theta
        S = R @ cov @ R.T
        w, vecs = np.linalg.eigh(0.5 * (S + S.T))
        keep = w > max(float(w.max()), 0.0) * 1e-12
        dof = int(keep.sum())
        if dof == 0:
            return math.nan, 0, math.nan
        u = vecs[:, keep].T @ d
        stat = float(np.sum(u * u / w[keep]))
        return stat, dof, float(stats.chi2.sf(stat, dof))

    @staticmethod
    def _system(z, scales, order, vib, rig, cv, na=3):
        """The linear part: the linear filter's forcing, noises and line (``z[na:]``) with
        the uniform correction's ``dK``, ``dD`` in place of its roll mode (none where the
        correction is local: it is in the table)."""
        dK, dD = (z[0] * scales[0], z[1] * scales[1]) if na == 3 else (0.0, 0.0)
        A, Qc, H, r, *_ = state_space(np.concatenate([[0.0, 0.0], z[na:]]), order, vib, rig, cv)
        A[1, 0] = -rig.alpha * dK
        A[1, 1] = rig.alpha * dD * rig.beta - cv
        H[1, 0], H[1, 1] = -dK, dD * rig.beta
        return A, Qc, H, r

    @staticmethod
    def _start(resid: NDArray, phi: NDArray, dt: float, line, na: int = 3) -> NDArray:
        """No correction; the forcing an AR(1) of the equation error's residual; the
        encoder's noise from the second difference; the balance's a tenth of the residual."""
        e = resid - resid.mean()
        rho = float(np.clip(np.dot(e[1:], e[:-1]) / max(np.dot(e, e), 1e-300), 0.05, 0.999))
        a = -math.log(rho) / dt
        r1 = max(float(np.var(np.diff(phi, 2))) / 6.0, 1e-20)
        r2 = max(0.1 * float(np.var(e)), 1e-20)
        z = [0.0] * na + [math.log(a), math.log(max(float(np.std(e)), 1e-12))]
        z += [math.log(r1), math.log(r2)]
        return np.array(z + _line_start(line))

    def summary(self) -> dict[str, Any]:
        if not hasattr(self, "dK_"):
            raise NotFittedError("FuzzyFilterML is not fitted yet: call fit first")
        wald, dof, p = self.no_correction_test()
        return {
            "fuzzy_ml_dK": self.dK_,
            "fuzzy_ml_dK_se": self.dK_se_,
            "fuzzy_ml_dD": self.dD_,
            "fuzzy_ml_dD_se": self.dD_se_,
            "fuzzy_ml_c0": self.c0_,
            "fuzzy_ml_forcing_order": self.forcing_order_,
            "fuzzy_ml_fit_p": self.whiteness_p_,
            "fuzzy_ml_converged": bool(self.converged_),
            "fuzzy_ml_spikes": int(self.spikes_),
            "fuzzy_ml_wald": wald,
            "fuzzy_ml_wald_dof": dof,
            "fuzzy_ml_wald_p": p,
        }


def _noise(na: int, order: int) -> tuple[int, int]:
    """Where the encoder's and balance's log noise variances sit in ``z``: after the
    correction's ``na`` parameters and the forcing's (order + 1)."""
    return (na + order + 1, na + order + 2)


def untrapped_fit(objective, z0: NDArray, ref: NDArray, noise: tuple[int, int] = NOISE, **kw):
    """:func:`scoring` from ``z0``, restarted once where a noise variance ran away to zero.

    A measurement noise whose variance falls far below its start (by more than
    :data:`TRAP` in log) leaves the likelihood flat in it: the search cannot come back,
    and the forcing takes the noise's part at a worse optimum (the 60 s stable run of
    bench/bench_fuzzy_ml.py: balance noise to e^-56, D -0.19 against -0.25, innovations
    not white; restarted, 4.7 nll better, D -0.247, white). The restart puts such a noise
    back at its value in ``ref`` (the start), keeps the rest, and the better fit is kept.
    ``kw`` go to :func:`scoring`.
    """
    fit = scoring(objective, z0, **kw)
    low = [i for i in noise if fit[0][i] < ref[i] - TRAP]
    if low:
        z = fit[0].copy()
        z[low] = ref[low]
        alt = scoring(objective, z, **kw)
        if alt[1] < fit[1]:
            fit = alt
    return fit


def _despike_by_innovations(objective, z: NDArray, y: NDArray, nskip: int) -> tuple[NDArray, int]:
    """The balance with its spikes replaced by the filter's one-step prediction.

    A spike is the first sample of a run of balance innovations beyond :data:`SPIKE_Z`
    standard deviations (a spike kicks the filter's vibration state, so the next samples
    ring; they are consequences, not spikes). Replaced, the sample's innovation is zero:
    the filter's update there carries no information, as for a missing sample. Repeated
    until no sample exceeds the bound (at most five passes). ``(cleaned y, spikes)``.
    """
    y = y.copy()
    count = 0
    for _ in range(5):
        _, v, sv = objective(1, y)(z)
        big = np.abs(v[:, 1]) > SPIKE_Z * np.sqrt(np.maximum(sv[:, 2], 1e-300))
        first = big & ~np.concatenate([[False], big[:-1]])
        idx = np.flatnonzero(first)
        if idx.size == 0:
            break
        y[nskip + idx] -= v[idx, 1]
        count += int(idx.size)
    return y, count


def _interp(aero: TabulatedAero, tab: NDArray, pts: NDArray) -> NDArray:
    """``tab`` bilinear at the points ``(phi, p)`` (clamped to the grid)."""
    from scipy.interpolate import RegularGridInterpolator

    lo = [aero.phi_grid[0], aero.p_grid[0]]
    hi = [aero.phi_grid[-1], aero.p_grid[-1]]
    f = RegularGridInterpolator((aero.phi_grid, aero.p_grid), tab, method="linear")
    return f(np.clip(pts, lo, hi))


def _initial_covariance(A: NDArray, Qc: NDArray, r1: float, var_dp: float) -> NDArray:
    """The forcing's and line's stationary covariance; the roll angle known to the
    encoder's noise and the rate to its sample-to-sample spread (the record's start)."""
    n = A.shape[0]
    P0 = np.zeros((n, n))
    sub = slice(2, n)
    try:
        Ps = linalg.solve_continuous_lyapunov(A[sub, sub], -Qc[sub, sub])
        P0[sub, sub] = 0.5 * (Ps + Ps.T) if np.all(np.isfinite(Ps)) else np.eye(n - 2) * 1e-8
    except (ValueError, np.linalg.LinAlgError):
        P0[sub, sub] = np.eye(n - 2) * 1e-8
    P0[0, 0] = max(r1, 1e-12)
    P0[1, 1] = max(var_dp, 1e-10)
    return P0
