"""Rig integrator against analytic solutions (issue 3, "Must show")."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import curve_fit

from rollpipe.physics.aero_states import DerivativeModel, LagModel, PolynomialModel
from rollpipe.physics.rig import RigParams
from rollpipe.physics.rig_integrator import simulate_ftr

QBAR, AREA, SPAN, V, IXX = 29800.0, 0.465, 1.36, 262.0, 0.9


def rig(**kw) -> RigParams:
    base = dict(
        theta_rad=0.0, ixx_kgm2=IXX, qbar_pa=QBAR, area_m2=AREA, span_m=SPAN, velocity_mps=V
    )
    base.update(kw)
    return RigParams(**base)


K2V = SPAN / (2 * V)
QSB = QBAR * AREA * SPAN


def test_undamped_amplitude_constant_over_100_periods():
    a1 = -0.01
    w = math.sqrt(QSB * -a1 / IXX)
    periods = 100
    t = np.arange(0.0, periods * 2 * math.pi / w, 0.005)
    res = simulate_ftr(PolynomialModel(K2V, a1=a1), t, 0.2, 0.0, rig())
    amp = np.sqrt(res.phi_rad**2 + (res.p_rad_s / w) ** 2)
    assert t[-1] >= (periods - 0.01) * 2 * math.pi / w
    assert np.max(np.abs(amp / 0.2 - 1.0)) < 1e-3
    # the phase is right too: phi(t) = 0.2 cos(w t) at the end
    assert abs(res.phi_rad[-1] - 0.2 * math.cos(w * t[-1])) < 1e-3 * 0.2


def _damped(t, a, b, sigma, wd):  # noqa: ANN001, ANN202
    return np.exp(-sigma * t) * (a * np.cos(wd * t) + b * np.sin(wd * t))


def test_linear_damped_frequency_and_decay():
    a1, a2 = -0.01, -0.05
    w0 = math.sqrt(QSB * -a1 / IXX)
    sigma = QSB * -a2 * K2V / (2 * IXX)
    wd = math.sqrt(w0**2 - sigma**2)
    t = np.arange(0.0, 4.0, 0.005)
    res = simulate_ftr(PolynomialModel(K2V, a1=a1, a2=a2), t, 0.1, 0.0, rig())
    phi = res.phi_rad
    # initial guesses from the data: zero crossings and successive peaks
    zc = t[np.flatnonzero(np.sign(phi[:-1]) != np.sign(phi[1:]))]
    wd0 = math.pi / np.mean(np.diff(zc))
    d = np.diff(phi)
    peaks = np.flatnonzero((d[:-1] > 0) & (d[1:] <= 0)) + 1
    sigma0 = math.log(phi[peaks[0]] / phi[peaks[1]]) / (t[peaks[1]] - t[peaks[0]])
    popt, _ = curve_fit(_damped, t, phi, p0=[phi[0], 0.0, sigma0, wd0])
    assert popt[3] == pytest.approx(wd, rel=0.01)
    assert popt[2] == pytest.approx(sigma, rel=0.01)


def test_wing_rock_polynomial_limit_cycle_matches_krylov_bogoliubov():
    a1, a2, a3, a4, a5 = -0.01, 0.02, 0.05, -20.0, 0.5
    predicted = 2.0 * math.sqrt(-a2 / a4)
    w = math.sqrt(QSB * -a1 / IXX)
    t = np.arange(0.0, 40.0, 0.005)
    model = PolynomialModel(K2V, a1=a1, a2=a2, a3=a3, a4=a4, a5=a5)
    for phi0 in (0.005, 0.15):  # grows from below, decays from above
        res = simulate_ftr(model, t, phi0, 0.0, rig())
        tail = res.phi_rad[t > t[-1] - 20 * 2 * math.pi / w]
        amplitude = 0.5 * (tail.max() - tail.min())
        assert amplitude == pytest.approx(predicted, rel=0.10)


def test_coulomb_friction_stops_at_analytic_time():
    a1 = -0.01
    mu, r, weight = 0.02, 0.04, 500.0
    k = QSB * -a1
    w = math.sqrt(k / IXX)
    tc = mu * r * weight
    d = tc / k
    phi0 = math.radians(10.0)
    # analytic: each half period removes 2d of amplitude; it stops at the first
    # turning point inside the dead band |phi| <= d
    n, a = 0, phi0
    while a > d:
        a -= 2 * d
        n += 1
    t_stop = n * math.pi / w
    final = (-1) ** n * a
    t = np.arange(0.0, t_stop + 3.0, 0.005)
    res = simulate_ftr(
        PolynomialModel(K2V, a1=a1),
        t,
        phi0,
        0.0,
        rig(weight_n=weight, bearing_mu=mu, bearing_radius_m=r),
    )
    first_stuck = t[np.argmax(res.stuck & (t > 0))]
    assert first_stuck == pytest.approx(t_stop, rel=0.02)
    assert res.stuck[t >= first_stuck].all()  # it stays stopped
    assert res.phi_rad[-1] == pytest.approx(final, abs=1e-3 * phi0)


def test_static_friction_holds_inside_dead_band_and_breaks_out():
    a1 = -0.01
    k = QSB * -a1
    tc = 0.02 * 0.04 * 500.0
    inside = 0.9 * tc / k
    t = np.arange(0.0, 2.0, 0.005)
    prm = rig(weight_n=500.0, bearing_mu=0.02, bearing_radius_m=0.04)
    held = simulate_ftr(PolynomialModel(K2V, a1=a1), t, inside, 0.0, prm)
    assert held.stuck.all() and np.all(held.phi_rad == inside)
    moved = simulate_ftr(PolynomialModel(K2V, a1=a1), t, 1.5 * tc / k, 0.0, prm)
    assert not moved.stuck[1]


def test_plain_callable_matches_model_object():
    theta = math.radians(6.0)
    model = DerivativeModel(K2V, theta, cl_beta=(-0.12,), cl_p=-0.3, cl_betadot=2.0)

    def aero_fn(phi, p, alpha, beta, alphadot, betadot, t, x):  # noqa: ANN001, ANN202
        return model(phi, p, alpha, beta, alphadot, betadot, t, x)[0]

    t = np.arange(0.0, 3.0, 0.005)
    prm = rig(theta_rad=theta, weight_n=400.0, bearing_mu=0.004, bearing_radius_m=0.04)
    a = simulate_ftr(model, t, 0.2, 0.0, prm)
    b = simulate_ftr(aero_fn, t, 0.2, 0.0, prm)
    np.testing.assert_array_equal(a.phi_rad, b.phi_rad)


def test_rig_equation_holds_on_the_motion():
    """Ixx phi'' = qbar S b (Cl_aero + forcing) - T_f on a moving, turbulence-driven run."""
    from rollpipe.physics.rig import rig_loads
    from rollpipe.physics.rig_integrator import half_step_grid
    from rollpipe.sim.ftr import aero_cl

    theta = math.radians(5.0)
    model = DerivativeModel(K2V, theta, cl_beta=(-0.1,), cl_p=-0.3, cl_betadot=4.0)
    prm = rig(
        theta_rad=theta,
        weight_n=420.0,
        counterweight_n=80.0,
        bearing_mu=0.004,
        bearing_radius_m=0.04,
        viscous_nms=0.05,
        cn0=0.02,
        cn_alpha=4.0,
    )
    t = np.arange(0.0, 5.0, 0.005)
    grid = half_step_grid(t, 2)
    forcing = 2e-4 * np.sin(2 * np.pi * 1.3 * grid)
    res = simulate_ftr(model, t, 0.2, 0.0, prm, forcing=(grid, forcing), substeps=2)
    h = res.step_s
    cl = aero_cl(model, prm, res.t_fine, res.phi_fine, res.p_fine, res.x_fine) + forcing[::2]
    loads = rig_loads(res.phi_fine, res.p_fine, res.stuck_fine, prm)
    acc = np.gradient(res.p_fine, h)
    rhs = (prm.moment_scale_nm * cl - loads["friction_nm"]) / IXX
    moving = ~res.stuck_fine
    # exclude the samples next to a rate reversal (friction sign jumps there)
    s = np.sign(res.p_fine)
    smooth = moving & np.r_[True, s[1:] == s[:-1]] & np.r_[s[:-1] == s[1:], True]
    smooth[:2] = smooth[-2:] = False
    scale = np.abs(rhs).max()
    assert np.max(np.abs(acc[smooth] - rhs[smooth])) < 1e-3 * scale


def test_lag_state_follows_first_order_lag():
    """At rest the lag state relaxes to its steady value with time constant T b/2V."""
    theta = math.radians(6.0)
    att = DerivativeModel(K2V, theta, cl_beta=(-0.04,))
    model = LagModel(att, c_sep=-0.15, t_lag=12.0)
    tau = 12.0 * K2V
    prm = rig(theta_rad=theta, weight_n=500.0, bearing_mu=1.0, bearing_radius_m=0.1)  # held
    t = np.arange(0.0, 0.5, 0.005)
    phi0 = math.radians(5.0)
    res = simulate_ftr(model, t, phi0, 0.0, prm, x0=(0.0,))
    assert res.stuck.all()
    beta0 = math.asin(math.sin(phi0) * math.sin(theta))
    expected = -0.15 * beta0 * (1.0 - np.exp(-t / tau))
    np.testing.assert_allclose(res.x[:, 0], expected, atol=1e-6 * abs(0.15 * beta0))


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_stick_slip_with_strong_forcing_and_roll_stop_stays_physical(seed):
    """Rough forcing, sticky bearing and a roll stop: no crash, bounded, rests honour friction."""
    from rollpipe.physics.rig_integrator import half_step_grid

    theta = math.radians(8.0)
    model = DerivativeModel(K2V, theta, cl_beta=(0.01,), cl_beta3=-4.0, cl_p=-0.2, cl_betadot=2.5)
    prm = rig(
        theta_rad=theta,
        weight_n=500.0,
        bearing_mu=0.05,
        bearing_radius_m=0.04,
        viscous_nms=0.1,
        static_friction_factor=1.5,
        cn0=0.02,
        cn_alpha=4.0,
        roll_stop_rad=math.radians(30.0),
    )
    t = np.arange(0.0, 10.0, 0.005)
    grid = half_step_grid(t, 2)
    rng = np.random.default_rng(seed)
    forcing = 2e-3 * rng.standard_normal(grid.size)  # white, rough on purpose
    res = simulate_ftr(model, t, 0.1, 0.0, prm, forcing=(grid, forcing), substeps=2)
    assert np.all(np.isfinite(res.phi_fine)) and np.all(np.isfinite(res.p_fine))
    assert np.abs(res.phi_fine).max() <= math.radians(30.0) + 1e-12
    assert np.all(res.p_fine[res.stuck_fine] == 0.0)
    # at rest the angle does not creep
    rest = np.flatnonzero(res.stuck_fine[1:] & res.stuck_fine[:-1])
    np.testing.assert_array_equal(res.phi_fine[rest], res.phi_fine[rest + 1])


def test_derivative_model_on_the_rig_path_matches_linear_theory():
    """Small motion: K = -Clbeta sin(theta), damping (Clp + Clbetadot sin(theta)) b/2V."""
    theta = math.radians(6.0)
    clb, clp, clbd = -0.12, -0.35, 1.0
    model = DerivativeModel(K2V, theta, cl_beta=(clb,), cl_p=clp, cl_betadot=clbd)
    k = QSB * -clb * math.sin(theta)
    c = -QSB * K2V * (clp + clbd * math.sin(theta))
    sigma = c / (2 * IXX)
    wd = math.sqrt(k / IXX - sigma**2)
    t = np.arange(0.0, 3.0, 0.005)
    phi0 = math.radians(0.2)
    res = simulate_ftr(model, t, phi0, 0.0, rig(theta_rad=theta))
    p0 = [phi0, sigma * phi0 / wd, 0.9 * sigma, 1.05 * wd]
    popt, _ = curve_fit(_damped, t, res.phi_rad, p0=p0)
    assert popt[3] == pytest.approx(wd, rel=0.01)
    assert popt[2] == pytest.approx(sigma, rel=0.01)
