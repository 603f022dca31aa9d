"""The bearing in the stationary-stretch likelihood: indirect inference over the rig.

:class:`rollpipe.models.linear_ml.LinearRollML` is the exact Whittle likelihood of the
*linear* rig. A Coulomb bearing ``T_f = F sign(p)`` is a feedback: its torque depends on
the rate, which depends on the past turbulence, so it cannot enter the band-limited
frequency-domain likelihood as an open-loop input (measured, docs/IDENTIFICATION.md:
with the true ``sign(p)`` and a band to 15 Hz the damping came out -0.57 for a truth of
-0.246; with the band to Nyquist -0.26, but with the sign of a differentiated encoder of
0.03 deg noise -0.61: the input's edges carry the answer, and a real rate's sign does not
have them). Without the input the likelihood returns the motion's *total* linear damping,
aerodynamic plus the bearing's effective share (close to Booton's statistical
linearisation, within 3-7 % of the total).

So the bearing's torque enters where it acts, in the rig's equation of motion, and the
aerodynamic parameters are found by indirect inference (Gourieroux, Monfort & Renault,
J. Appl. Econometrics 8 (1993) S85; Smith, ibid. S63): the linear likelihood is the
*auxiliary* estimator ``theta_hat`` on the record; the rig with the bearing (``F`` and the
viscous coefficient from the friction stage, static friction, stick-slip) is simulated
with candidate parameters ``theta`` (the aerodynamic ``K`` and ``D``, the turbulence's
Gauss-Markov parameters, the two noise levels), ``S`` times with fixed random streams,
and the auxiliary estimator refitted on each; ``theta`` solves
``mean_S theta_hat_sim(theta) = theta_hat`` (Newton's method on ``K``, ``D`` and the
turbulence's parameters together, a finite-difference Jacobian updated by Broyden's rule;
the noise levels bind as the identity). It is consistent where the simulator is the data's model (the
aux estimator's probability limit is a smooth, invertible function of ``theta``), and the
bearing is used as a torque, never as an equivalent viscous term. The covariance is
``J^-1 C J^-T (1 + 1/S)`` with ``C`` the auxiliary Cramer-Rao covariance of those
parameters on the record and ``J`` the binding function's Jacobian, measured at the
solution by perturbing each of them with the same streams.

The simulator is a semi-implicit Euler scalar loop on a fine grid (numba: dozens of
simulations of 10^5 steps per run; the same loop in Python costs ~1 s each).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rollpipe.errors import NotFittedError
from rollpipe.models.linear_ml import LinearRollML, OrderFit, RigConstants

#: largest fine step of the bearing simulator [s]
FINE_STEP_S = 2.5e-4


@dataclass(frozen=True)
class Bearing:
    """The bearing as the friction stage measured it (per unit roll inertia).

    ``coulomb_rad_s2 = mu r N / I`` (sliding), ``viscous_1_s = c / I``,
    ``static_factor`` static over sliding friction (>= 1).
    """

    coulomb_rad_s2: float = 0.0
    viscous_1_s: float = 0.0
    static_factor: float = 1.0

    @property
    def present(self) -> bool:
        return self.coulomb_rad_s2 > 0 or self.viscous_1_s > 0


def _rig_run_py(  # pragma: no cover - compiled by numba (see _kernel)
    n_out, sub, h, burn, alpha, beta, K, D, fc, fstat, cv, order, f0, f1, f2, xi
):
    """phi, p, w on the output grid and the stuck fraction (module doc)."""
    phi_o = np.empty(n_out)
    p_o = np.empty(n_out)
    w_o = np.empty(n_out)
    phi = 0.0
    p = 0.0
    w = 0.0
    v = 0.0
    stuck = False
    n_stuck = 0
    total = burn + n_out * sub
    for i in range(total):
        if order == 1:
            w = f0 * w + f1 * xi[i]
        else:
            v += (-2.0 * f1 * f0 * v - f0 * f0 * w) * h + f2 * xi[i]
            w += v * h
        a_aero = alpha * (-K * phi + w)
        if stuck:
            if abs(a_aero) > fstat:
                stuck = False
                p = (a_aero - fc * math.copysign(1.0, a_aero)) * h
        else:
            s = 1.0 if p > 0 else (-1.0 if p < 0 else 0.0)
            if s == 0.0:
                s = math.copysign(1.0, a_aero)
            acc = a_aero + alpha * D * beta * p - fc * s - cv * p
            pn = p + acc * h
            if fc > 0 and pn * p < 0 and abs(a_aero) <= fstat:
                pn = 0.0
                stuck = True
            p = pn
        phi += p * h
        if i >= burn:
            if stuck:
                n_stuck += 1
            if (i - burn + 1) % sub == 0:
                k = (i - burn + 1) // sub - 1
                phi_o[k] = phi
                p_o[k] = p
                w_o[k] = w
    return phi_o, p_o, w_o, n_stuck / (n_out * sub)


_KERNEL: list[Any] = []


def _kernel() -> Any:
    """The compiled rig loop, built at first use (importing numba costs ~0.3 s: a
    process that never fits a bearing never pays it)."""
    if not _KERNEL:
        from numba import njit

        _KERNEL.append(njit(cache=True)(_rig_run_py))
    return _KERNEL[0]


def simulate_record(
    n: int,
    dt_s: float,
    rig: RigConstants,
    theta: NDArray,
    order: int,
    bearing: Bearing,
    rng: np.random.Generator,
) -> tuple[NDArray, NDArray, float]:
    """(phi_meas [rad], cl_meas, stuck fraction) of the rig with its bearing.

    ``theta`` is in :mod:`rollpipe.models.linear_ml`'s parameters (``K``, ``D``, the
    turbulence's log-parameters in Whittle's normalisation, the two noise levels), so the
    auxiliary estimator's own fit is a valid simulator input.
    """
    sub = max(1, math.ceil(dt_s / FINE_STEP_S - 1e-9))
    h = dt_s / sub
    K, D = float(theta[0]), float(theta[1])
    wn = math.sqrt(max(rig.alpha * K, 1e-9))
    zeta = max(-D * rig.alpha * rig.beta / (2.0 * wn), 1e-3)
    burn = int(min(max(5.0, 8.0 / (zeta * wn)), 60.0) / h)
    ex = [math.exp(min(float(x), 700.0)) for x in theta[2:]]
    if order == 1:
        a, s = ex[0], ex[1]
        sigma = math.sqrt(s * dt_s / (2.0 * a))  # S_w = s / (w^2 + a^2), E|W|^2 = 2 pi S / dt
        c = math.exp(-a * h)
        f0, f1, f2 = c, sigma * math.sqrt(1.0 - c * c), 0.0
    else:
        wf, zf, s = ex[0], ex[1], ex[2]
        f0, f1, f2 = wf, zf, math.sqrt(s * dt_s * h)
    n1, n2 = ex[-2], ex[-1]
    xi = rng.standard_normal(burn + n * sub)
    phi, p, w, stuck = _kernel()(
        n,
        sub,
        h,
        burn,
        rig.alpha,
        rig.beta,
        K,
        D,
        bearing.coulomb_rad_s2,
        bearing.coulomb_rad_s2 * bearing.static_factor,
        bearing.viscous_1_s,
        order,
        f0,
        f1,
        f2,
        xi,
    )
    cl = -K * phi + D * rig.beta * p + w
    phi_m = phi + math.sqrt(n1) * rng.standard_normal(n)
    cl_m = cl + math.sqrt(n2) * rng.standard_normal(n)
    return phi_m, cl_m, float(stuck)


class BearingML:
    """Aerodynamic stiffness and damping of a stationary stretch with a bearing (module doc).

    Parameters
    ----------
    replicas : int
        Simulated records per evaluation of the binding function (``S``).
    iterations : int
        Largest number of Newton steps (fewer once the record's auxiliary ``K`` and ``D``
        are met within 0.1 of their standard errors).
    seed : int
        Seed of the simulations' streams (the estimate is a deterministic function of
        the record and the seed).
    band_hz, orders, order_p
        Of the auxiliary :class:`LinearRollML`.

    Attributes
    ----------
    stiffness_, stiffness_se_, damping_, damping_se_ : float
        The aerodynamic ``K`` [-/rad] and ``D`` (``damping_total`` per p_hat, the bearing
        excluded) with their standard errors.
    total_damping_, total_damping_se_ : float
        The auxiliary (linear) likelihood's damping on the record: the aerodynamic
        damping plus the bearing's effective share.
    forcing_order_, fit_p_ : int, float
        The auxiliary fit's forcing order and goodness-of-fit p-value.
    stuck_fraction_ : float
        The simulated rig's time at rest on the bearing at the solution.
    jacobian_ : ndarray (2, 2)
        ``d(K, D)_aux / d(K, D)``.
    method_ : str
        ``"whittle"`` (no bearing: the auxiliary fit is the estimate) or
        ``"whittle+indirect"``.
    """

    def __init__(
        self,
        replicas: int = 6,
        iterations: int = 6,
        seed: int = 0,
        band_hz: tuple[float, float] | None = None,
        orders: tuple[int, ...] = (1, 2),
        order_p: float = 0.01,
    ) -> None:
        self.replicas = replicas
        self.iterations = iterations
        self.seed = seed
        self.aux = LinearRollML(band_hz=band_hz, orders=orders, order_p=order_p)

    def fit(
        self,
        time_s: NDArray,
        phi_rad: NDArray,
        cl: NDArray,
        rig: RigConstants,
        bearing: Bearing | None = None,
    ) -> BearingML:
        t = np.asarray(time_s, dtype=float)
        aux = self.aux.fit(t, phi_rad, cl, rig)
        bearing = bearing or Bearing()
        self.forcing_order_, self.fit_p_ = aux.forcing_order_, aux.fit_p_
        self.total_damping_, self.total_damping_se_ = aux.damping_, aux.damping_se_
        if not bearing.present:
            self.method_ = "whittle"
            self.stiffness_, self.damping_ = aux.stiffness_, aux.damping_
            self.stiffness_se_, self.damping_se_ = aux.stiffness_se_, aux.damping_se_
            self.stuck_fraction_ = 0.0
            self.jacobian_ = np.eye(2)
            self.binding_gap_ = np.zeros(2)
            return self
        self.method_ = "whittle+indirect"
        dt = float(np.median(np.diff(t)))
        like = aux.chosen_
        target = like.theta.copy()
        # (K, D) and the turbulence's parameters interact through the bearing (its share
        # of the damping depends on the response's spread, which the forcing sets): they
        # are solved together by Newton's method on the binding function, with a
        # finite-difference Jacobian (common random streams) updated by Broyden's rule;
        # the noise levels' binding is the identity
        free = np.arange(len(target) - 2)
        se_aux = np.sqrt(np.clip(np.diag(like.cov), 0.0, None))
        theta = target.copy()

        def bind(th: NDArray) -> tuple[NDArray, float]:
            return self._binding(t, dt, rig, th, like, bearing)

        B, stuck = bind(theta)
        J = self._jacobian(bind, theta, B, free)
        for _ in range(self.iterations):
            gap = target - B
            if np.all(np.abs(gap[:2]) <= 0.1 * np.maximum(se_aux[:2], 1e-12)):
                break
            step = np.linalg.lstsq(J, gap[free], rcond=None)[0]
            new = theta.copy()
            new[free] += step
            new[free.size :] += gap[free.size :]
            new = self._stable(new, theta)
            B_new, stuck = bind(new)
            dx, dB = (new - theta)[free], (B_new - B)[free]
            if float(dx @ dx) > 0:
                J = J + np.outer(dB - J @ dx, dx) / float(dx @ dx)  # Broyden
            theta, B = new, B_new
        J = self._jacobian(bind, theta, B, free)
        cov_aux = like.cov[np.ix_(free, free)]
        Jinv = np.linalg.pinv(J)
        cov = Jinv @ cov_aux @ Jinv.T * (1.0 + 1.0 / self.replicas)
        se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        self.jacobian_ = J
        self.stiffness_, self.damping_ = float(theta[0]), float(theta[1])
        self.stiffness_se_, self.damping_se_ = float(se[0]), float(se[1])
        self.stuck_fraction_ = stuck
        self.theta_ = theta
        #: what the binding function still misses at the solution, in auxiliary SEs
        self.binding_gap_ = (target - B)[:2] / np.maximum(se_aux[:2], 1e-300)
        return self

    @staticmethod
    def _stable(new: NDArray, old: NDArray) -> NDArray:
        """Keep a Newton step stable (K > 0, D < 0) and its log-parameters within e^1."""
        out = new.copy()
        out[2:] = old[2:] + np.clip(new[2:] - old[2:], -1.0, 1.0)
        if out[0] <= 0:
            out[0] = 0.5 * old[0]
        if out[1] >= 0:
            out[1] = 0.5 * old[1]
        return out

    @staticmethod
    def _jacobian(bind, theta: NDArray, B: NDArray, free: NDArray) -> NDArray:
        """d B[free] / d theta[free] by forward differences on the same streams."""
        J = np.empty((free.size, free.size))
        for col, j in enumerate(free):
            step = 0.1 if j >= 2 else 0.1 * abs(theta[j])
            if j == 1:
                step = -step  # toward more damping: stays stable
            pert = theta.copy()
            pert[j] += step
            moved, _ = bind(pert)
            J[:, col] = (moved[free] - B[free]) / step
        return J

    def _binding(
        self,
        t: NDArray,
        dt: float,
        rig: RigConstants,
        theta: NDArray,
        like: OrderFit,
        bearing: Bearing,
    ) -> tuple[NDArray, float]:
        """Mean auxiliary estimate over the fixed streams, and the mean stuck fraction."""
        fits, stuck = [], []
        for r in range(self.replicas):
            rng = np.random.default_rng([self.seed, r])
            phi, cl, st = simulate_record(t.size, dt, rig, theta, like.order, bearing, rng)
            fits.append(self.aux.refit(t, phi, cl, rig, like.order, theta))
            stuck.append(st)
        return np.mean(fits, axis=0), float(np.mean(stuck))

    def summary(self) -> dict[str, Any]:
        """Scalars for an artifact (issue 11's names, and the auxiliary total)."""
        if not hasattr(self, "damping_"):
            raise NotFittedError("BearingML is not fitted yet: call fit first")
        return {
            "damping_ml": self.damping_,
            "damping_ml_se": self.damping_se_,
            "stiffness_ml": self.stiffness_,
            "stiffness_ml_se": self.stiffness_se_,
            "forcing_order": self.forcing_order_,
            "ml_fit_p": self.fit_p_,
            "damping_ml_total": self.total_damping_,
            "ml_method": self.method_,
            "ml_stuck_fraction": self.stuck_fraction_,
            "ml_binding_gap": float(np.max(np.abs(self.binding_gap_))),
        }
