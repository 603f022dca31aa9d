"""Aerodynamic rolling-moment models, with and without internal (lag) states.

The simulator builds its truth models from these (``model_from_spec`` of a spec's
``aero`` section); aerodynamic candidates of the discrepancy loop can use them too
(the lag and Goman-Khrabrov models carry the internal states those candidates need,
on top of a derivative model). Every model is a callable with the signature of
:func:`rollpipe.physics.rig_integrator.simulate_ftr`'s ``aero_fn``::

    cl, xdot = model(phi, p, alpha, beta, alphadot, betadot, t, x)

with angles in rad, rates in rad/s, ``t`` in s and ``x`` a tuple of internal states
(empty for a stateless model); ``xdot`` is the tuple of their time derivatives [1/s].
``n_states`` gives the length of ``x`` and ``initial_state(phi, alpha, beta)`` a
start value. Models use arithmetic only (plus :func:`_tanh`), so the same code runs
on floats inside the integrator loop and on numpy arrays for truth totals.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np


def _tanh(v: Any) -> Any:
    return math.tanh(v) if isinstance(v, float) else np.tanh(v)


@dataclass(frozen=True)
class DerivativeModel:
    """Nonlinear derivative model (angles rad, hat rates ``r b/2V``).

    ``Cl = cl0 + Clbeta(alpha) beta + cl_beta3 beta^3 + cl_beta5 beta^5
    + cl_alpha_phi alpha phi + cl_p p_hat + (cl_betadot + cl_betadot_beta2 beta^2)
    betadot_hat + cl_alphadot alphadot_hat``, with
    ``Clbeta(alpha) = sum_k cl_beta[k] (alpha - alpha_ref)^k``.

    A positive ``cl_betadot`` at small beta is destabilising (wing rock, the
    paper's finding), a positive ``cl_beta`` with negative ``cl_beta3`` is a double
    well (wing drop / roll-off).
    """

    b_over_2v: float
    alpha_ref_rad: float
    cl0: float = 0.0
    cl_beta: tuple[float, ...] = (0.0,)
    cl_beta3: float = 0.0
    cl_beta5: float = 0.0
    cl_alpha_phi: float = 0.0
    cl_p: float = 0.0
    cl_betadot: float = 0.0
    cl_betadot_beta2: float = 0.0
    cl_alphadot: float = 0.0

    n_states = 0

    def steady_states(self, phi: Any, alpha: Any, beta: Any) -> tuple[Any, ...]:
        return ()

    def initial_state(self, phi: float, alpha: float, beta: float) -> tuple[float, ...]:
        return ()

    def static_part(self, phi: Any, alpha: Any, beta: Any) -> Any:
        da = alpha - self.alpha_ref_rad
        clb = 0.0
        for c in reversed(self.cl_beta):
            clb = clb * da + c
        b2 = beta * beta
        return (
            self.cl0
            + beta * (clb + b2 * (self.cl_beta3 + self.cl_beta5 * b2))
            + self.cl_alpha_phi * alpha * phi
        )

    def rate_part(self, p: Any, beta: Any, alphadot: Any, betadot: Any) -> Any:
        k = self.b_over_2v
        return k * (
            self.cl_p * p
            + (self.cl_betadot + self.cl_betadot_beta2 * beta * beta) * betadot
            + self.cl_alphadot * alphadot
        )

    def __call__(self, phi, p, alpha, beta, alphadot, betadot, t, x):  # noqa: ANN001
        cb = self.cl_beta
        if len(cb) == 1:  # fast path of static_part + rate_part (the integrator's loop)
            b2 = beta * beta
            cl = (
                self.cl0
                + beta * (cb[0] + b2 * (self.cl_beta3 + self.cl_beta5 * b2))
                + self.cl_alpha_phi * alpha * phi
                + self.b_over_2v
                * (
                    self.cl_p * p
                    + (self.cl_betadot + self.cl_betadot_beta2 * b2) * betadot
                    + self.cl_alphadot * alphadot
                )
            )
            return cl, ()
        return self.static_part(phi, alpha, beta) + self.rate_part(p, beta, alphadot, betadot), ()


@dataclass(frozen=True)
class PolynomialModel:
    """Classic wing-rock polynomial in nondimensional time ``tau = 2 V t / b``.

    ``Cl = cl0 + a1 phi + a2 phi' + a3 phi^3 + a4 phi^2 phi' + a5 phi phi'^2`` with
    ``phi' = dphi/dtau = p b/2V``. With ``a1 < 0``, ``a2 > 0``, ``a4 < 0`` the
    Krylov-Bogoliubov limit-cycle amplitude is ``2 sqrt(-a2/a4)`` [rad].
    """

    b_over_2v: float
    cl0: float = 0.0
    a1: float = 0.0
    a2: float = 0.0
    a3: float = 0.0
    a4: float = 0.0
    a5: float = 0.0

    n_states = 0

    def steady_states(self, phi: Any, alpha: Any, beta: Any) -> tuple[Any, ...]:
        return ()

    def initial_state(self, phi: float, alpha: float, beta: float) -> tuple[float, ...]:
        return ()

    def __call__(self, phi, p, alpha, beta, alphadot, betadot, t, x):  # noqa: ANN001
        ph = p * self.b_over_2v
        cl = (
            self.cl0
            + phi * (self.a1 + self.a3 * phi * phi)
            + ph * (self.a2 + self.a4 * phi * phi + self.a5 * phi * ph)
        )
        return cl, ()


@dataclass(frozen=True)
class LagModel:
    """Attached derivative model plus a first-order lag on the separated part.

    ``Cl = Cl_att + x``, ``T (b/2V) x' + x = x_ss(beta)``, the aerodynamic transfer
    function ``C_sep/(1 + T s)`` on beta (``s`` nondimensional) with
    ``x_ss = c_sep beta`` or, with ``beta_sat``, the saturating
    ``c_sep beta_sat tanh(beta/beta_sat)`` (a lag that drives a limit cycle).
    """

    attached: DerivativeModel
    c_sep: float
    t_lag: float
    beta_sat_rad: float | None = None

    n_states = 1

    def separated_steady(self, beta: Any) -> Any:
        if self.beta_sat_rad is None:
            return self.c_sep * beta
        return self.c_sep * self.beta_sat_rad * _tanh(beta / self.beta_sat_rad)

    def steady_states(self, phi: Any, alpha: Any, beta: Any) -> tuple[Any, ...]:
        """Internal states at rest (works on arrays)."""
        return (self.separated_steady(beta),)

    def initial_state(self, phi: float, alpha: float, beta: float) -> tuple[float, ...]:
        return tuple(float(v) for v in self.steady_states(phi, alpha, beta))

    def __call__(self, phi, p, alpha, beta, alphadot, betadot, t, x):  # noqa: ANN001
        xs = x[0]
        att = self.attached
        cl_att = att.static_part(phi, alpha, beta) + att.rate_part(p, beta, alphadot, betadot)
        tau_s = self.t_lag * att.b_over_2v
        return cl_att + xs, ((self.separated_steady(beta) - xs) / tau_s,)


@dataclass(frozen=True)
class GomanKhrabrovModel:
    """Attached derivative model plus Goman-Khrabrov separation states of each wing.

    Each wing half sees ``alpha_w = alpha +/- (k_beta beta + eta_p p_hat)`` (right
    wing +); its attached-flow fraction obeys
    ``tau1 (b/2V) x' + x = x0(alpha_w - tau2 (b/2V) alphadot_w)`` with
    ``x0(a) = (1 - tanh((a - alpha_star)/width))/2``. The rolling moment of the
    asymmetric loss is ``c_gk (x_left - x_right)``: a right wing that separates
    more drops (positive roll).
    """

    attached: DerivativeModel
    c_gk: float
    alpha_star_rad: float
    width_rad: float
    k_beta: float = 1.0
    eta_p: float = 0.5
    tau1: float = 10.0
    tau2: float = 0.0

    n_states = 2

    def x0(self, a: Any) -> Any:
        return 0.5 * (1.0 - _tanh((a - self.alpha_star_rad) / self.width_rad))

    def _wing_inputs(self, p, alpha, beta, alphadot, betadot):  # noqa: ANN001, ANN202
        k = self.attached.b_over_2v
        d = self.k_beta * beta + self.eta_p * p * k
        dd = self.k_beta * betadot
        lag = self.tau2 * k
        right = alpha + d - lag * (alphadot + dd)
        left = alpha - d - lag * (alphadot - dd)
        return right, left

    def steady_states(self, phi: Any, alpha: Any, beta: Any) -> tuple[Any, ...]:
        """Internal states at rest (works on arrays)."""
        right, left = self._wing_inputs(0.0, alpha, beta, 0.0, 0.0)
        return (self.x0(right), self.x0(left))

    def initial_state(self, phi: float, alpha: float, beta: float) -> tuple[float, ...]:
        return tuple(float(v) for v in self.steady_states(phi, alpha, beta))

    def __call__(self, phi, p, alpha, beta, alphadot, betadot, t, x):  # noqa: ANN001
        xr, xl = x
        cl_att, _ = self.attached(phi, p, alpha, beta, alphadot, betadot, t, ())
        right, left = self._wing_inputs(p, alpha, beta, alphadot, betadot)
        tau_s = self.tau1 * self.attached.b_over_2v
        return (
            cl_att + self.c_gk * (xl - xr),
            ((self.x0(right) - xr) / tau_s, (self.x0(left) - xl) / tau_s),
        )
