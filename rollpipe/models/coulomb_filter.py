"""The bearing inside the likelihood: a filter-error method for the linear rig with Coulomb.

:mod:`rollpipe.models.linear_ml` is Whittle's exact likelihood of the *linear* rig; a
Coulomb bearing ``T_f = F sign(p)`` is a state feedback that no band-limited spectral
likelihood can hold (docs/IDENTIFICATION.md). Here the bearing stays where it acts, in the
rig's equation of motion, and the likelihood is the Gaussian innovations likelihood of a
continuous-discrete Kalman filter over the states (Maine & Iliff, NASA RP-1138, ch. 5-6;
Jategaonkar, *Flight Vehicle System Identification*, ch. 5)::

    phi' = p
    p'   = alpha (-K phi + D beta p + w) - f_c E[sign p] - c_v p
    w    : Gauss-Markov of order 1 (w' = -a w + xi) or 2 (w'' + 2 z_w w_w w' + w_w^2 w = xi)
           (order 2 with two real poles, zeta_w >= 1: a turbulence without a resonance;
           one the record shows is reported, since it trades places with the roll mode)
    y1   = phi + e1                      (encoder)
    y2   = -K phi + D beta p + w + e2    (balance: cl, the bearing's torque is not in it)

with ``f_c = F / I`` and ``c_v = c / I`` from the friction stage (known). The sign is
taken in expectation over the filter's Gaussian state density, ``E[sign p] =
erf(p_hat / sqrt(2 P_pp))``, with its slope ``sqrt(2 / (pi P_pp)) exp(-p_hat^2 / 2 P_pp)``
in the covariance propagation: the Gaussian assumed-density filter (statistical
linearisation at the filter's own uncertainty, not at the record's rate spread, so the
bearing acts as Coulomb on every swing and not as an equivalent viscous term). Where the
rate is well determined (most of a turbulence-driven record) that is the exact
``sign(p_hat)``; near a reversal it blends. Sticking is not a separate state: at rest the
slope's gain holds ``p`` near zero, which is what a stuck bearing does (runs stuck more
than ``ml_max_stuck`` of the time are refused upstream).

The filter runs at the record's own rate (low-passing and decimating first doubled K:
the turbulence loses its content above the cut-off, docs/IDENTIFICATION.md); the linear
part is discretised exactly (Van Loan) and the bearing applied in steps of at most
``step_s`` between samples. The balance's structural line, where the periodogram shows
one above the band, is two more states. Parameters are ``(log w_n, log zeta)`` of the
aerodynamic spring and damper (stable by construction), the forcing's log-parameters, the
two noise levels and the line's; the optimum is found by Fisher scoring
(:mod:`rollpipe.models.innovation_scoring`) from the linear likelihood's estimate, and
the standard errors are the inverse Fisher information (Cramer-Rao). Compiled with numba
(:mod:`rollpipe.models._coulomb_kernel`; one likelihood of 12,000 samples ~ 5 ms, the
same loop in Python ~1 s).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import linalg, signal, stats

from rollpipe.errors import NotFittedError
from rollpipe.models._coulomb_kernel import NO_AERO, SQRT_2_PI, _kernel
from rollpipe.models.balance_line import vibration_line
from rollpipe.models.frequency_profile import (
    CHI2_1_95,
    Z_95,
    breadth_se,
    inside,
    profile_frequency,
)
from rollpipe.models.innovation_scoring import scoring
from rollpipe.models.linear_ml import LinearRollML, RigConstants
from rollpipe.physics.stats import ljung_box

#: 1 % critical value of chi-square with one degree of freedom
CHI2_1_99 = 6.635
#: order 2 is kept only where its K is within this factor of order 1's
ORDER2_MAX_K_RATIO = 2.0


def state_space(
    z: NDArray, order: int, vib: bool, rig: RigConstants, cv: float, resonant: bool = False
) -> tuple[NDArray, NDArray, NDArray, NDArray, float, float, float, float]:
    """Continuous ``A``, ``Qc``, ``H``; (r1, r2); K and D of the parameters ``z`` (module
    doc): ``log w_n, log zeta``, the forcing's ``log a`` or ``log w_w, log(zeta_w - 1)``
    (two real poles; ``resonant``: ``log zeta_w``, any damping), ``log sigma_w``,
    ``log r1, log r2``, and with a vibration line ``log w_v, log zeta_v, log sigma_v``."""
    wn, zeta = math.exp(z[0]), math.exp(z[1])
    K = wn * wn / rig.alpha
    D = -2.0 * zeta * wn / (rig.alpha * rig.beta)
    nf = 1 if order == 1 else 2
    sig_w = math.exp(z[2 + nf])
    r1, r2 = math.exp(z[3 + nf]), math.exp(z[4 + nf])
    ns = 2 + nf + (2 if vib else 0)
    A = np.zeros((ns, ns))
    Qc = np.zeros((ns, ns))
    H = np.zeros((2, ns))
    A[0, 1] = 1.0
    A[1, 0] = -rig.alpha * K
    A[1, 1] = rig.alpha * D * rig.beta - cv
    A[1, 2] = rig.alpha
    if order == 1:
        a = math.exp(z[2])
        A[2, 2] = -a
        Qc[2, 2] = 2.0 * a * sig_w**2
    else:
        ww = math.exp(z[2])
        zw = math.exp(z[3]) if resonant else 1.0 + math.exp(z[3])
        A[2, 3] = 1.0
        A[3, 2], A[3, 3] = -ww * ww, -2.0 * zw * ww
        Qc[3, 3] = 4.0 * zw * ww**3 * sig_w**2
    H[0, 0] = 1.0
    H[1, 0], H[1, 1], H[1, 2] = -K, D * rig.beta, 1.0
    if vib:
        iv = 2 + nf
        wv, zv, sv = (math.exp(v) for v in z[5 + nf : 8 + nf])
        A[iv, iv + 1] = 1.0
        A[iv + 1, iv], A[iv + 1, iv + 1] = -wv * wv, -2.0 * zv * wv
        Qc[iv + 1, iv + 1] = 4.0 * zv * wv**3 * sv**2
        # a second input on the displacement: the line's skirt below it (its moving-average
        # zero) is then free, as it is in a sampled or digitally filtered structure
        Qc[iv, iv] = math.exp(2.0 * z[8 + nf])
        H[1, iv] = 1.0
    return A, Qc, H, np.array([r1, r2]), K, D, sig_w, nf


def discretise(A: NDArray, Qc: NDArray, h: float) -> tuple[NDArray, NDArray]:
    """Exact ``Phi = e^{A h}`` and ``Q = int e^{A s} Qc e^{A' s} ds`` (Van Loan 1978)."""
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = Qc
    M[n:, n:] = A.T
    E = linalg.expm(M * h)
    Phi = E[n:, n:].T
    Q = Phi @ E[:n, n:]
    return np.ascontiguousarray(Phi), np.ascontiguousarray(0.5 * (Q + Q.T))


def _line_start(line: tuple[float, float, float] | None) -> list[float]:
    """The balance line's start (log frequency, damping ratio, rms, displacement input)."""
    if line is None:
        return []
    w, zeta, rms = line
    return [math.log(w), math.log(zeta), math.log(rms), math.log(rms * math.sqrt(zeta * w))]


def two_poles(z1: NDArray, na: int = 2) -> NDArray:
    """An order-2 start from an order-1 optimum whose forcing pole's log is ``z1[na]``
    (``na`` model parameters before it): the pole ``a`` and a second real pole at ``10 a``
    (``w_w = a sqrt 10``, ``zeta_w = 11 / (2 sqrt 10)``)."""
    a = math.exp(z1[na])
    zeta = 11.0 / (2.0 * math.sqrt(10.0))
    return np.concatenate(
        [z1[:na], [math.log(a * math.sqrt(10.0)), math.log(zeta - 1.0)], z1[na + 1 :]]
    )


def _exchange(z: NDArray) -> NDArray:
    """Parameters (order 2, any forcing damping) with the roll mode and the forcing's
    pair exchanged; the white input's intensity ``4 zeta_w w_w^3 sigma_w^2`` kept, so
    the motion's spectrum is the same."""
    e = z.copy()
    e[0], e[1], e[2], e[3] = z[2], z[3], z[0], z[1]
    e[4] = z[4] + 0.5 * (z[3] + 3.0 * z[2] - z[1] - 3.0 * z[0])
    return e


def _exchange_theta(th: NDArray, rig: RigConstants) -> NDArray:
    """The linear likelihood's order-2 parameters with the roll mode and the forcing's
    pair exchanged (its forcing level is the white input's: unchanged)."""
    K, D = float(th[0]), float(th[1])
    wn = math.sqrt(max(K * rig.alpha, 1e-12))
    zeta = max(-D * rig.alpha * rig.beta / (2.0 * wn), 1e-4)
    wf, zf = math.exp(th[2]), math.exp(th[3])
    e = np.array(th, dtype=float)
    e[0], e[1] = wf * wf / rig.alpha, -2.0 * zf * wf / (rig.alpha * rig.beta)
    e[2], e[3] = math.log(wn), math.log(zeta)
    return e


class CoulombFilterML:
    """Aerodynamic ``K`` and ``D`` of a stationary stretch with a Coulomb bearing (module doc).

    Parameters
    ----------
    step_s : float
        Largest step between the bearing's updates (the linear part is exact at any step).
    skip_s : float
        Start of the record left out of the likelihood (the filter's initial transient).
    band_hz : (float, float), optional
        Of the linear likelihood that starts the fit (:class:`LinearRollML`).

    Attributes
    ----------
    stiffness_, stiffness_se_, damping_, damping_se_ : float
        ``K`` [-/rad], ``D`` (per p_hat, the bearing excluded) and Cramer-Rao SEs.
    forcing_order_ : int
        1, or 2 (two real poles) where the linear likelihood's test proposed it and this
        likelihood's ratio test against order 1 (1 %, ``order_lr_``) keeps it.
    resonance_lr_ : float
        Order 2: the likelihood ratio of a free forcing damping over two real poles
        (NaN otherwise); above 3.84 with ``zeta_w < 1`` the forcing is resonant.
    exchanged_ : (float, float) or None
        Two stiffnesses the record cannot tell apart (a resonant forcing, or the
        roll frequency's profile likelihood), the fitted one first; ``ambiguity_`` says
        which and why.
    vibration_ : tuple or None
        The balance line modelled (frequency [Hz], damping ratio, rms) or None.
    whiteness_p_ : float
        Ljung-Box p-value (20 lags, both standardised innovation channels, Bonferroni):
        small means the model misses something.
    aux_ : LinearRollML
        The linear likelihood (its damping is the total, aero plus the bearing's share).
    """

    def __init__(
        self,
        step_s: float = 2.5e-3,
        skip_s: float = 1.0,
        band_hz: tuple[float, float] | None = None,
    ) -> None:
        self.step_s = step_s
        self.skip_s = skip_s
        self.aux = LinearRollML(band_hz=band_hz)

    def fit(
        self,
        time_s: NDArray,
        phi_rad: NDArray,
        cl: NDArray,
        rig: RigConstants,
        coulomb_rad_s2: float,
        viscous_1_s: float = 0.0,
    ) -> CoulombFilterML:
        t = np.asarray(time_s, dtype=float)
        phi = np.asarray(phi_rad, dtype=float)
        y = np.asarray(cl, dtype=float)
        aux = self.aux.fit(t, phi, y, rig)
        self.aux_ = aux
        dt = float(np.median(np.diff(t)))
        fc, cv = float(coulomb_rad_s2), float(viscous_1_s)
        self.coulomb_rad_s2, self.viscous_1_s = fc, cv
        nsub = max(1, int(math.ceil(dt / self.step_s - 1e-9))) if fc > 0 else 1
        h = dt / nsub
        nskip = int(round(self.skip_s / dt))
        line = vibration_line(dt, y, max(aux.band_hz_[1], 15.0))
        vib = line is not None
        a = np.ascontiguousarray(phi - phi.mean())
        b = np.ascontiguousarray(y - y.mean())
        kern = _kernel()

        def objective(order: int, resonant: bool = False):
            def run(z: NDArray) -> tuple[float, NDArray, NDArray]:
                v = np.zeros((a.size, 2))
                sv = np.ones((a.size, 3))
                if not np.all(np.abs(z) < 60):
                    return 1e300, v, sv
                A, Qc, H, r, *_ = state_space(z, order, vib, rig, cv, resonant)
                Phi, Q = discretise(A, Qc, h)
                x0 = np.zeros(A.shape[0])
                x0[0] = a[0]
                try:
                    P0 = linalg.solve_continuous_lyapunov(A, -Qc)
                    P0 = 0.5 * (P0 + P0.T)
                except (ValueError, np.linalg.LinAlgError):
                    P0 = np.eye(A.shape[0]) * 1e-6
                if not np.all(np.isfinite(P0)):
                    P0 = np.eye(A.shape[0]) * 1e-6
                value = kern(
                    a, b, Phi, Q, H, r[0], r[1], x0, P0, nsub, h, 1, fc, nskip, v, sv, *NO_AERO
                )
                return (value if math.isfinite(value) else 1e300), v[nskip:], sv[nskip:]

            return run

        def best(run, starts: list[NDArray]):
            starts = [z0 for z0 in starts if run(z0)[0] < 1e299]
            return min((scoring(run, z0) for z0 in starts), key=lambda r: r[1]) if starts else None

        # order 1; two starts where a bearing is known: the linear fit with Booton's share
        # of the bearing taken out, and the linear fit's total as it is (the bearing's
        # share then leaves through the likelihood); the better optimum is kept
        def start(
            th: NDArray, order: int, fc_: float, cv_: float, exchanged: bool = False
        ) -> list[NDArray]:
            # none from a linear fit that ran away (K ~ 1e150 seen on an order-2 fit)
            try:
                th = _exchange_theta(th, rig) if exchanged else th
                z0 = self._start(th, order, rig, dt, a, fc_, cv_, line)
            except (ValueError, OverflowError, ZeroDivisionError):
                return []
            return [z0] if np.all(np.isfinite(z0)) else []

        th1 = aux.fits_[1].theta
        starts = start(th1, 1, fc, cv)
        if fc > 0 or cv > 0:
            starts += start(th1, 1, 0.0, 0.0)
        run = objective(1)
        # the linear fit off the filter's domain (a Whittle fit that ran away): the roll
        # spectrum's peak, 10 % damping, the forcing at twice the peak
        fit = best(run, starts) or scoring(run, self._generic_start(1, rig, dt, a, b, line))
        order = 1
        # order 2 on every record: two real poles (a turbulence without a resonance),
        # kept on this likelihood's own ratio test (1 %). Not only where the linear fit's
        # test chose it: in its <= 15 Hz band Whittle proposed order 1 on 14 of 40 runs of
        # a two-real-pole forcing, whose order-1 fits then erred 3.5 SE (docs/VALIDATION)
        if 2 in aux.fits_:
            th2 = aux.fits_[2].theta
            starts2 = start(th2, 2, fc, cv) + [two_poles(fit[0])]
            if math.exp(th2[3]) < 1.0:  # the linear fit's forcing resonant: exchanged too
                starts2 += start(th2, 2, fc, cv, exchanged=True)
            run2 = objective(2)
            fit2 = best(run2, starts2)
            self.order_lr_ = 2.0 * (fit[1] - fit2[1]) if fit2 is not None else math.nan
            # and not absurd against order 1: a runaway order-2 optimum (K 8.2x, D 20x,
            # innovations far from white, seed 51 of the session-7 grid) passed the LR test
            self.order2_k_ratio_ = math.exp(2.0 * (fit2[0][0] - fit[0][0])) if fit2 else math.nan
            if (
                fit2 is not None
                and self.order_lr_ > CHI2_1_99
                and 1.0 / ORDER2_MAX_K_RATIO < self.order2_k_ratio_ < ORDER2_MAX_K_RATIO
            ):
                order, run, fit = 2, run2, fit2
        self.forcing_order_ = order
        z, f0, info, converged = fit
        # global identifiability of the roll frequency (frequency_profile): a second
        # optimum the record cannot tell from this one, or a likelihood merely broad
        prof = profile_frequency(run, fit)
        z, f0, info, converged = prof.z, prof.nll, prof.info, prof.converged
        self.exchange_lr_, self.profile_interval_ = prof.lr_min, prof.interval
        K_best = math.exp(2.0 * z[0]) / rig.alpha
        self.exchanged_ = None
        if prof.island is not None:
            s_i, lr, _ = prof.island
            self.exchanged_ = (K_best, K_best * math.exp(2.0 * s_i))
            self.ambiguity_ = (
                f"the roll frequency's 95 % profile-likelihood set has two islands: K "
                f"{self.exchanged_[1]:.4g} beside {K_best:.4g} (likelihood ratio {lr:.1f} "
                f"< {CHI2_1_95}, a point outside the bound between: a heavily damped roll "
                "mode and the forcing's pole trade places)"
            )
        # a resonant second-order forcing and the roll mode enter the motion only through
        # the product of their spectra: exchanged, they fit exactly as well without a
        # bearing (with one, its feedback picked the wrong one on 2 of 4 seeds with
        # likelihood ratios of 6-12, docs/IDENTIFICATION.md). Two real poles cannot take
        # the roll mode's place; a forcing whose resonance the record shows (any damping
        # fits better by the 5 % likelihood-ratio test) leaves the pair undecided
        self.resonance_lr_ = math.nan
        if order == 2:
            zr = z.copy()
            zr[3] = math.log(1.0 + math.exp(z[3]))
            fitr = best(objective(2, resonant=True), [zr, _exchange(zr)])
            if fitr is not None:
                self.resonance_lr_ = lr = 2.0 * (f0 - fitr[1])
                zw = math.exp(fitr[0][3])
                if lr > CHI2_1_95 and zw < 1.0:
                    ka, kb = (math.exp(2.0 * fitr[0][i]) / rig.alpha for i in (0, 2))
                    self.exchanged_ = (ka, kb)
                    self.ambiguity_ = (
                        f"the forcing has a resonance (zeta_w {zw:.2f}; likelihood ratio "
                        f"{lr:.1f} over two real poles) that trades places with the roll "
                        f"mode (K {ka:.4g} or {kb:.4g}: the motion holds only the product "
                        "of the two spectra)"
                    )
        if not np.all(np.isfinite(info)):
            raise ValueError("the filter's information matrix is not finite at its optimum")
        cov_z = np.linalg.pinv(info, rcond=1e-12, hermitian=True)
        *_, K, D, _, _ = state_space(z, order, vib, rig, cv)
        jac = np.zeros((2, z.size))
        jac[0, 0] = 2.0 * K
        jac[1, 0] = jac[1, 1] = D
        cov = jac @ cov_z @ jac.T
        self.stiffness_, self.damping_ = float(K), float(D)
        # the breadth the profile found (frequency_profile): K's profile interval, and D's
        # lower bound from the in-bound ladder points; only where a ladder point is within
        # the bound (a broad likelihood):
        # elsewhere the interpolation reaches far out of the quadratic region and widened
        # K's SE ~40 % beyond what the errors were (K coverage 98.4 %, session 8)
        in_bound = inside(prof.points)
        lo, hi = prof.interval
        k_wide = K * (math.exp(2.0 * hi) - math.exp(2.0 * lo)) / (2.0 * Z_95) if in_bound else 0.0
        d_in = [float(state_space(zi, order, vib, rig, cv)[-3]) for zi in in_bound]
        k_fisher = math.sqrt(max(cov[0, 0], 0.0))
        self.stiffness_se_ = float(max(k_fisher, k_wide))
        self.damping_se_ = float(max(math.sqrt(max(cov[1, 1], 0.0)), breadth_se(d_in, D)))
        self.profile_widened_ = bool(k_wide > k_fisher)
        # K's standard error on the log scale (the identifiability gate of _stationary_ml):
        # the 95 % profile set's width in log K over 2 x 1.96 where a ladder point is in the
        # bound (the set of a heavily damped mode is skewed: x0.24-x1.2 of the optimum's K
        # on session 9's D -0.5 failures, a linear SE of 24 % but a factor of 5), else
        # Cramer-Rao's relative SE; and the interval itself, in K
        log_wide = (hi - lo) / Z_95 if in_bound else 0.0
        self.stiffness_log_se_ = float(max(k_fisher / K, log_wide))
        self.stiffness_interval_ = (
            (float(K * math.exp(2.0 * lo)), float(K * math.exp(2.0 * hi)))
            if log_wide > k_fisher / K
            else (
                float(K * math.exp(-Z_95 * k_fisher / K)),
                float(K * math.exp(Z_95 * k_fisher / K)),
            )
        )
        self.damping_ratio_ = float(math.exp(z[1]))
        # the rig's equivalent linear damping: the aerodynamic D, the viscous share and
        # Booton's share of the Coulomb bearing at the record's rate spread (a 0.1 s
        # Savitzky-Golay rate). Until session 10 this was Whittle's start, whose damping
        # had run away (-18435) or sat above D on 121 of session 9's 1116 fitted runs
        win = max(5, int(round(0.1 / dt)) | 1)
        rate = signal.savgol_filter(phi, win, 2, deriv=1, delta=dt) if phi.size > win else phi
        self.rate_rms_ = float(np.std(rate))
        ab = rig.alpha * rig.beta
        self.coulomb_share_per_rad_s2_ = (
            -math.sqrt(2.0 / math.pi) / (self.rate_rms_ * ab) if self.rate_rms_ > 0 else 0.0
        )
        self.damping_total_ = float(D + (-cv / ab) + fc * self.coulomb_share_per_rad_s2_)
        self.z_, self.nll_, self.converged_ = z, f0, converged
        nf = 1 if order == 1 else 2
        self.vibration_ = (
            (math.exp(z[5 + nf]) / (2 * math.pi), math.exp(z[6 + nf]), math.exp(z[7 + nf]))
            if vib
            else None
        )
        _, v, sv = run(z)
        l00 = np.sqrt(sv[:, 0])
        l10 = sv[:, 1] / l00
        l11 = np.sqrt(np.maximum(sv[:, 2] - l10 * l10, 1e-300))
        self.innovations_ = np.column_stack([v[:, 0] / l00, (v[:, 1] - l10 * v[:, 0] / l00) / l11])
        ps = [stats.chi2.sf(ljung_box(self.innovations_[:, c], 20), 20) for c in range(2)]
        self.whiteness_p_ = float(min(1.0, 2.0 * min(ps)))
        return self

    @staticmethod
    def _generic_start(order: int, rig, dt, a, b, line) -> NDArray:
        f, pxx = signal.welch(a, fs=1.0 / dt, nperseg=min(a.size, int(8.0 / dt)))
        band = (f > 0.2) & (f < 15.0)
        wn = 2.0 * math.pi * float(f[band][np.argmax(pxx[band])])
        forcing = [math.log(2.0 * wn)] if order == 1 else [math.log(2.0 * wn), math.log(0.5)]
        r1 = max(float(np.var(np.diff(a, 2))) / 6.0, 1e-20)
        r2 = max(0.05 * float(np.var(b)), 1e-20)
        z = [
            math.log(wn),
            math.log(0.1),
            *forcing,
            math.log(max(float(np.std(b)), 1e-12)),
            math.log(r1),
            math.log(r2),
        ]
        return np.array(z + _line_start(line))

    @staticmethod
    def _start(th: NDArray, order: int, rig, dt, a, fc, cv, line) -> NDArray:
        """The linear likelihood's estimate ``th`` of forcing ``order`` with the bearing's
        share taken out (Booton's linearisation at the record's rate spread), its forcing
        (order 2: the damping at least 1.05, two real poles) and noises."""
        K, D_tot = float(th[0]), float(th[1])
        win = max(5, int(round(0.1 / dt)) | 1)
        sig_p = float(np.std(signal.savgol_filter(a, win, 2, deriv=1, delta=dt)))
        d_share = -(fc * SQRT_2_PI / max(sig_p, 1e-9) + cv) / (rig.alpha * rig.beta)
        D = D_tot - d_share
        if D >= -1e-3 * abs(D_tot):
            D = 0.5 * D_tot
        wn = math.sqrt(max(K * rig.alpha, 1e-9))
        zeta = -D * rig.alpha * rig.beta / (2.0 * wn)
        if order == 1:
            fa = math.exp(th[2])
            forcing = [math.log(fa)]
            var_w = math.exp(th[3]) * dt / (2.0 * fa)
        else:
            fa, fb = math.exp(th[2]), math.exp(th[3])
            forcing = [math.log(fa), math.log(max(fb - 1.0, 0.05))]
            var_w = math.exp(th[4]) * dt / (4.0 * fb * fa**3)
        # the encoder's noise: the band of the linear fit may not see it (a flat direction
        # there); the second difference of the record does (6 sigma^2 for white noise)
        r1 = max(math.exp(float(th[-2])), float(np.var(np.diff(a, 2))) / 6.0, 1e-20)
        z = [
            math.log(wn),
            math.log(max(zeta, 1e-4)),
            *forcing,
            0.5 * math.log(var_w),
            math.log(r1),
            float(th[-1]),
        ]
        return np.array(z + _line_start(line))

    def summary(self) -> dict[str, Any]:
        if not hasattr(self, "damping_"):
            raise NotFittedError("CoulombFilterML is not fitted yet: call fit first")
        return {
            "damping_ml": self.damping_,
            "damping_ml_se": self.damping_se_,
            "stiffness_ml": self.stiffness_,
            "stiffness_ml_se": self.stiffness_se_,
            "forcing_order": self.forcing_order_,
            "ml_fit_p": self.whiteness_p_,
            "damping_ml_total": self.damping_total_,
            "ml_method": "filter",
        }
