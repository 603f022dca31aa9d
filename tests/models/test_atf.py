"""Derivative model and aerodynamic transfer function: the paper, synthetic truth, F-16XL."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.linalg import expm
from scipy.signal import lfilter

from rollpipe.errors import NotFittedError
from rollpipe.models.atf import QuasiSteadyModel, TransferFunctionModel
from rollpipe.models.atf_compare import cross_plot_estimate, holdout_time_rms
from rollpipe.models.atf_forms import (
    atf_time_constant_s,
    normalised_form,
    separated_gain,
    steady_dynamic_derivative,
)
from rollpipe.models.atf_lags import lag_response
from rollpipe.physics.oscillation import FrequencyResponse
from rollpipe.physics.sine import sine_frequency_response
from rollpipe.physics.sweep import sweep_frequency_response

REPO = Path(__file__).resolve().parents[2]
F16XL = REPO / ".." / "shared" / "reference" / "f16xl_r1263e"
SAMPLE_RUNS = REPO / "sample_runs"

# synthetic tunnel: l/2V = 0.05 s, 8 reduced frequencies from 0.01 to 0.5
V, L = 20.0, 2.0
K = L / (2 * V)
OMEGA_HAT = np.logspace(-2, np.log10(0.5), 8)


# --------------------------------------------------------------------------- helpers
def exact_lags_sine(t, w, x0, taus):
    """Lag states for ``x0 sin(w t)``: oscillator + lags as one linear system, matrix
    exponential per step, from rest ten time constants before ``t[0]`` (exact)."""
    n = len(taus)
    A = np.zeros((n + 2, n + 2))
    for i, tau in enumerate(taus):
        A[i, i] = -1.0 / tau
        A[i, n] = x0 / tau
    A[n, n + 1], A[n + 1, n] = w, -w
    h = t[1] - t[0]
    phi = expm(A * h)
    n_pre = int(np.ceil(10 * max(taus) / h))
    t0 = t[0] - n_pre * h
    s = np.zeros(n + 2)
    s[n], s[n + 1] = np.sin(w * t0), np.cos(w * t0)
    for _ in range(n_pre):
        s = phi @ s
    out = np.empty((t.size, n))
    for j in range(t.size):
        out[j] = s[:n]
        s = phi @ s
    return out.T


def noise(rng, n, sd_col=0.004, sd_white=0.004, rho=0.98):
    """Coloured (AR(1), stationary start) plus white noise."""
    e = rng.standard_normal(n) * sd_col * np.sqrt(1 - rho**2)
    ar = lfilter([1.0], [1.0, -rho], e, zi=[rng.standard_normal() * sd_col * rho])[0]
    return ar + sd_white * rng.standard_normal(n)


def sine_series(c_att, c_sep, T, seed, fs=20.0, amp_deg=5.0):
    """One series of 8 sine runs through the given lags, with drift and noise."""
    rng = np.random.default_rng(seed)
    parts = []
    for om in OMEGA_HAT:
        w = om / K
        f = w / (2 * np.pi)
        dur = max(8.0 / f, 60.0)
        t = np.arange(0.0, dur, 1.0 / fs)
        x0 = np.deg2rad(amp_deg)
        z = exact_lags_sine(t, w, x0, np.asarray(T) * K)
        x = x0 * np.sin(w * t)
        y = 0.05 + 0.002 * t / dur + c_att * x + np.asarray(c_sep) @ z + noise(rng, t.size)
        xm = x + np.deg2rad(0.02) * rng.standard_normal(t.size)
        parts.append(sine_frequency_response(t, xm, y, f, velocity_mps=V, length_m=L))
    return FrequencyResponse.concatenate(parts)


# --------------------------------------------------------------------------- the paper
def test_paper_worked_example_eqs_24_25():
    c_beta0, c_betadot0, c_att, T = 0.30, -2.2, -0.25, 4.0
    c_sep = separated_gain(c_beta0, c_att)
    assert c_sep == pytest.approx(0.55)
    assert steady_dynamic_derivative([c_sep], [T]) == pytest.approx(c_betadot0)

    atf = TransferFunctionModel.from_params(c_att, [c_sep], [T])
    qs = QuasiSteadyModel.from_params(c_beta0, c_betadot0)
    assert str(atf.normalised()) == "0.30 (1 - 3.33 s)/(1 + 4 s)"
    assert str(qs.normalised()) == "0.30 (1 - 7.33 s)"
    nf = normalised_form(c_att, [c_sep], [T])
    assert nf.gain == pytest.approx(0.30)
    assert nf.numerator[1] == pytest.approx(-1.0 / 0.30)
    s = 1j * np.array([0.01, 0.3, 2.0])
    np.testing.assert_allclose(nf(s), atf.frequency_response(s.imag))

    w = np.logspace(-3, 1, 60)
    ar_qs, ar_atf = qs.amplitude_ratio(w), atf.amplitude_ratio(w)
    assert np.all(np.diff(ar_qs) > 0), "derivative model's AR must rise with frequency"
    assert np.all(np.diff(ar_atf) < 0), "transfer function's AR must fall with frequency"
    assert ar_qs[-1] > 10 and ar_atf[-1] == pytest.approx(3.33 / 4, rel=0.02)
    ph_qs, ph_atf = qs.phase_deg(w), atf.phase_deg(w)
    low = w <= 0.01
    # both phase lags ~ -7.33 W rad at low frequency (sum of time constants, Eq. 12b)
    np.testing.assert_allclose(ph_atf[low], ph_qs[low], rtol=0.01)
    assert np.all(ph_atf[low] < 0)
    assert abs(ph_atf[-1] - ph_qs[-1]) > 45  # and part ways at high frequency

    # the zero-frequency dynamic derivative of the ATF is the derivative model's
    assert atf.dynamic_derivative(1e-6) == pytest.approx(c_betadot0, rel=1e-6)
    # cross plot of exact ATF points: slope -T, intercept C_att (Eq. 21)
    cp = cross_plot_estimate(atf.static_derivative(w), atf.dynamic_derivative(w))
    assert cp.time_constant == pytest.approx(T, rel=1e-9)
    assert cp.c_att == pytest.approx(c_att, abs=1e-9)


def test_time_constant_in_seconds():
    assert atf_time_constant_s(4.0, velocity_mps=20.0, length_m=2.0) == pytest.approx(0.2)
    m = TransferFunctionModel.from_params(-0.25, [0.55], [4.0])
    np.testing.assert_allclose(m.time_constants_s(20.0, 2.0), [0.2])
    assert m.summary(20.0, 2.0)["atf_time_constant_s"] == pytest.approx(0.2)


# --------------------------------------------------------------------------- estimator API
def test_unfitted_models_refuse_to_predict():
    for m in (QuasiSteadyModel(), TransferFunctionModel()):
        with pytest.raises(NotFittedError, match="not fitted"):
            m.predict([0.1])
        with pytest.raises(NotFittedError):
            m.simulate([0.0, 1.0], [0.0, 0.1], velocity_mps=1.0, length_m=1.0)


def test_bad_options_are_errors():
    with pytest.raises(ValueError, match="n_lags"):
        TransferFunctionModel(n_lags=3)
    with pytest.raises(ValueError, match="rate_term"):
        TransferFunctionModel(rate_term="yes")
    with pytest.raises(ValueError, match="selection"):
        TransferFunctionModel(selection="aic")


def test_lone_frequency_is_refused():
    with pytest.raises(ValueError, match="at least 3 frequencies"):
        TransferFunctionModel().fit([0.1], [0.3], [-2.0])


def test_fit_returns_self_and_exact_on_model_points():
    w = OMEGA_HAT
    truth = TransferFunctionModel.from_params(0.8, [-0.6], [6.0], c_dot=1.5)
    st, dy = truth.static_derivative(w), truth.dynamic_derivative(w)
    m = TransferFunctionModel(n_lags=1, rate_term=True)
    assert m.fit(w, st, dy) is m
    assert m.T_[0] == pytest.approx(6.0, rel=1e-6)
    assert m.c_att_ == pytest.approx(0.8, abs=1e-7)
    assert m.c_dot_ == pytest.approx(1.5, abs=1e-6)
    q = QuasiSteadyModel().fit(w, 0.3 + 0 * w, -2.2 + 0 * w)
    assert (q.c_x_, q.c_xdot_) == pytest.approx((0.3, -2.2))


# --------------------------------------------------------------------------- exact lag
def test_lag_discretisation_is_exact_for_its_hold():
    tau = 0.7
    t = np.linspace(0.0, 5.0, 51)
    # piecewise-linear input: FOH is exact; compare with the analytic ramp response
    x = 0.3 * t
    z = lag_response(t, x, tau, "foh")
    exact = 0.3 * (t - tau * (1 - np.exp(-t / tau)))
    np.testing.assert_allclose(z, exact, atol=1e-12)
    # step after the first sample under ZOH: exact first-order step response
    xs = np.ones_like(t)
    xs[0] = 0.0
    zs = lag_response(t, xs, tau, "zoh")
    np.testing.assert_allclose(zs[2:], 1 - np.exp(-(t[2:] - t[1]) / tau), atol=1e-12)
    # non-uniform grid takes the general path and agrees with the uniform one
    tn = np.sort(np.concatenate([t, [0.05, 1.234]]))
    zn = lag_response(tn, 0.3 * tn, tau, "foh")
    np.testing.assert_allclose(zn, 0.3 * (tn - tau * (1 - np.exp(-tn / tau))), atol=1e-12)


def test_simulate_matches_frequency_response_in_steady_state():
    m = TransferFunctionModel.from_params(-0.25, [0.55], [4.0], c_dot=0.2, bias=0.1)
    W = 0.2
    w = W / K
    t = np.arange(0.0, 60.0, 0.002)
    x = 0.05 * np.sin(w * t)
    y = m.simulate(t, x, velocity_mps=V, length_m=L)
    g = complex(m.frequency_response(W))
    late = t > 10 * 4.0 * K
    expected = 0.1 + 0.05 * np.imag(g * np.exp(1j * w * t))
    np.testing.assert_allclose(y[late], expected[late], atol=2e-6)


# --------------------------------------------------------------------------- synthetic sine
@pytest.mark.parametrize("T", [2.0, 5.0, 10.0, 20.0])
@pytest.mark.parametrize("seed", [11, 12])
def test_first_order_lag_recovered_from_eight_sine_runs(T, seed):
    fr = sine_series(-0.25, [0.55], [T], seed)
    m = TransferFunctionModel(n_lags="auto", rate_term=False).fit(fr)
    assert m.n_lags_ == 1, m.selection_
    assert m.T_[0] == pytest.approx(T, rel=0.10)
    assert m.c_att_ == pytest.approx(-0.25, abs=0.02)
    assert m.c_sep_[0] == pytest.approx(0.55, abs=0.03)
    # the standard errors are honest: truth within 4 of them
    assert abs(m.T_[0] - T) < 4 * m.T_se_[0]
    # the paper's cross plot agrees where C_xdot = 0
    cp = cross_plot_estimate(fr.static_deriv, fr.dynamic_deriv, fr.dynamic_se)
    assert cp.time_constant == pytest.approx(T, rel=0.10)
    assert cp.c_att == pytest.approx(-0.25, abs=0.02)
    # the derivative model cannot follow the frequency dependence
    q = QuasiSteadyModel().fit(fr)
    assert q.chi2_ > 10 * m.chi2_


@pytest.mark.parametrize("seed", [21, 22])
@pytest.mark.parametrize(("c_sep", "T"), [([0.3, 0.4], [1.5, 20.0]), ([0.35, 0.3], [3.0, 30.0])])
def test_second_order_truth_recognised(seed, c_sep, T):
    fr = sine_series(-0.25, c_sep, T, seed)
    m = TransferFunctionModel(n_lags="auto", rate_term=False).fit(fr)
    assert m.n_lags_ == 2, m.selection_
    np.testing.assert_allclose(np.sort(m.T_), np.sort(T), rtol=0.25)
    assert m.c_att_ == pytest.approx(-0.25, abs=0.03)


def test_rate_term_auto_on_pitch_like_truth():
    truth = dict(c_att=0.8, c_sep=[-0.6], T=[6.0])
    rng = np.random.default_rng(5)
    w = OMEGA_HAT
    m0 = TransferFunctionModel.from_params(truth["c_att"], truth["c_sep"], truth["T"], c_dot=1.5)
    se = 0.01 + 0 * w
    st = m0.static_derivative(w) + se * rng.standard_normal(w.size)
    dy = m0.dynamic_derivative(w) + se / w * 0.05 * rng.standard_normal(w.size)
    m = TransferFunctionModel(n_lags="auto", rate_term="auto").fit(w, st, dy, se, se / w * 0.05)
    assert m.rate_term_ and m.n_lags_ == 1
    assert m.T_[0] == pytest.approx(6.0, rel=0.1)


# --------------------------------------------------------------------------- time domain
def test_time_domain_fit_recovers_lag_on_a_sweep():
    Vs, Ls = 0.28, 0.25
    k = Ls / (2 * Vs)
    dt, n = 0.1, 3000
    t = np.arange(n) * dt
    lines = np.arange(3, 61)
    f = lines / (n * dt)
    ph = -np.pi * np.arange(1, f.size + 1) ** 2 / f.size
    a = np.full(f.size, np.deg2rad(3.0) / np.sqrt(f.size / 2))
    x = np.sin(np.outer(t, 2 * np.pi * f) + ph) @ a
    # exact lag by an oscillator bank (same construction as the sine helper)
    nK = f.size
    A = np.zeros((1 + 2 * nK, 1 + 2 * nK))
    tau = 12.0 * k
    A[0, 0] = -1 / tau
    A[0, 1::2] = a / tau
    for i, wi in enumerate(2 * np.pi * f):
        A[1 + 2 * i, 2 + 2 * i], A[2 + 2 * i, 1 + 2 * i] = wi, -wi
    phi = expm(A * dt)
    s = np.zeros(1 + 2 * nK)
    s[1::2], s[2::2] = np.sin(ph), np.cos(ph)
    for _ in range(n):  # one whole period (300 s = 56 tau) from rest: settled, in phase
        s = phi @ s
    z = np.empty(n)
    for j in range(n):
        z[j] = s[0]
        s = phi @ s
    rng = np.random.default_rng(3)
    y = 1.7 + 3.1 * x + 1.9 * np.gradient(x, t) * k - 1.7 * z + noise(rng, n, 0.004, 0.004, 0.95)
    m = TransferFunctionModel(n_lags=1, rate_term=True).fit_time(
        t, x, y, velocity_mps=Vs, length_m=Ls
    )
    assert m.T_[0] == pytest.approx(12.0, rel=0.1)
    assert abs(m.T_[0] - 12.0) < 4 * m.T_se_[0]
    assert m.c_att_ == pytest.approx(3.1, abs=0.05)
    assert m.c_dot_ == pytest.approx(1.9, abs=0.2)
    # frequency route on the same data agrees
    fr = sweep_frequency_response(t, x, y, velocity_mps=Vs, length_m=Ls)
    mf = TransferFunctionModel(n_lags="auto", rate_term=True).fit(fr)
    assert mf.n_lags_ == 1
    assert mf.T_[0] == pytest.approx(12.0, rel=0.1)


# --------------------------------------------------------------------------- sample runs
def test_sample_run_sway_series_if_present():
    runs = sorted(SAMPLE_RUNS.glob("fo_sway_a25_f*hz.csv"))
    if len(runs) < 5:
        pytest.skip("sample forced-oscillation runs not present")
    yaml = pytest.importorskip("yaml")
    parts, truth = [], None
    for csv in runs:
        meta = yaml.safe_load(csv.with_suffix(".yaml").read_text())
        tr = yaml.safe_load(csv.with_name(csv.stem + ".truth.yaml").read_text())
        truth = tr["transfer_function"]
        d = pd.read_csv(csv)
        parts.append(
            sine_frequency_response(
                d["time_s"].to_numpy(),
                np.deg2rad(d[meta["motion_variable"]].to_numpy()),
                d[meta["response"]].to_numpy(),
                meta["frequency_hz"],
                velocity_mps=meta["velocity_mps"],
                length_m=meta["span_m"],
            )
        )
    fr = FrequencyResponse.concatenate(parts)
    m = TransferFunctionModel(n_lags="auto", rate_term=False).fit(fr)
    T = truth["lags"][0]["T"]
    assert m.n_lags_ == len(truth["lags"])
    assert m.T_[0] == pytest.approx(T, rel=0.10)
    assert m.c_att_ == pytest.approx(truth["c_att"], abs=0.02)


# --------------------------------------------------------------------------- F-16XL
@pytest.fixture(scope="module")
def f16xl():
    csv = F16XL / "f16xl_r1263e.csv"
    if not csv.exists():
        pytest.skip("../shared/reference/f16xl_r1263e not present")
    yaml = pytest.importorskip("yaml")
    meta = yaml.safe_load((F16XL / "f16xl_r1263e.yaml").read_text())
    d = pd.read_csv(csv)
    return (
        d["time_s"].to_numpy(),
        np.deg2rad(d[meta["motion_variable"]].to_numpy()),
        d[meta["response"]].to_numpy(),
        meta,
    )


def test_f16xl_one_lag_with_rate_term(f16xl):
    t, x, y, meta = f16xl
    V16, L16 = meta["velocity_mps"], meta["span_m"]
    fr = sweep_frequency_response(
        t, x, y, velocity_mps=V16, length_m=L16, band_hz=tuple(meta["frequency_band_hz"])
    )
    assert 50 <= fr.frequency_hz.size <= 61
    m = TransferFunctionModel(n_lags="auto", rate_term=True).fit(fr)
    assert m.n_lags_ == 1, m.selection_
    tau = m.time_constants_s(V16, L16)[0]
    assert 3.0 < tau < 9.0
    assert 0 < m.T_se_[0] < 0.2 * m.T_[0]
    # the same choice with the rate term left to the data
    assert TransferFunctionModel(n_lags="auto", rate_term="auto").fit(fr).n_lags_ == 1

    mt = TransferFunctionModel(n_lags="auto", rate_term=True).fit_time(
        t, x, y, velocity_mps=V16, length_m=L16
    )
    assert mt.n_lags_ == 1, mt.selection_  # chosen on held-out time blocks
    # frequency and time routes agree within their (coloured-noise) standard errors
    assert abs(mt.T_[0] - m.T_[0]) < 2 * np.hypot(mt.T_se_[0], m.T_se_[0])
    assert 0 < mt.T_se_[0] < 0.2 * mt.T_[0]


def test_f16xl_holdout_residual_ratio(f16xl):
    t, x, y, meta = f16xl
    res = holdout_time_rms(
        t,
        x,
        y,
        {
            "qs": QuasiSteadyModel,
            "atf": lambda: TransferFunctionModel(n_lags=1, rate_term=True),
        },
        velocity_mps=meta["velocity_mps"],
        length_m=meta["span_m"],
        n_blocks=5,
    )
    ratio = res["atf"]["rms"] / res["qs"]["rms"]
    assert ratio <= 0.6, (res["atf"]["rms"], res["qs"]["rms"])
    assert all(a < q for a, q in zip(res["atf"]["block_rms"], res["qs"]["block_rms"], strict=True))
