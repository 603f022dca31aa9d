"""Free-to-roll rig equation of motion: fixed-step RK4 with Coulomb stick-slip.

``Ixx phi'' = qbar S b (Cl_aero + Cl_forcing) - T_f``, ``T_f = mu r N sign(phi') + c phi'``
with ``N`` the radial bearing load of RUN_FORMAT.md (aerodynamic normal force and
weights). The integrator is a tight scalar loop (RK4 on a fine internal grid, the
output taken every ``substeps`` steps); a sign change of ``phi'`` inside a step is
located by regula falsi, and the model sticks there when the aerodynamic torque is
within the static friction limit. The rig's constants are
:class:`rollpipe.physics.rig.RigParams`; aerodynamic models with internal states are
in :mod:`rollpipe.physics.aero_states`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rollpipe.physics.kinematics import ftr_alpha_beta
from rollpipe.physics.rig import RigParams

#: Default largest internal step [s] (RK4 error ~ (omega h)^5 per step: tiny at 2.5 ms).
MAX_STEP_S = 0.0025


@dataclass
class FtrResult:
    """Integrated rig motion on the output grid (and on the fine internal grid)."""

    t_s: NDArray
    phi_rad: NDArray
    p_rad_s: NDArray
    x: NDArray  # (n, n_states)
    stuck: NDArray  # bool: at rest on the bearing (static friction holds)
    t_fine: NDArray
    phi_fine: NDArray
    p_fine: NDArray
    x_fine: NDArray
    stuck_fine: NDArray
    substeps: int
    step_s: float
    stop_impacts: list[tuple[float, float]] = field(default_factory=list)


class _Stateless:
    """Adapter: a plain ``aero_fn(...) -> cl`` as a model with no internal state."""

    n_states = 0

    def __init__(self, fn: Callable[..., float]) -> None:
        self.fn = fn

    def initial_state(self, phi: float, alpha: float, beta: float) -> tuple[float, ...]:
        return ()

    def __call__(self, phi, p, alpha, beta, alphadot, betadot, t, x):  # noqa: ANN001
        return self.fn(phi, p, alpha, beta, alphadot, betadot, t, x), ()


def as_model(aero_fn: Any) -> Any:
    """Return ``aero_fn`` as a model object (``n_states``, ``initial_state``, call)."""
    return aero_fn if hasattr(aero_fn, "n_states") else _Stateless(aero_fn)


def half_step_grid(t_s: ArrayLike, substeps: int) -> NDArray:
    """Times of the internal grid's nodes and midpoints: ``t0 + k h/2``, k = 0..2n."""
    t = np.asarray(t_s, dtype=float)
    n_int = (t.size - 1) * substeps
    h = (t[-1] - t[0]) / n_int
    return t[0] + 0.5 * h * np.arange(2 * n_int + 1)


def choose_substeps(dt_out: float, max_step_s: float = MAX_STEP_S) -> int:
    """Internal RK4 steps per output interval for a largest step ``max_step_s``."""
    return max(1, math.ceil(dt_out / max_step_s - 1e-9))


def simulate_ftr(
    aero_fn: Any,
    t_s: ArrayLike,
    phi0_rad: float,
    p0_rad_s: float,
    rig: RigParams,
    x0: tuple[float, ...] | None = None,
    forcing: tuple[ArrayLike, ArrayLike] | None = None,
    substeps: int | None = None,
    max_step_s: float = MAX_STEP_S,
) -> FtrResult:
    """Integrate the free-to-roll rig from ``(phi0, p0)`` over the output grid ``t_s``.

    Parameters
    ----------
    aero_fn : callable or model
        ``aero_fn(phi, p, alpha, beta, alphadot, betadot, t, x)`` with ``phi``,
        ``alpha``, ``beta`` [rad], ``p``, ``alphadot``, ``betadot`` [rad/s] (dimensional;
        divide by ``2V/b`` for hat rates), ``t`` [s], ``x`` the tuple of internal
        (lag) states. A model object (``n_states`` attribute, see
        :mod:`rollpipe.physics.aero_states`) returns ``(cl, xdot)``; a plain callable returns
        ``cl`` only and gets ``x = ()``. The rig supplies alpha, beta and their rates
        from the kinematics at the sting pitch ``rig.theta_rad``. An identified model
        plugs in here.
    t_s : array_like
        Uniform output times [s].
    phi0_rad, p0_rad_s : float
        Initial roll angle [rad] and rate [rad/s].
    rig : RigParams
        True rig constants (inertia, flow, bearing, normal-force slope, roll stop).
    x0 : tuple of float, optional
        Initial internal states; default ``aero_fn.initial_state(phi0, alpha0, beta0)``.
    forcing : (times, cl) arrays, optional
        An external rolling-moment coefficient (e.g. turbulence) added to ``Cl_aero``;
        linearly interpolated onto the internal half-step grid (:func:`half_step_grid`).
    substeps : int, optional
        Internal RK4 steps per output interval (default: step <= ``max_step_s``).

    Returns
    -------
    FtrResult

    Notes
    -----
    Coulomb friction ``mu r N sign(p)`` is applied with the sign frozen over a step;
    when ``p`` changes sign inside a step the crossing is found by regula falsi, and
    the model sticks (``p = 0``, phi held) while ``|qbar S b Cl| <= k_s mu r N``
    (``k_s = static_friction_factor``), checked at every internal node. A roll stop
    clamps phi and reverses ``p`` times the restitution.
    """
    model = as_model(aero_fn)
    t = np.asarray(t_s, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError("t_s: expected at least two output times")
    dt = np.diff(t)
    if np.any(dt <= 0) or np.ptp(dt) > 1e-6 * dt.mean():
        raise ValueError("t_s: expected a uniform, increasing grid")
    dt_out = float(dt.mean())
    sub = int(substeps) if substeps is not None else choose_substeps(dt_out, max_step_s)
    n_int = (t.size - 1) * sub
    h = (t[-1] - t[0]) / n_int
    grid_half = half_step_grid(t, sub)
    if forcing is None:
        fh = [0.0] * grid_half.size
    else:
        ft, fv = (np.asarray(a, dtype=float) for a in forcing)
        fh = np.interp(grid_half, ft, fv).tolist()
    phi0 = float(phi0_rad)
    p0 = float(p0_rad_s)
    if x0 is None:
        a0, b0 = ftr_alpha_beta(phi0, rig.theta_rad)
        x0 = model.initial_state(phi0, float(a0), float(b0))
    x0 = tuple(float(v) for v in x0)
    if len(x0) != model.n_states:
        raise ValueError(f"x0: expected {model.n_states} states, found {len(x0)}")
    phis, ps, xs, stuck, impacts = _integrate(model, float(t[0]), h, n_int, phi0, p0, x0, fh, rig)
    phi_f = np.asarray(phis)
    p_f = np.asarray(ps)
    x_f = np.asarray(xs, dtype=float).reshape(n_int + 1, model.n_states)
    st_f = np.asarray(stuck, dtype=bool)
    t_f = t[0] + h * np.arange(n_int + 1)
    return FtrResult(
        t_s=t,
        phi_rad=phi_f[::sub].copy(),
        p_rad_s=p_f[::sub].copy(),
        x=x_f[::sub].copy(),
        stuck=st_f[::sub].copy(),
        t_fine=t_f,
        phi_fine=phi_f,
        p_fine=p_f,
        x_fine=x_f,
        stuck_fine=st_f,
        substeps=sub,
        step_s=h,
        stop_impacts=impacts,
    )


def _integrate(model, t0, h, n_int, phi, p, x, fh, rig):  # noqa: ANN001, ANN202, C901
    """The scalar RK4 loop (kept free of numpy calls for speed)."""
    sin, cos, asin, atan2, sqrt = math.sin, math.cos, math.asin, math.atan2, math.sqrt
    st, ct, tt = math.sin(rig.theta_rad), math.cos(rig.theta_rad), math.tan(rig.theta_rad)
    qsb_i = rig.moment_scale_nm / rig.ixx_kgm2
    qs = rig.qbar_pa * rig.area_m2
    cn0, cna = rig.cn0, rig.cn_alpha
    wr = (rig.weight_n + rig.counterweight_n) * ct
    mur_i = rig.bearing_mu * rig.bearing_radius_m / rig.ixx_kgm2
    ks = rig.static_friction_factor
    cv_i = rig.viscous_nms / rig.ixx_kgm2
    stop = rig.roll_stop_rad
    rest = rig.restitution
    m = model.n_states
    coulomb = mur_i > 0.0

    def load(cp, al):  # noqa: ANN001, ANN202
        fn = qs * (cn0 + cna * al)
        return sqrt(max(fn * fn + wr * wr - 2.0 * fn * wr * cp, 0.0))

    def rhs(tk, ph, pk, xk, s, f):  # noqa: ANN001, ANN202
        sp = sin(ph)
        cp = cos(ph)
        sb = sp * st
        al = atan2(cp * st, ct)
        ca = cos(al)
        cl, xd = model(
            ph,
            pk,
            al,
            asin(sb),
            -sp * tt * ca * ca * pk,
            cp * st * pk / sqrt(1.0 - sb * sb),
            tk,
            xk,
        )
        acc = qsb_i * (cl + f) - cv_i * pk
        if s:
            fn = qs * (cn0 + cna * al)
            acc -= s * mur_i * sqrt(max(fn * fn + wr * wr - 2.0 * fn * wr * cp, 0.0))
        return acc, xd

    def hold(tk, ph, xk, f):  # noqa: ANN001, ANN202
        """Aerodynamic and static-friction accelerations at rest, and xdot."""
        sp = sin(ph)
        cp = cos(ph)
        sb = sp * st
        al = atan2(cp * st, ct)
        cl, xd = model(ph, 0.0, al, asin(sb), 0.0, 0.0, tk, xk)
        return qsb_i * (cl + f), ks * mur_i * load(cp, al), xd

    if m == 0:

        def axpy(xk, hk, d):  # noqa: ANN001, ANN202
            return xk

        def comb(xk, h6, d1, d2, d3, d4):  # noqa: ANN001, ANN202
            return xk

    elif m == 1:

        def axpy(xk, hk, d):  # noqa: ANN001, ANN202
            return (xk[0] + hk * d[0],)

        def comb(xk, h6, d1, d2, d3, d4):  # noqa: ANN001, ANN202
            return (xk[0] + h6 * (d1[0] + 2.0 * (d2[0] + d3[0]) + d4[0]),)

    else:

        def axpy(xk, hk, d):  # noqa: ANN001, ANN202
            return tuple([a + hk * b for a, b in zip(xk, d, strict=True)])

        def comb(xk, h6, d1, d2, d3, d4):  # noqa: ANN001, ANN202
            return tuple(
                [
                    a + h6 * (e1 + 2.0 * (e2 + e3) + e4)
                    for a, e1, e2, e3, e4 in zip(xk, d1, d2, d3, d4, strict=True)
                ]
            )

    def step(tk, hk, ph, pk, xk, s, f0, fm, f1):  # noqa: ANN001, ANN202
        h2 = 0.5 * hk
        a1, d1 = rhs(tk, ph, pk, xk, s, f0)
        p2 = pk + h2 * a1
        a2, d2 = rhs(tk + h2, ph + h2 * pk, p2, axpy(xk, h2, d1), s, fm)
        p3 = pk + h2 * a2
        a3, d3 = rhs(tk + h2, ph + h2 * p2, p3, axpy(xk, h2, d2), s, fm)
        p4 = pk + hk * a3
        a4, d4 = rhs(tk + hk, ph + hk * p3, p4, axpy(xk, hk, d3), s, f1)
        h6 = hk / 6.0
        ph_n = ph + h6 * (pk + 2.0 * (p2 + p3) + p4)
        p_n = pk + h6 * (a1 + 2.0 * (a2 + a3) + a4)
        return ph_n, p_n, comb(xk, h6, d1, d2, d3, d4)

    def step_x(tk, hk, ph, xk, f0, fm, f1):  # noqa: ANN001, ANN202
        """Advance only the internal states of a model at rest."""
        if not m:
            return xk
        h2 = 0.5 * hk
        d1 = hold(tk, ph, xk, f0)[2]
        d2 = hold(tk + h2, ph, axpy(xk, h2, d1), fm)[2]
        d3 = hold(tk + h2, ph, axpy(xk, h2, d2), fm)[2]
        d4 = hold(tk + hk, ph, axpy(xk, hk, d3), f1)[2]
        return comb(xk, hk / 6.0, d1, d2, d3, d4)

    def f_at(f0, fm, f1, tau):  # noqa: ANN001, ANN202
        u = 2.0 * tau / h
        return f0 + u * (fm - f0) if u <= 1.0 else fm + (u - 1.0) * (f1 - fm)

    phis = [0.0] * (n_int + 1)
    ps = [0.0] * (n_int + 1)
    xs: list[tuple[float, ...]] = [()] * (n_int + 1)
    stuck_l = [False] * (n_int + 1)
    impacts: list[tuple[float, float]] = []
    stuck = coulomb and p == 0.0
    s = 0.0 if p == 0.0 else math.copysign(1.0, p)
    phis[0], ps[0], xs[0], stuck_l[0] = phi, p, x, stuck
    for k in range(n_int):
        tk = t0 + k * h
        f0, fm, f1 = fh[2 * k], fh[2 * k + 1], fh[2 * k + 2]
        if stuck:
            acc_aero, acc_static, _ = hold(tk, phi, x, f0)
            if abs(acc_aero) <= acc_static:
                x = step_x(tk, h, phi, x, f0, fm, f1)
                k1 = k + 1
                phis[k1], ps[k1], xs[k1], stuck_l[k1] = phi, 0.0, x, True
                continue
            stuck = False
            s = math.copysign(1.0, acc_aero)
        if not coulomb:
            s = 0.0
        elif p != 0.0:
            s = math.copysign(1.0, p)
        ph_n, p_n, x_n = step(tk, h, phi, p, x, s, f0, fm, f1)
        if coulomb and p_n * s < 0.0 and p == 0.0:
            # broke away and came back within one step (a fast moment swing): stay at rest
            ph_n, p_n, x_n = phi, 0.0, step_x(tk, h, phi, x, f0, fm, f1)
            stuck = True
        elif coulomb and p_n * s < 0.0:
            # p reverses inside the step: find the crossing with the sign frozen
            lo, p_lo, hi, p_hi = 0.0, p, h, p_n
            tau, ph_c, x_c = h, ph_n, x_n
            for _ in range(6):
                if p_lo == p_hi:
                    break
                tau = lo + (hi - lo) * p_lo / (p_lo - p_hi)
                ph_c, p_c, x_c = step(
                    tk, tau, phi, p, x, s, f0, f_at(f0, fm, f1, 0.5 * tau), f_at(f0, fm, f1, tau)
                )
                if p_c * s > 0.0:
                    lo, p_lo = tau, p_c
                else:
                    hi, p_hi = tau, p_c
                if abs(p_c) <= 1e-12 * (abs(p) + 1e-9):
                    break
            rem = h - tau
            fc = f_at(f0, fm, f1, tau)
            acc_aero, acc_static, _ = hold(tk + tau, ph_c, x_c, fc)
            if abs(acc_aero) <= acc_static:
                stuck = True
                ph_n, p_n = ph_c, 0.0
                x_n = step_x(tk + tau, rem, ph_c, x_c, fc, f_at(f0, fm, f1, tau + 0.5 * rem), f1)
            else:
                s = math.copysign(1.0, acc_aero)
                ph_n, p_n, x_n = step(
                    tk + tau, rem, ph_c, 0.0, x_c, s, fc, f_at(f0, fm, f1, tau + 0.5 * rem), f1
                )
                if p_n * s < 0.0:  # a second reversal in a sliver of a step: rest
                    p_n, stuck = 0.0, True
        if stop is not None and abs(ph_n) > stop:
            ph_n = math.copysign(stop, ph_n)
            if p_n * ph_n > 0.0:
                impacts.append((tk + h, ph_n))
                p_n = -rest * p_n
        phi, p, x = ph_n, p_n, x_n
        if coulomb and p == 0.0:
            stuck = True
        k1 = k + 1
        phis[k1], ps[k1], xs[k1], stuck_l[k1] = phi, p, x, stuck
    return phis, ps, xs, stuck_l, impacts
