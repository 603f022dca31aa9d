"""Turbulence shapes: first-order (unchanged) and second-order Gauss-Markov forcing.

The statistical checks compare with formulas written here from the continuous process
(autocovariance, aliased spectrum), not with the generator's own discretisation, and
their tolerances are a few standard errors of the estimator.
"""

from __future__ import annotations

import copy
import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.signal import lfilter

from rollpipe.errors import ConfigError
from rollpipe.sim import effects as fx
from rollpipe.sim import presets, simulate_run
from rollpipe.sim.spec import parse_spec

DT = 1.0 / 800.0  # the sample runs' half-step forcing grid (400 Hz RK4)
RMS = 3e-4
BW = 8.0
SHAPES = [("first_order", 0.7), ("second_order", 0.7), ("second_order", 0.3)]


def _spec(shape: str, zeta: float = 0.7) -> SimpleNamespace:
    return SimpleNamespace(rms_cl=RMS, bandwidth_hz=BW, shape=shape, damping_ratio=zeta)


def _records(shape: str, zeta: float, n: int, count: int, seed: int = 0) -> np.ndarray:
    seeds = np.random.SeedSequence(seed).spawn(count)
    spec = _spec(shape, zeta)
    return np.array([fx.turbulence(np.random.default_rng(s), n, DT, spec) for s in seeds])


def _acf(lag_s: np.ndarray, shape: str, zeta: float) -> np.ndarray:
    """Autocovariance of the continuous process (textbook closed forms)."""
    w = 2 * math.pi * BW
    tau = np.abs(lag_s)
    if shape == "first_order":
        return RMS**2 * np.exp(-w * tau)
    wd = w * math.sqrt(1 - zeta**2)  # underdamped cases only here
    return (
        RMS**2
        * np.exp(-zeta * w * tau)
        * (np.cos(wd * tau) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * tau))
    )


# -- first order: the existing generator, bit for bit ---------------------------------

#: ``coloured_noise(default_rng(20240611), 6, 1/800, 3e-4, 8.0)`` from the code before
#: the shapes were added (commit b4a5b97)
OLD_FIRST_ORDER = [
    -6.33567361671874e-05,
    -0.00011287261545456871,
    -9.057668225592115e-05,
    -0.0002695848660341431,
    -0.0002238427432357005,
    -0.00024337529389100346,
]


def test_first_order_is_bit_identical_to_the_old_generator():
    x = fx.turbulence(np.random.default_rng(20240611), 6, DT, _spec("first_order"))
    assert x.tolist() == OLD_FIRST_ORDER
    # and on a long record, the old recursion written out with lfilter
    n = 5000
    y = fx.turbulence(np.random.default_rng(3), n, DT, _spec("first_order"))
    w = np.random.default_rng(3).standard_normal(n)
    a = math.exp(-2 * math.pi * BW * DT)
    ref, _ = lfilter([math.sqrt(1 - a * a) * RMS], [1.0, -a], w[1:], zi=[a * RMS * w[0]])
    np.testing.assert_array_equal(y, np.concatenate([[RMS * w[0]], ref]))


def test_default_shape_is_first_order_and_damping_ratio_defaults_to_0p7():
    spec = presets.ftr_spec("x", effects={"turbulence": {"rms_cl": RMS, "bandwidth_hz": BW}})
    run = parse_spec({"runs": [spec]}, "t.yaml")[0]
    assert run.effects.turbulence.shape == "first_order"
    assert run.effects.turbulence.damping_ratio == 0.7


def test_bad_shape_and_damping_ratio_are_config_errors():
    for bad, where in (({"shape": "third_order"}, "shape"), ({"damping_ratio": 0.0}, "damping")):
        spec = presets.ftr_spec("x", effects={"turbulence": {"rms_cl": RMS, **bad}})
        with pytest.raises(ConfigError, match=f"effects.turbulence.{where}"):
            parse_spec({"runs": [spec]}, "t.yaml")


def test_a_second_order_run_differs_only_in_its_forcing():
    base = presets.ftr_spec(
        "x",
        effects={"turbulence": {"rms_cl": RMS, "bandwidth_hz": BW}, "encoder": {"noise_deg": 0.03}},
        duration_s=4.0,
    )
    second = copy.deepcopy(base)
    second["effects"]["turbulence"]["shape"] = "second_order"
    (f1, _, t1), (f2, _, t2) = (
        simulate_run(parse_spec({"runs": [s]}, "t.yaml")[0]) for s in (base, second)
    )
    assert not np.allclose(f1["phi_deg"], f2["phi_deg"])
    assert t2["spec"]["effects"]["turbulence"]["shape"] == "second_order"
    assert 0.5 * RMS < t2["turbulence_cl_rms_realised"] < 1.5 * RMS


# -- second order: the discretisation --------------------------------------------------


@pytest.mark.parametrize("zeta", [0.3, 0.7, 2.0])
def test_van_loan_covariance_keeps_the_stationary_distribution(zeta):
    """``Q_d = P - Phi P Phi^T`` with ``P = diag(rms^2, w^2 rms^2)``, ``Phi = expm(A dt)``."""
    phi, qd = fx.second_order_discretisation(DT, RMS, BW, zeta)
    w = 2 * math.pi * BW
    p = np.diag([RMS**2, (w * RMS) ** 2])
    np.testing.assert_allclose(qd, p - phi @ p @ phi.T, rtol=1e-8, atol=1e-12 * p.max())
    # Phi: the damped oscillator's free response over one step
    x1 = phi @ np.array([1.0, 0.0])
    roots = np.roots([1.0, 2 * zeta * w, w * w])
    c = np.array([[1.0, 1.0], roots]) + 0j
    amp = np.linalg.solve(c, [1.0, 0.0])
    expected = (amp * np.exp(roots * DT)).sum(), (amp * roots * np.exp(roots * DT)).sum()
    np.testing.assert_allclose(x1, np.real(expected), rtol=1e-10, atol=1e-12)


def test_second_order_recursion_equals_the_state_space_loop():
    n = 300
    x = fx.second_order_noise(np.random.default_rng(5), n, DT, RMS, BW, 0.7)
    phi, qd = fx.second_order_discretisation(DT, RMS, BW, 0.7)
    chol = np.linalg.cholesky(qd)
    z = np.random.default_rng(5).standard_normal((n, 2))
    s = np.array([RMS * z[0, 0], 2 * math.pi * BW * RMS * z[0, 1]])
    ref = [s[0]]
    for k in range(1, n):
        s = phi @ s + chol @ z[k]
        ref.append(s[0])
    np.testing.assert_allclose(x, ref, rtol=1e-9, atol=1e-12 * RMS)


def test_second_order_starts_stationary():
    """Ensemble variance at the first and a later sample: rms^2 within 4 standard errors."""
    count = 4000
    x = _records("second_order", 0.7, 40, count, seed=11)
    se = RMS**2 * math.sqrt(2.0 / count)
    for k in (0, 1, 39):
        assert abs(np.mean(x[:, k] ** 2) - RMS**2) < 4 * se, k
    lag = np.mean(x[:, 0] * x[:, 20])
    assert abs(lag - _acf(np.array(20 * DT), "second_order", 0.7)) < 4 * se


# -- statistics against the continuous process -------------------------------------------


@pytest.mark.parametrize(("shape", "zeta"), SHAPES)
def test_sample_variance_is_rms_squared(shape, zeta):
    """Mean of x^2 over records; SE from the autocovariance: var = 2 sum gamma^2 / n^2."""
    n, count = 16000, 30
    x = _records(shape, zeta, n, count, seed=1)
    est = float(np.mean(x**2))
    k = np.arange(1, n)
    g = _acf(k * DT, shape, zeta)
    var_one = 2.0 * (n * RMS**4 + 2.0 * np.sum((n - k) * g**2)) / n**2
    se = math.sqrt(var_one / count)
    assert se < 0.03 * RMS**2  # the check has teeth
    assert abs(est - RMS**2) < 4 * se
    # and the spread over records is what that formula says (no record is special)
    sd = np.std(np.mean(x**2, axis=1), ddof=1)
    assert 0.6 < sd / math.sqrt(var_one) < 1.4


BANDS_HZ = (0.5, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 399.0)


def _band_ratios(x: np.ndarray, psd_shape: str, zeta: float) -> tuple[np.ndarray, np.ndarray]:
    """Hann-tapered periodogram / aliased analytic PSD, averaged in bands; their SEs.

    Adjacent Hann ordinates are correlated (4/9, 1/36): the variance of a band mean of
    M x R unit-exponential ratios is 1.944 / (M R).
    """
    count, n = x.shape
    w = np.hanning(n)
    per = 2.0 * DT * np.abs(np.fft.rfft(x * w, axis=1)) ** 2 / np.sum(w * w)
    f = np.fft.rfftfreq(n, DT)
    alias = np.arange(-200, 201) / DT
    expected = fx.turbulence_psd(np.abs(f[:, None] + alias), RMS, BW, psd_shape, zeta).sum(axis=1)
    ratio = per / expected
    means, ses = [], []
    for lo, hi in zip(BANDS_HZ[:-1], BANDS_HZ[1:], strict=True):
        sel = (f >= lo) & (f < hi)
        means.append(ratio[:, sel].mean())
        ses.append(math.sqrt(1.944 / (sel.sum() * count)))
    return np.array(means), np.array(ses)


@pytest.mark.parametrize(("shape", "zeta"), SHAPES)
def test_periodogram_follows_the_analytic_spectrum(shape, zeta):
    x = _records(shape, zeta, 8192, 20, seed=2)
    ratio, se = _band_ratios(x, shape, zeta)
    assert np.all(np.abs(ratio - 1.0) < 4 * se), (ratio, se)


def test_second_order_spectrum_is_outside_a_one_pole_model():
    """The same periodogram against the one-pole spectrum misses by many SEs; above the
    bandwidth the band power falls at 40 dB/decade, not 20."""
    x = _records("second_order", 0.7, 8192, 20, seed=2)
    ratio, se = _band_ratios(x, "first_order", 0.7)
    assert np.max(np.abs(ratio - 1.0) / se) > 20
    f = np.fft.rfftfreq(x.shape[1], DT)
    per = np.mean(np.abs(np.fft.rfft(x * np.hanning(x.shape[1]), axis=1)) ** 2, axis=0)
    lo, hi = (f > 28) & (f < 32), (f > 95) & (f < 105)
    slope = math.log(per[hi].mean() / per[lo].mean()) / math.log(100 / 30)
    assert -4.3 < slope < -3.7
