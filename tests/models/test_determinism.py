"""The envelope test behind ``auto``'s determinism gate (rollpipe.models.determinism):
its size on Gaussian (driven, linear) records over damping and length, its power on
noisy limit cycles, and the Rayleigh value it is built on."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rollpipe.models.determinism import RAYLEIGH_CV, envelope_test

DT = 0.005  # 200 Hz, the rig's rate


def _driven(rng, zeta: float, f_hz: float, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """A lightly to well damped linear oscillator driven by white Gaussian noise: the
    exact discretisation's AR(2) (poles exp((-zeta +- i sqrt(1 - zeta^2)) w dt))."""
    n = int(seconds / DT)
    w = 2 * math.pi * f_hz
    r = math.exp(-zeta * w * DT)
    a1, a2 = 2 * r * math.cos(w * math.sqrt(1 - zeta**2) * DT), -(r**2)
    e = rng.standard_normal(n + 2000)
    x = np.zeros_like(e)
    for k in range(2, len(e)):
        x[k] = a1 * x[k - 1] + a2 * x[k - 2] + e[k]
    return np.arange(n) * DT, x[2000:]


def _limit_cycle(rng, f_hz: float, seconds: float, noise: float) -> tuple:
    """A van der Pol cycle (mu 0.3, amplitude 2) kicked by white forcing, plus
    measurement noise: a deterministic cycle whose amplitude turbulence perturbs."""
    n = int(seconds / DT)
    w = 2 * math.pi * f_hz
    x, v = 2.0, 0.0
    out = np.empty(n)
    kick = rng.standard_normal(n) * noise * w * math.sqrt(w / DT)
    for k in range(n):
        a = 0.3 * w * (1 - x * x / 4) * v - w * w * x + kick[k]
        v += a * DT
        x += v * DT
        out[k] = x
    return np.arange(n) * DT, out + 0.01 * rng.standard_normal(n)


def test_size_on_gaussian_records_over_damping_and_length():
    """Under the null (a Gaussian process) the surrogate p is uniform, so p <= 0.05 on
    about 5 % of records whatever the damping (zeta 0.01-0.3) and length (20-60 s); and
    the gate (p <= 0.01 and cv <= 0.25) calls none deterministic."""
    rng = np.random.default_rng(14)
    ps, calls = [], 0
    for zeta in (0.01, 0.03, 0.1, 0.3):
        for seconds in (20.0, 60.0):
            for _ in range(20):
                t, x = _driven(rng, zeta, 2.0, seconds)
                d = envelope_test(t, x, n_surrogates=99, seed=int(rng.integers(1 << 30)))
                ps.append(d.p)
                calls += d.deterministic
    ps = np.asarray(ps)
    # a broad resonance's periodogram may peak below ten cycles per record: not tested
    assert np.isfinite(ps).sum() >= 150, np.count_nonzero(np.isnan(ps))
    ps = ps[np.isfinite(ps)]
    m = len(ps)
    # p <= 0.05 expected on 5 % (binomial sd ~2.8 at 160); beyond 2.5 sd fails
    lo, hi = 0.05 * m - 2.5 * math.sqrt(0.0475 * m), 0.05 * m + 2.5 * math.sqrt(0.0475 * m)
    assert max(lo, 0) <= np.count_nonzero(ps <= 0.05) <= hi, np.sort(ps)[:20]
    # uniform in the middle as well: p <= 0.5 on half, +- 2.5 sd
    assert abs(np.count_nonzero(ps <= 0.5) - m / 2) <= 2.5 * math.sqrt(m / 4)
    assert calls == 0


def test_a_long_narrowband_gaussian_record_reads_the_rayleigh_value():
    rng = np.random.default_rng(3)
    t, x = _driven(rng, 0.05, 2.0, 600.0)
    d = envelope_test(t, x, n_surrogates=19)
    # envelope correlation time 1/(zeta w) = 1.6 s: ~370 independent values, the cv's
    # sampling sd ~0.03; the band 0.5-1.5 f0 holds all of a zeta 0.05 resonance
    assert abs(d.cv - RAYLEIGH_CV) < 0.08, d
    assert not d.deterministic


@pytest.mark.parametrize("noise", [0.02, 0.05, 0.1])
def test_noisy_limit_cycles_are_called_deterministic(noise):
    rng = np.random.default_rng(int(noise * 1000))
    hits = []
    for _ in range(5):
        t, x = _limit_cycle(rng, 2.2, 45.0, noise)
        d = envelope_test(t, x, seed=int(rng.integers(1 << 30)))
        assert d.cv < 0.25 and abs(d.f0_hz - 2.2) < 0.3, d
        hits.append(d.deterministic)
    assert all(hits)


def test_too_short_or_too_slow_records_are_not_called():
    assert not envelope_test([], []).deterministic
    t = np.arange(0, 8.0, DT)  # 3 s after the skip: 6.6 cycles of 2.2 Hz, fewer than ten
    d = envelope_test(t, np.sin(2 * math.pi * 2.2 * t))
    assert math.isnan(d.cv) and not d.deterministic
