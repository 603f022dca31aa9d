"""The local correction's basis (rollpipe.models.local_correction) and its nesting of the
uniform correction in the filter-error fit (rollpipe.models.fuzzy_filter)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import savgol_filter

from rollpipe.models import local_correction as lc
from rollpipe.models.fuzzy_filter import FuzzyFilterML
from rollpipe.models.linear_ml import RigConstants
from rollpipe.models.replay import TabulatedAero
from tools import validate_ml

KNOTS = np.radians([-4.0, 2.0, 9.0, 15.0])
RNG = np.random.default_rng(3)
THETA = RNG.normal(size=12) * np.repeat([1e-3, 5e-3, 0.05], 4)
BETA = 0.0026


def test_at_a_knot_the_parameters_are_the_correction():
    """m = c_j, the stiffness correction -m' = dK_j and dD = dD_j at knot j: the targets
    placed at knots are parameters, their SEs the Fisher information's."""
    c, dk, dd = lc.unpack(THETA, 4)
    B, Bd, L, _ = lc.basis(KNOTS, KNOTS)
    cs = np.concatenate([c, -dk])
    np.testing.assert_allclose(B @ cs, c, atol=1e-15)
    np.testing.assert_allclose(-(Bd @ cs), dk, atol=1e-15)
    np.testing.assert_allclose(L @ dd, dd, atol=1e-15)
    for j, x in enumerate(KNOTS):
        gk, gd = lc.at(KNOTS, x)
        assert gk @ THETA == pytest.approx(dk[j], abs=1e-15)
        assert gd @ THETA == pytest.approx(dd[j], abs=1e-15)


def test_the_moment_is_smooth_and_its_derivative_is_the_basis_derivative():
    """m and m' continuous across the knots (cubic Hermite), and B' the derivative of B
    everywhere, beyond the end knots too (central differences)."""
    phi = np.linspace(-0.15, 0.35, 2001)
    c, dk, dd = lc.unpack(THETA, 4)
    cs = np.concatenate([c, -dk])
    B, Bd, L, Ld = lc.basis(KNOTS, phi)
    m, dm, d = B @ cs, Bd @ cs, L @ dd
    h = phi[1] - phi[0]
    # away from the knots, where m'' and dD' jump and a central difference straddles them
    away = np.min(np.abs(phi[:, None] - KNOTS[None, :]), axis=1) > 2 * h
    away[[0, -1]] = False
    np.testing.assert_allclose(np.gradient(m, h)[away], dm[away], rtol=0, atol=2e-6)  # h^2 m'''/6
    np.testing.assert_allclose(np.gradient(d, h)[away], (Ld @ dd)[away], rtol=1e-6, atol=1e-9)
    # m and m' continuous at the knots: just left and just right agree
    eps = 1e-9
    Bl, Bdl, _, _ = lc.basis(KNOTS, KNOTS - eps)
    Br, Bdr, _, _ = lc.basis(KNOTS, KNOTS + eps)
    np.testing.assert_allclose(Bl @ cs, Br @ cs, atol=1e-10)
    np.testing.assert_allclose(Bdl @ cs, Bdr @ cs, atol=1e-7)


def test_one_knot_is_the_uniform_correction():
    """c0 - dK (phi - x) + dD beta p on the whole grid: the local model nests the uniform."""
    x = np.array([0.05])
    theta = np.array([2e-4, 3e-3, -0.07])
    pg, qg = np.linspace(-0.2, 0.3, 51), np.linspace(-1.0, 1.0, 21)
    v, dphi, dp = lc.tables(x, theta, pg, qg, BETA)
    P, Q = np.meshgrid(pg, qg, indexing="ij")
    np.testing.assert_allclose(v, 2e-4 - 3e-3 * (P - 0.05) - 0.07 * BETA * Q, atol=1e-15)
    np.testing.assert_allclose(dphi, -3e-3, atol=1e-15)
    np.testing.assert_allclose(dp, -0.07 * BETA, atol=1e-15)


def test_knots_at_the_equilibria_and_the_data_ends():
    """A double well (wells at +-0.2, barrier at 0) with data over -0.25..0.25: knots at
    the three zeros and the ends; an end within 1.5 deg of an equilibrium is dropped."""
    g = np.linspace(-0.5, 0.5, 1001)
    moment = g * (g - 0.2) * (g + 0.2)
    knots = lc.equilibrium_knots(g, moment, np.linspace(-0.25, 0.25, 5001))
    np.testing.assert_allclose(knots, [-0.2475, -0.2, 0.0, 0.2, 0.2475], atol=1e-3)
    knots = lc.equilibrium_knots(g, moment, np.linspace(-0.21, 0.21, 5001))
    np.testing.assert_allclose(knots, [-0.2, 0.0, 0.2], atol=1e-3)
    # no equilibrium in the data: the two ends
    assert lc.equilibrium_knots(g, g + 1.0, np.linspace(0.0, 0.1, 101)).size == 2


def test_the_filter_with_one_knot_is_the_uniform_fit():
    """The same record and table: the local correction with one knot (at the record's
    median angle) reaches the uniform correction's likelihood and K, D (order 1)."""
    frame, meta, bearing = validate_ml.simulate(validate_ml.CENTRE, 0)
    t = frame.time_s.to_numpy()[:4000]
    phi = frame.phi_rad.to_numpy()[:4000]
    cl = frame.cl_balance.to_numpy()[:4000]
    dt = float(t[1] - t[0])
    p = savgol_filter(phi, int(round(0.1 / dt)) | 1, 2, deriv=1, delta=dt)
    rig = RigConstants.from_meta(meta)
    pg = np.linspace(phi.min() * 1.5, phi.max() * 1.5, 121)
    qg = np.linspace(-abs(p).max() * 1.5, abs(p).max() * 1.5, 61)
    P, Q = np.meshgrid(pg, qg, indexing="ij")
    aero = TabulatedAero(pg, qg, -0.009 * P + 0.25 * rig.beta * Q)  # least squares' look
    ixx = float(meta["ixx_kgm2"])
    fc = bearing.coulomb_torque_nm(float(np.median(frame.radial_load_n))) / ixx
    args = (t, phi, cl, p, aero, rig, fc, bearing.viscous_nms / ixx)
    # at a 0.5 ms split step: the uniform correction sits in the exact linear part, the
    # local one in the table's kick, whose error is O(h) (at the default 2.5 ms the two
    # differ by 1.6 nll and 0.27 SE in D on this record; at 0.5 ms by 0.07 and 0.04)
    uni = FuzzyFilterML(step_s=5e-4).fit(*args, orders=(1,))
    loc = FuzzyFilterML(step_s=5e-4).fit(*args, orders=(1,), knots=np.array([np.median(phi)]))
    assert loc.nll_ == pytest.approx(uni.nll_, abs=0.2)
    assert loc.stiffness_ == pytest.approx(uni.stiffness_, rel=0.01)
    assert loc.damping_ == pytest.approx(uni.damping_, abs=0.1 * uni.dD_se_)
    assert loc.dD_se_ == pytest.approx(uni.dD_se_, rel=0.05)
    assert math.isfinite(loc.correction_at(0.01)[1])


def test_plus_local_adds_the_correction_to_the_output_and_its_gradient():
    """The corrected fuzzy model is the model plus correction(phi_rad, p_hat) everywhere,
    outside the knots too, with the correction's gradient in those two columns only; a
    model without the carriers is refused by name; the artifact's scalars rebuild it."""
    from rollpipe.models.fuzzy import FuzzyModel
    from rollpipe.models.fuzzy_correction import plus_local
    from rollpipe.stages.handoffs import _correction

    rng = np.random.default_rng(0)
    X = rng.normal(size=(2000, 3)) * [0.2, 0.01, 1.0]
    y = np.sin(5 * X[:, 0]) + 3.0 * X[:, 1] + 0.1 * X[:, 2]
    names = ["phi_rad", "p_hat", "beta_rad"]
    m = FuzzyModel(nodes={"phi_rad": 4}).fit(X, y, names)
    corr = lc.LocalCorrection(KNOTS, THETA)
    m2 = plus_local(m, corr)
    Xt = rng.normal(size=(500, 3)) * [0.4, 0.02, 2.0]
    expect = m.predict(Xt) + corr.value(Xt[:, 0], Xt[:, 1])
    np.testing.assert_allclose(m2.predict(Xt), expect, atol=1e-12)
    g_phi, g_p = corr.gradient(Xt[:, 0], Xt[:, 1])
    diff = m2.gradient(Xt) - m.gradient(Xt)
    np.testing.assert_allclose(diff[:, 0], g_phi, atol=1e-12)
    np.testing.assert_allclose(diff[:, 1], g_p, atol=1e-12)
    np.testing.assert_allclose(diff[:, 2], 0.0, atol=1e-12)
    # the gradient is the output's derivative (central differences in phi and p_hat)
    h = 1e-6
    for col in (0, 1):
        e = np.zeros(3)
        e[col] = h
        num = (corr.value(*(Xt + e)[:, :2].T) - corr.value(*(Xt - e)[:, :2].T)) / (2 * h)
        np.testing.assert_allclose(num, (g_phi, g_p)[col], rtol=1e-5, atol=1e-8)
    other = FuzzyModel(nodes={"a": 3}).fit(X, y, ["a", "p_hat", "c"])
    with pytest.raises(ValueError, match="input 'phi_rad' is not an input"):
        plus_local(other, corr)
    knots, theta = corr.as_lists()
    back = _correction(
        {
            "fuzzy_estimator": "ml",
            "fuzzy_ml_correction": "local",
            "fuzzy_ml_knots_rad": knots,
            "fuzzy_ml_theta": theta,
        }
    )
    np.testing.assert_allclose(plus_local(m, back).predict(Xt), m2.predict(Xt), atol=0)
    with pytest.raises(ValueError, match="3 parameters per knot"):
        lc.LocalCorrection(KNOTS, THETA[:-1])


def _fitted(theta, cov, knots):
    """A FuzzyFilterML holding only what its Wald test reads."""
    fit = FuzzyFilterML.__new__(FuzzyFilterML)
    fit.theta_, fit.theta_cov_ = np.asarray(theta, float), np.asarray(cov, float)
    fit.knots_ = None if knots is None else np.asarray(knots, float)
    return fit


def test_the_no_correction_test_ignores_a_constant_moment():
    """auto's null is "least squares right but for its trim": a correction that only
    shifts the moment by one constant (uniform: c0; local: every c_j equal) gives W = 0,
    with 2 and 3 m - 1 degrees of freedom."""
    rng = np.random.default_rng(3)
    a = rng.normal(size=(9, 9))
    cov = a @ a.T + 9 * np.eye(9)
    w, dof, p = _fitted([0.0, 0.0, 0.7], cov[:3, :3], None).no_correction_test()
    assert (w, dof, p) == (0.0, 2, 1.0)
    theta = np.r_[np.full(3, 0.4), np.zeros(6)]
    w, dof, p = _fitted(theta, cov, [-0.1, 0.0, 0.2]).no_correction_test()
    assert dof == 8 and abs(w) < 1e-12 and p == pytest.approx(1.0)


def test_the_no_correction_test_is_the_chi_square_of_the_contrasts():
    """W = (R t)' (R C R')^-1 (R t) with R the contrasts c_j - c_1, dK_j, dD_j (local) or
    dK, dD (uniform), written out here; p its chi-square tail."""
    from scipy import stats

    rng = np.random.default_rng(5)
    a = rng.normal(size=(9, 9))
    cov = a @ a.T + np.eye(9)
    theta = rng.normal(size=9)
    R = np.zeros((8, 9))
    R[0, [0, 1]], R[1, [0, 2]] = (-1, 1), (-1, 1)
    R[2:, 3:] = np.eye(6)
    d = R @ theta
    expect = float(d @ np.linalg.solve(R @ cov @ R.T, d))
    w, dof, p = _fitted(theta, cov, [-0.1, 0.0, 0.2]).no_correction_test()
    assert dof == 8 and w == pytest.approx(expect, rel=1e-10)
    assert p == pytest.approx(stats.chi2.sf(expect, 8), rel=1e-10)
    w, dof, _ = _fitted(theta[:3], cov[:3, :3], None).no_correction_test()
    assert dof == 2
    assert w == pytest.approx(theta[:2] @ np.linalg.solve(cov[:2, :2], theta[:2]), rel=1e-10)


def test_the_no_correction_test_drops_a_direction_without_information():
    """A contrast with zero variance (a knot the record never informs, its parameter held)
    leaves the degrees of freedom rather than dividing by zero."""
    cov = np.diag([1.0, 0.0, 1.0])
    w, dof, p = _fitted([2.0, 5.0, 0.0], cov, None).no_correction_test()
    assert dof == 1 and w == pytest.approx(4.0) and math.isfinite(p)


def test_filled_knots_keep_every_knot_and_leave_no_wider_gap():
    """Gaps wider than max_gap get evenly spaced knots; the original knots stay; a gap
    already narrow enough is left alone."""
    knots = np.radians([0.75, 11.74, 25.13, 28.59])
    out = lc.fill_knots(knots, math.radians(8.0))
    assert np.all(np.isin(knots, out))
    assert np.max(np.diff(out)) <= math.radians(8.0) + 1e-12
    np.testing.assert_allclose(np.degrees(out), [0.75, 6.245, 11.74, 18.435, 25.13, 28.59])
    np.testing.assert_array_equal(lc.fill_knots(knots, math.radians(30.0)), knots)
    with pytest.raises(ValueError, match="positive max_gap"):
        lc.fill_knots(knots, 0.0)


def _table(g, pg, fn, beta=BETA):
    """A TabulatedAero of ``fn(phi, p_hat)`` on the grid ``g`` x ``pg`` (p in rad/s)."""
    G, P = np.meshgrid(g, pg, indexing="ij")
    return TabulatedAero(g, pg, fn(G.ravel(), beta * P.ravel()).reshape(G.shape))


def test_the_projection_returns_a_model_of_its_own_form():
    """A table that is of the correction's form (a Hermite moment, a damping linear in phi
    between knots, linear in the rate) projects onto its own parameters."""
    from rollpipe.stages._fuzzy_ml import project_table

    # the grid spans the data with a margin (as TabulatedAero.from_model's): no clamping
    g, pg = np.linspace(-0.2, 0.35, 241), np.linspace(-2.0, 2.0, 121)
    corr = lc.LocalCorrection(KNOTS, THETA)
    aero = _table(g, pg, corr.value)
    rng = np.random.default_rng(1)
    phi, p = rng.uniform(KNOTS[0], KNOTS[-1], 3000), rng.normal(0, 0.3, 3000)
    # on the model's own values the projection is exact
    exact = lc.projection(KNOTS, phi, BETA * p, corr.value(phi, BETA * p))
    np.testing.assert_allclose(exact, THETA, rtol=1e-9, atol=1e-12)
    # through the table, bilinear between its grid points (spacing h): the moment's values
    # to m'' h^2, its slopes to m'' h, the damping (linear in phi and in p between knots)
    # to its kinks at the knots
    base, table = project_table(aero, KNOTS, phi, p, BETA)
    h = g[1] - g[0]
    m2 = np.max(np.abs(np.gradient(np.gradient(corr.value(g, 0 * g), h), h)))
    nk = KNOTS.size
    np.testing.assert_allclose(base[:nk], THETA[:nk], rtol=0, atol=m2 * h * h)
    np.testing.assert_allclose(base[nk : 2 * nk], THETA[nk : 2 * nk], rtol=0, atol=m2 * h)
    np.testing.assert_allclose(base[2 * nk :], THETA[2 * nk :], rtol=1e-2)
    np.testing.assert_allclose(table.table, aero.table, atol=m2 * h * h)


def test_the_projection_removes_a_feature_narrower_than_the_knots():
    """Session 13's seed 150: a step of 0.0017 in cl over 0.6 deg at a barrier the data
    crosses a few times gives least squares' table K -0.14 there. Projected onto 5.5 deg
    Hermite segments the step can steepen the slope by about 1.5 h / L (a smooth step over
    one segment); the bound asserted is twice that. The well, with most of the data, keeps
    its stiffness to 1 %."""
    from rollpipe.stages._fuzzy_ml import project_table

    bar, h, w = math.radians(11.5), 0.0017, math.radians(0.3)

    def smooth(phi, p_hat):
        return -0.01 * phi + 0.3 * phi**3 - 0.05 * p_hat

    def stepped(phi, p_hat):
        return smooth(phi, p_hat) + h / (1 + np.exp(-(phi - bar) / (w / 4)))

    g, pg = np.radians(np.linspace(-12.0, 40.0, 241)), np.linspace(-1.0, 1.0, 41)
    knots = lc.fill_knots(np.radians([0.75, 11.74, 25.13, 28.59]), math.radians(8.0))
    rng = np.random.default_rng(2)
    phi = np.concatenate(
        [rng.normal(math.radians(25.0), 0.02, 10000), rng.uniform(knots[0], knots[-1], 200)]
    )
    p = rng.normal(0.0, 0.3, phi.size)
    base, _ = project_table(_table(g, pg, stepped), knots, phi, p, BETA)
    corr = lc.LocalCorrection(knots, np.zeros_like(base), base)
    k_new = -corr.gradient(np.array([bar, math.radians(25.0)]), np.zeros(2))[0]
    k_smooth = 0.01 - 0.9 * np.array([bar, math.radians(25.0)]) ** 2
    k_raw = k_smooth[0] - h / w  # the step's own slope, at its middle (w/4 logistic)
    assert abs(k_raw - k_smooth[0]) > 0.1  # the spike is there
    seg = knots[2] - knots[1]
    assert abs(k_new[0] - k_smooth[0]) < 2 * 1.5 * h / seg
    assert k_new[1] == pytest.approx(k_smooth[1], rel=0.01)


def test_the_projection_undoes_a_shape_in_the_rate():
    """Session 13's seed 176: least squares' damping in a well ran from +0.041 to +0.074
    to -0.015 across the rates (nodes in p_hat). Projected, the damping is the one slope
    in the rate that fits the table over the record's rates: the least-squares slope of
    the table against p_hat there (computed here by polyfit over the record's points), not
    the table's slope at p = 0."""
    from rollpipe.stages._fuzzy_ml import project_table

    knots = np.radians([20.0, 25.0, 30.0])
    kink = 0.0007

    def kinked(phi, p_hat):
        return 0.05 * (phi - knots[1]) + np.where(
            p_hat < kink, 0.07 * p_hat, 0.07 * kink - 0.015 * (p_hat - kink)
        )

    g, pg = np.radians(np.linspace(15.0, 35.0, 161)), np.linspace(-2.0, 2.0, 161)
    rng = np.random.default_rng(3)
    phi = rng.uniform(knots[0], knots[-1], 20000)
    # rates spread evenly over the grid's part the projection also weighs (its 1 % of
    # grid points then has the data's distribution and cannot tilt the slope)
    p = rng.uniform(-1.0, 1.0, phi.size)
    base, _ = project_table(_table(g, pg, kinked), knots, phi, p, BETA)
    corr = lc.LocalCorrection(knots, np.zeros_like(base), base)
    d_proj = corr.gradient(np.array([knots[1]]), np.zeros(1))[1][0]
    slope = np.polyfit(BETA * p, kinked(phi, BETA * p) - 0.05 * (phi - knots[1]), 1)[0]
    assert abs(0.07 - slope) > 0.01  # the table's slope at p = 0 is not the answer
    assert d_proj == pytest.approx(slope, rel=0.02)


def test_a_correction_with_a_base_is_the_whole_model_and_rebuilds_from_its_scalars():
    """With the projection's parameters the correction is the model: its value is the form
    with ``base + theta``; plus_local then ignores the fuzzy model's own output and
    gradient (the other inputs' partials zero); the artifact's scalars rebuild it."""
    from rollpipe.models.fuzzy import FuzzyModel
    from rollpipe.models.fuzzy_correction import plus_local
    from rollpipe.stages.handoffs import _correction

    base = THETA[::-1].copy()
    corr = lc.LocalCorrection(KNOTS, THETA, base)
    assert corr.replaces and not lc.LocalCorrection(KNOTS, THETA).replaces
    phi = np.random.default_rng(4).uniform(-0.25, 0.35, 400)
    p_hat = np.full(phi.size, 0.01)
    np.testing.assert_allclose(
        corr.value(phi, p_hat), lc.LocalCorrection(KNOTS, THETA + base).value(phi, p_hat)
    )
    rng = np.random.default_rng(0)
    X = rng.normal(size=(2000, 3)) * [0.2, 0.01, 1.0]
    names = ["phi_rad", "p_hat", "beta_rad"]
    m = FuzzyModel(nodes={"phi_rad": 4}).fit(X, np.sin(5 * X[:, 0]) + X[:, 2], names)
    m2 = plus_local(m, corr)
    np.testing.assert_allclose(m2.predict(X), corr.value(X[:, 0], X[:, 1]), atol=1e-15)
    grad = m2.gradient(X)
    g_phi, g_p = corr.gradient(X[:, 0], X[:, 1])
    np.testing.assert_allclose(grad[:, 0], g_phi, atol=1e-15)
    np.testing.assert_allclose(grad[:, 1], g_p, atol=1e-15)
    np.testing.assert_array_equal(grad[:, 2], 0.0)
    back = _correction(
        {
            "fuzzy_estimator": "ml",
            "fuzzy_ml_correction": "local",
            "fuzzy_ml_knots_rad": list(KNOTS),
            "fuzzy_ml_theta": list(THETA),
            "fuzzy_ml_base_theta": list(base),
        }
    )
    np.testing.assert_allclose(plus_local(m, back).predict(X), m2.predict(X), atol=0)
    with pytest.raises(ValueError, match="3 parameters per knot in base"):
        lc.LocalCorrection(KNOTS, THETA, base[:-1])
