"""The loop's held-out innovations score (rollpipe.models.innovation_gain, issue 13).

Known truth: the kernel's missing samples (predicted through, no term), the skew's
all-pass move against interpolation by Kolmogorov's formula on white noise, a fold's fit that
cannot see its block, and the block sums against the kernel's own likelihood.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rollpipe.models._coulomb_kernel import NO_AERO, _kernel
from rollpipe.models.blocks import block_labels
from rollpipe.models.coulomb_filter import discretise, state_space
from rollpipe.models.innovation_gain import FilterModel, InnovationScore, block_gains, shifted
from rollpipe.models.linear_ml import RigConstants
from rollpipe.models.replay import TabulatedAero

RIG = RigConstants(alpha=20939.47, beta=0.0025954)
K, D = 0.01254, -0.25
DT = 0.005


def _linear_run(n=4000, seed=0):
    """A linear rig driven by an AR(1) moment: ``phi'' = alpha (-K phi + D beta p + w)``,
    Euler at 1 ms, sampled at 200 Hz, with encoder and balance noise."""
    rng = np.random.default_rng(seed)
    sub, h = 5, DT / 5
    a = 8.0
    phi = p = w = 0.0
    out = np.zeros((n, 3))
    for k in range(n):
        for _ in range(sub):
            w += -a * w * h + 3e-4 * math.sqrt(2 * a * h) * rng.standard_normal()
            acc = RIG.alpha * (-K * phi + D * RIG.beta * p + w)
            phi, p = phi + h * p, p + h * acc
        out[k] = phi, p, -K * phi + D * RIG.beta * p + w
    t = np.arange(n) * DT
    enc = out[:, 0] + 2e-5 * rng.standard_normal(n)
    bal = out[:, 2] + 2e-5 * rng.standard_normal(n)
    return t, enc, out[:, 1], bal


def _linear_table(phi, p):
    pg = np.linspace(phi.min() * 1.5, phi.max() * 1.5, 41)
    qg = np.linspace(-abs(p).max() * 1.5, abs(p).max() * 1.5, 41)
    P, Q = np.meshgrid(pg, qg, indexing="ij")
    return TabulatedAero(pg, qg, -K * P + D * RIG.beta * Q)


def _kernel_run(phi, cl):
    z = np.array([math.log(math.sqrt(K * RIG.alpha)), 0.0, math.log(8.0), math.log(3e-4)])
    z = np.concatenate([z, [math.log(4e-10), math.log(4e-10)]])
    z[1] = math.log(-D * RIG.alpha * RIG.beta / (2 * math.exp(z[0])))
    A, Qc, H, r, *_ = state_space(z, 1, False, RIG, 0.0)
    Phi, Qd = discretise(A, Qc, DT / 5)
    v, sv = np.zeros((phi.size, 2)), np.ones((phi.size, 3))
    nll = _kernel()(
        phi, cl, Phi, Qd, H, r[0], r[1], np.zeros(3), np.diag([1e-6, 1e-4, 1e-8]), 5,
        DT / 5, 1, 0.0, 10, v, sv, *NO_AERO,
    )  # fmt: skip
    return nll, v, sv


def test_a_missing_sample_is_predicted_through_without_a_term():
    """NaN samples: the filter before them is untouched, they carry zero innovations and
    unit covariances (no term in the likelihood or the scoring's sums), and the first
    sample after a hole is predicted with more uncertainty than without the hole."""
    _, phi, _, cl = _linear_run(2000)
    full, v0, s0 = _kernel_run(np.ascontiguousarray(phi), np.ascontiguousarray(cl))
    ph, c = phi.copy(), cl.copy()
    ph[800:1000] = np.nan
    c[800:1000] = np.nan
    holed, v1, s1 = _kernel_run(ph, c)
    np.testing.assert_array_equal(v1[:800], v0[:800])
    np.testing.assert_array_equal(s1[:800], s0[:800])
    assert np.all(v1[800:1000] == 0) and np.all(s1[800:1000] == [1.0, 0.0, 1.0])
    assert s1[1000, 0] > 10 * s0[1000, 0]  # the encoder's prediction after 1 s blind
    det = s1[:, 0] * s1[:, 2] - s1[:, 1] ** 2
    quad = s1[:, 2] * v1[:, 0] ** 2 - 2 * s1[:, 1] * v1[:, 0] * v1[:, 1] + s1[:, 0] * v1[:, 1] ** 2
    terms = 0.5 * (np.log(det) + quad / det)
    assert holed == pytest.approx(float(np.sum(terms[10:])), rel=1e-10)
    assert math.isfinite(full) and holed != full


def _prediction_gain(y, x, order=40):
    """Per-sample log-likelihood a long autoregression gains on ``y`` over white ``x``:
    ``-log(sigma_y / sigma_x)``, ``sigma`` the one-step prediction standard deviation."""
    lags = np.column_stack([y[order - j - 1 : y.size - j - 1] for j in range(order)])
    coef, *_ = np.linalg.lstsq(lags, y[order:], rcond=None)
    return -0.5 * math.log(float(np.var(y[order:] - lags @ coef)) / float(np.var(x)))


@pytest.mark.parametrize("frac", [0.2, 0.35, 0.7, 0.9])
def test_the_skews_move_keeps_white_noise_white(frac):
    """White noise moved by 3 + f samples: moved by interpolation, a long
    autoregression predicts it better, by Kolmogorov's ``-log max(f, 1 - f)`` per sample
    (the spurious gain a skew candidate got); moved by ``shifted`` (all-pass), by
    nothing."""
    rng = np.random.default_rng(int(frac * 100))
    n = 40000
    t = np.arange(n) * DT
    x = rng.standard_normal(n)
    interp = np.interp(t + (3 + frac) * DT, t, x)[: n - 10]  # the end clamps
    moved = shifted(t, x, (3 + frac) * DT)[300 : n - 300]  # the padded ends
    # both variances come from the same draws, so their log ratio's sampling error is far
    # below a lone log variance's sqrt(2 / n) = 0.007 (seen: < 1e-3); the AR(40)
    # truncation of the MA(1), its root at max/min = 1.5-9 from the unit circle: < 1e-3.
    # The noise-variance ratio (1-f)^2 + f^2 in place of Kolmogorov's would miss by
    # 0.006-0.13 (0.03 at f = 0.2)
    assert _prediction_gain(interp, x) == pytest.approx(-math.log(max(frac, 1 - frac)), abs=0.005)
    assert abs(_prediction_gain(moved, x)) < 0.005
    # and the move is the delay: a band-limited signal comes back at t + tau
    sig = np.sin(2 * math.pi * 1.3 * t) + 0.3 * np.cos(2 * math.pi * 7.0 * t)
    tau = (3 + frac) * DT
    want = np.sin(2 * math.pi * 1.3 * (t + tau)) + 0.3 * np.cos(2 * math.pi * 7.0 * (t + tau))
    assert np.max(np.abs(shifted(t, sig, tau) - want)[20:-20]) < 2e-3


@pytest.fixture(scope="module")
def scored():
    t, phi, p, cl = _linear_run()
    labels = block_labels(t.size, 5)
    sc = InnovationScore(t, phi, p, labels)
    m = FilterModel(_linear_table(phi, p), RIG, 0.0, 0.0, cl)
    scales, z0, vib = sc.setup(m)
    sc.noise_ref = z0
    z = sc.fit(m, z0, scales, vib)
    return t, phi, p, cl, labels, sc, m, scales, vib, z


@pytest.mark.parametrize("block", [0, 2, 4])
def test_a_folds_fit_never_sees_its_block(scored, block):
    """Issue 13: held out. Whatever block ``b`` holds, the fold's fitted parameters are
    the same (an end block cut off, an inner one's two sides fitted as two segments)."""
    t, phi, p, cl, labels, sc, m, scales, vib, z = scored
    z_b = sc.fit(m, z, scales, vib, block)
    rng = np.random.default_rng(block)
    inside = labels == block
    phi2, cl2 = phi.copy(), cl.copy()
    phi2[inside] += 0.05 * rng.standard_normal(inside.sum())
    cl2[inside] += 1e-3 * rng.standard_normal(inside.sum())
    sc2 = InnovationScore(t, phi2, p, labels)
    m2 = FilterModel(m.aero, RIG, 0.0, 0.0, cl2)
    np.testing.assert_array_equal(sc2.fit(m2, z, scales, vib, block), z_b)
    # and scored on the block, the spoiled data are far less likely
    nll, _ = sc.block_nll(m, z_b, scales, vib)
    nll2, _ = sc2.block_nll(m2, z_b, scales, vib)
    assert nll2[block] > nll[block] + 1000


def test_the_block_sums_are_the_kernels_likelihood(scored):
    t, phi, p, cl, labels, sc, m, scales, vib, z = scored
    nll, n = sc.block_nll(m, z, scales, vib)
    run = sc._objective(m, slice(None), scales, vib)
    assert float(np.sum(nll)) == pytest.approx(run(z)[0], rel=1e-10)
    assert int(np.sum(n)) == t.size - sc.nskip


def test_block_gains_are_the_generalised_sd_cut():
    base = np.array([100.0, 200.0])
    ext = np.array([90.0, 200.0])
    n = np.array([1000, 1000])
    total, per = block_gains(base, ext, n)
    assert per[0] == pytest.approx(1 - math.exp(-0.01)) and per[1] == 0.0
    assert total == pytest.approx(1 - math.exp(-10 / 2000))


def _reference_filter(phi, cl, miss):
    """The linear filter of :func:`_kernel_run` in numpy, the balance's update skipped at
    ``miss`` (the encoder's alone): ``(nll, v, S)`` with the kernel's conventions."""
    z = np.array([math.log(math.sqrt(K * RIG.alpha)), 0.0, math.log(8.0), math.log(3e-4)])
    z = np.concatenate([z, [math.log(4e-10), math.log(4e-10)]])
    z[1] = math.log(-D * RIG.alpha * RIG.beta / (2 * math.exp(z[0])))
    A, Qc, H, r, *_ = state_space(z, 1, False, RIG, 0.0)
    Phi, Qd = discretise(A, Qc, DT / 5)
    x, P = np.zeros(3), np.diag([1e-6, 1e-4, 1e-8])
    v, sv, nll = np.zeros((phi.size, 2)), np.ones((phi.size, 3)), 0.0
    for k in range(phi.size):
        if k > 0:
            for _ in range(5):
                x, P = Phi @ x, Phi @ P @ Phi.T + Qd
        rows = [0] if miss[k] else [0, 1]
        Hk = H[rows]
        S = Hk @ P @ Hk.T + np.diag(r[rows])
        e = np.array([phi[k], cl[k]])[rows] - Hk @ x
        if k >= 10:
            nll += 0.5 * (math.log(np.linalg.det(S)) + e @ np.linalg.solve(S, e))
        v[k, : len(rows)] = e
        sv[k] = (S[0, 0], 0.0, 1.0) if miss[k] else (S[0, 0], S[0, 1], S[1, 1])
        G = P @ Hk.T @ np.linalg.inv(S)
        x, P = x + G @ e, P - G @ Hk @ P
    return nll, v, sv


def test_a_balance_read_missing_is_updated_by_the_encoder_alone():
    """A NaN in the balance alone (a gated spike): the kernel makes the encoder's scalar
    update and likelihood term there, a zero balance innovation of unit variance,
    uncorrelated; against a numpy Kalman filter that drops the balance's row."""
    _, phi, _, cl = _linear_run(1500)
    miss = np.zeros(phi.size, dtype=bool)
    miss[[200, 201, 640, 1333]] = True
    c = cl.copy()
    c[miss] = np.nan
    nll, v, sv = _kernel_run(np.ascontiguousarray(phi), c)
    ref_nll, ref_v, ref_s = _reference_filter(phi, cl, miss)
    assert nll == pytest.approx(ref_nll, rel=1e-9)
    np.testing.assert_allclose(v, ref_v, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(sv, ref_s, rtol=1e-6, atol=1e-20)
    assert np.all(v[miss, 1] == 0) and np.all(sv[miss, 1:] == [0.0, 1.0])
    # and nothing missing: the same reference with both rows everywhere
    full, v0, _ = _kernel_run(np.ascontiguousarray(phi), np.ascontiguousarray(cl))
    assert full == pytest.approx(_reference_filter(phi, cl, np.zeros_like(miss))[0], rel=1e-9)


def test_the_balances_spikes_are_found_and_replaced_and_a_misfit_is_not(scored):
    """Three single-sample spikes of 40 balance-noise sd (9.6 innovation sd) in a clean run are found, exactly
    those samples, and replaced by the filter's prediction (within 4 of its innovation
    sd of the clean balance; every other sample untouched); the clean run has none; a
    sustained offset (a misfit: its next samples stay far off) is not a spike."""
    t, phi, p, cl, labels, sc, m, scales, vib, z = scored
    clean = InnovationScore(t, phi, p, labels)
    assert not clean.spikes(m, z, scales, vib).any()
    at = np.array([700, 1900, 3100])
    spiky = cl.copy()
    spiky[at] += np.array([1, -1, 1]) * 40 * 2e-5
    sc2 = InnovationScore(t, phi, p, labels)
    m2 = FilterModel(m.aero, RIG, 0.0, 0.0, spiky)
    gate = sc2.spikes(m2, z, scales, vib)
    np.testing.assert_array_equal(np.flatnonzero(gate), at)
    # the score's own filters still read the balance there (the spikes, 9.6 sd)
    _, v_all, s_all = sc2._objective(m2, slice(None), scales, vib)(z)
    assert np.all(np.abs(v_all[at, 1]) > 5 * np.sqrt(s_all[at, 2]))
    fixed = sc2.spike_free(m2, z, scales, vib, gate)
    np.testing.assert_array_equal(np.delete(fixed, at), np.delete(spiky, at))
    _, _, sv = sc._objective(m, slice(None), scales, vib)(z)
    assert np.all(np.abs(fixed[at] - cl[at]) < 4 * np.sqrt(sv[at, 2]))
    assert np.all(np.abs(spiky[at] - cl[at]) > 9 * np.sqrt(sv[at, 2]))  # 40 noise sd
    step = cl.copy()
    step[2500:2700] += 40 * 2e-5
    sc3 = InnovationScore(t, phi, p, labels)
    m3 = FilterModel(m.aero, RIG, 0.0, 0.0, step)
    assert sc3._balance_z(m3, z, scales, vib, np.zeros(t.size, dtype=bool))[2500] > 5
    assert not sc3.spikes(m3, z, scales, vib)[2495:2705].any()


def test_the_trapped_log_variances_are_the_noises_and_the_lines_input():
    """The indices :func:`trapped` restarts: the encoder's and the balance's noise
    (``r``) and, with a vibration line, its displacement input (``Qc`` of the line's
    displacement state), each moving that and nothing else in the state space."""
    from rollpipe.models.innovation_gain import NA, trapped

    z = np.array([0.1, -0.5, 4.0, -8.0, -15.0, -18.0, 5.6, -3.4, -7.6, -6.1])
    lin = np.concatenate([[0.0, 0.0], z])  # the filter's layout: 3 corrections, then these
    assert len(trapped(False)) == 2 and len(trapped(True)) == 3
    base = state_space(lin, 1, True, RIG, 0.0)
    for i, what in zip(trapped(True), ("r1", "r2", "line"), strict=True):
        moved = lin.copy()
        moved[i - NA + 2] += 1.0
        A, Qc, H, r, *_ = state_space(moved, 1, True, RIG, 0.0)
        np.testing.assert_array_equal(A, base[0])
        if what == "line":
            changed = np.argwhere(Qc != base[1])
            np.testing.assert_array_equal(changed, [[3, 3]])  # the line's displacement
            np.testing.assert_array_equal(r, base[3])
        else:
            np.testing.assert_array_equal(Qc, base[1])
            assert (r != base[3]).tolist() == [what == "r1", what == "r2"]
