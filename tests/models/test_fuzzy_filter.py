"""The nonlinear filter-error method (rollpipe.models.fuzzy_filter, issue 12).

Known truth: the kernel's tabulated aerodynamics against the linear filter on a linear
table (the same model two ways: the likelihoods must agree as the split step shrinks),
the affine correction's exactness, and the correction recovering K and D on rollpipe's
simulator from a least-squares table that has the damping's sign wrong.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import savgol_filter

from rollpipe.models import fuzzy_filter
from rollpipe.models._coulomb_kernel import NO_AERO, _kernel
from rollpipe.models.coulomb_filter import discretise, state_space
from rollpipe.models.fuzzy import FuzzyModel
from rollpipe.models.fuzzy_correction import plus_affine
from rollpipe.models.fuzzy_filter import FuzzyFilterML, gradient_tables
from rollpipe.models.linear_ml import RigConstants
from rollpipe.models.replay import TabulatedAero
from rollpipe.stages._fuzzy_ml import ml_correction
from rollpipe.stages.handoffs import BearingTorque
from tools import validate_ml

RIG = RigConstants(alpha=20939.47, beta=0.0025954)
K, D = 0.01254, -0.25


def _record(n=3000, dt=0.005, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    phi = 0.01 * np.sin(2 * math.pi * 2.3 * t) + 1e-3 * rng.standard_normal(n)
    cl = -K * phi + 1e-4 * rng.standard_normal(n)
    return t, np.ascontiguousarray(phi), np.ascontiguousarray(cl)


def _nll(phi, cl, dt, nsub, aero: bool, fc=0.5):
    """The filter's nll of the linear rig with the roll mode in the linear part (aero
    False) or in a bilinear table of -K phi + D beta p (aero True)."""
    z = np.array([math.log(math.sqrt(K * RIG.alpha)), 0.0, math.log(50.0), math.log(3e-4)])
    z = np.concatenate([z, [math.log(1e-7), math.log(1e-8)]])
    wn = math.exp(z[0])
    z[1] = math.log(-D * RIG.alpha * RIG.beta / (2 * wn))
    A, Qc, H, r, *_ = state_space(z, 1, False, RIG, 0.0)
    h = dt / nsub
    extra = NO_AERO
    if aero:
        A[1, 0] = A[1, 1] = 0.0
        H[1, 0] = H[1, 1] = 0.0
        pg = np.linspace(-0.1, 0.1, 41)
        qg = np.linspace(-3.0, 3.0, 61)
        P, Q = np.meshgrid(pg, qg, indexing="ij")
        tab = TabulatedAero(pg, qg, -K * P + D * RIG.beta * Q)
        tp, tq = gradient_tables(tab)
        grid = np.array([pg[0], pg[1] - pg[0], qg[0], qg[1] - qg[0]])
        extra = (np.ascontiguousarray(tab.table), tp, tq, grid, RIG.alpha, 0.0)
    Phi, Qd = discretise(A, Qc, h)
    x0 = np.zeros(3)
    P0 = np.diag([1e-6, 1e-4, 1e-8])
    v, sv = np.zeros((phi.size, 2)), np.ones((phi.size, 3))
    return _kernel()(phi, cl, Phi, Qd, H, r[0], r[1], x0, P0, nsub, h, 1, fc, 10, v, sv, *extra)


def test_a_linear_table_gives_the_linear_filters_likelihood_as_the_step_shrinks():
    """Split step: the table's kick, then the exact linear part; its error is O(h). The
    gap to the linear filter (roll mode inside the exact part) must shrink about in
    proportion to h and be small at 0.5 ms."""
    t, phi, cl = _record()
    dt = float(t[1] - t[0])
    exact = _nll(phi, cl, dt, 10, aero=False)
    gaps = [abs(_nll(phi, cl, dt, nsub, aero=True) - exact) for nsub in (2, 10)]
    assert gaps[1] < gaps[0] / 3.0, gaps  # h / 5: the gap at least a third smaller
    assert gaps[1] < 1e-3 * abs(exact), (gaps, exact)


def test_plus_affine_is_exact_and_moves_only_the_named_slopes():
    rng = np.random.default_rng(0)
    X = rng.normal(size=(2000, 3))
    y = np.sin(X[:, 0]) + 0.3 * X[:, 1] ** 2 + 0.1 * X[:, 2]
    m = FuzzyModel(nodes={"a": 4, "b": 3}).fit(X, y, ["a", "b", "c"])
    m2 = plus_affine(m, {"a": -0.5, "c": 2.0}, 0.25)
    Xt = rng.normal(size=(500, 3)) * 2  # outside the fit range too
    expect = m.predict(Xt) + 0.25 - 0.5 * Xt[:, 0] + 2.0 * Xt[:, 2]
    np.testing.assert_allclose(m2.predict(Xt), expect, atol=1e-12)
    np.testing.assert_allclose(
        m2.gradient(Xt) - m.gradient(Xt), [[-0.5, 0.0, 2.0]] * 500, atol=1e-12
    )
    with pytest.raises(ValueError, match="input 'd' is not an active input"):
        plus_affine(m, {"d": 1.0})


@pytest.mark.parametrize("seed", [0, 1])
def test_the_correction_recovers_k_and_d_from_a_least_squares_table(seed):
    """rollpipe's simulator (RK4 rig, the sample bearing and effects), the grid's centre
    cell: least squares has the damping's sign wrong (D/D_true about -0.4); the table of
    its linear model corrected by filter error comes within 2.5 SE of the truth in both."""
    cell = validate_ml.CENTRE
    frame, meta, bearing = validate_ml.simulate(cell, seed)
    t = frame.time_s.to_numpy()
    phi = frame.phi_rad.to_numpy()
    cl = frame.cl_balance.to_numpy()
    dt = float(t[1] - t[0])
    p = savgol_filter(phi, int(round(0.1 / dt)) | 1, 2, deriv=1, delta=dt)
    rig = RigConstants.from_meta(meta)
    k_ls, d_ls = validate_ml.least_squares(frame, meta)
    assert d_ls / cell.damping < 0  # the defect the correction removes
    c0 = float(np.mean(cl + k_ls * phi - d_ls * rig.beta * p))
    pg = np.linspace(phi.min() * 1.5, phi.max() * 1.5, 121)
    qg = np.linspace(-abs(p).max() * 1.5, abs(p).max() * 1.5, 61)
    P, Q = np.meshgrid(pg, qg, indexing="ij")
    aero = TabulatedAero(pg, qg, c0 - k_ls * P + d_ls * rig.beta * Q)
    ixx = float(meta["ixx_kgm2"])
    fc = bearing.coulomb_torque_nm(float(np.median(frame.radial_load_n))) / ixx
    ml = FuzzyFilterML().fit(t, phi, cl, p, aero, rig, fc, bearing.viscous_nms / ixx)
    assert ml.converged_
    assert abs(ml.stiffness_ - cell.stiffness) < 2.5 * ml.dK_se_
    assert abs(ml.damping_ - cell.damping) < 2.5 * ml.dD_se_
    assert ml.whiteness_p_ > 1e-3


def test_spikes_are_found_by_their_innovations_and_replaced_by_the_prediction():
    """A toy filter whose innovations are the record minus a known prediction: three
    spikes (one followed by a ringing sample, a consequence, not a spike) are found and
    the samples set to the prediction; a clean record is left alone."""
    rng = np.random.default_rng(3)
    n, nskip = 4000, 40
    pred = np.sin(np.arange(n) / 30.0)
    clean = pred + rng.standard_normal(n)
    y = clean.copy()
    at = [500, 1700, 3100]
    y[at] += [-12.0, 9.0, 15.0]
    y[at[0] + 1] += 7.0  # the filter's ringing after a spike, in this toy in the data

    def objective(order, yy):
        def run(z):
            v = np.zeros((n, 2))
            v[:, 1] = yy - pred
            sv = np.ones((n, 3))
            return 0.0, v[nskip:], sv[nskip:]

        return run

    out, count = fuzzy_filter._despike_by_innovations(objective, np.zeros(3), y, nskip)
    # the ringing sample is found on the second pass, once the spike before it is gone
    assert count == 4
    np.testing.assert_allclose(out[at], pred[at])
    untouched = np.setdiff1d(np.arange(n), at + [at[0] + 1])
    np.testing.assert_array_equal(out[untouched], y[untouched])
    same, none = fuzzy_filter._despike_by_innovations(objective, np.zeros(3), clean, nskip)
    assert none == 0 and np.array_equal(same, clean)


def test_a_noise_variance_run_to_zero_is_restarted_and_the_better_fit_kept(monkeypatch):
    """untrapped_fit's restart rule on a scripted search: the first search ends with the balance's
    log variance 40 below its start (a trap); the restart begins from that solution with
    the balance noise put back at the start, and its better likelihood wins. A search that
    ends near its start is not restarted."""
    ref = np.array([0.0, 0.0, 0.0, 4.0, -8.0, -15.0, -17.0])
    trapped = ref.copy()
    trapped[1], trapped[6] = -4.9, -57.0
    good = ref.copy()
    good[1], good[6] = -6.1, -18.5
    calls = []

    def scripted(objective, z0, **kw):
        calls.append(z0.copy())
        if len(calls) == 1:
            return trapped, -100.0, np.eye(7), True
        return good, -104.7, np.eye(7), True

    monkeypatch.setattr(fuzzy_filter, "scoring", scripted)
    z, nll, _, _ = fuzzy_filter.untrapped_fit(None, ref, ref)
    assert len(calls) == 2
    assert calls[1][6] == ref[6] and calls[1][1] == trapped[1]
    assert nll == -104.7 and z[6] == -18.5
    calls.clear()

    def near(objective, z0, **kw):
        calls.append(z0.copy())
        return good, -1.0, np.eye(7), True

    monkeypatch.setattr(fuzzy_filter, "scoring", near)
    fuzzy_filter.untrapped_fit(None, ref, ref)
    assert len(calls) == 1


@pytest.mark.slow
def test_the_sixty_second_stable_run_of_the_benchmark_is_fitted_white_and_right():
    """bench/bench_fuzzy_ml.py's record (the stable sample run at 60 s, released from
    10 deg): before the restart rule and the innovation despiking the correction stopped
    at a worse optimum (balance noise to zero, D -0.17 against -0.2455, whiteness p 3e-10).
    Now it is white and within 2 SE of the truth in both K and D."""
    from bench.bench_fuzzy_ml import least_squares, record  # the benchmark's own record

    frame, meta, up, truth = record()
    bearing = up.get(BearingTorque)
    _, s = ml_correction(least_squares(frame, meta, up), frame, meta, bearing, 0.5, 1e-3)
    tt = truth["totals"]
    assert s["fuzzy_ml_status"] == "ok"
    assert s["fuzzy_ml_spikes"] >= 1
    assert abs(s["fuzzy_ml_damping"] - tt["damping_total_median"]) < 2 * s["fuzzy_ml_dD_se"]
    assert abs(s["fuzzy_ml_stiffness"] - tt["stiffness_k_median"]) < 2 * s["fuzzy_ml_dK_se"]
