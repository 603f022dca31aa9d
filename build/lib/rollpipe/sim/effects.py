"""Measurement and flow effects, generated vectorised from seeded random streams.

Each effect draws from its own child stream of the run's seed
(``numpy.random.SeedSequence(seed).spawn``), so switching one effect on or off
leaves the noise of the others unchanged.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.signal import lfilter

#: Order of the child streams of a run's seed.
STREAMS = ("turbulence", "balance_noise", "vibration", "spikes", "encoder", "normal_force")


def streams(seed: int) -> dict[str, np.random.Generator]:
    """One independent generator per effect."""
    children = np.random.SeedSequence(seed).spawn(len(STREAMS))
    return {name: np.random.default_rng(c) for name, c in zip(STREAMS, children, strict=True)}


def coloured_noise(
    rng: np.random.Generator, n: int, dt_s: float, rms: float, bandwidth_hz: float
) -> NDArray:
    """First-order (Ornstein-Uhlenbeck) noise of standard deviation ``rms``.

    Notes
    -----
    The response of ``x' + w x = white``, ``w = 2 pi f_c`` (``f_c = bandwidth_hz``).
    Exact discretisation ``x[k+1] = a x[k] + sqrt(1 - a^2) rms w[k]``,
    ``a = exp(-w dt)``; starts in its stationary distribution. Spectrum (one-sided,
    per Hz) ``G(f) = 4 w rms^2 / (w^2 + (2 pi f)^2)``: flat below ``f_c``, falling at
    20 dB/decade above (:func:`turbulence_psd`).
    """
    if rms <= 0 or n == 0:
        return np.zeros(n)
    a = math.exp(-2.0 * math.pi * bandwidth_hz * dt_s)
    w = rng.standard_normal(n)
    x0 = rms * w[0]
    y, _ = lfilter([math.sqrt(1.0 - a * a) * rms], [1.0, -a], w[1:], zi=[a * x0])
    return np.concatenate([[x0], y])


def second_order_noise(
    rng: np.random.Generator,
    n: int,
    dt_s: float,
    rms: float,
    bandwidth_hz: float,
    damping_ratio: float,
) -> NDArray:
    """Second-order Gauss-Markov noise of standard deviation ``rms``.

    The response of ``x'' + 2 zeta w x' + w^2 x = white`` (``w = 2 pi bandwidth_hz``,
    ``zeta = damping_ratio``), sampled every ``dt_s``; starts in its stationary
    distribution.

    Notes
    -----
    State ``s = (x, x')``, ``s' = A s + (0, 1) u``, ``A = [[0, 1], [-w^2, -2 zeta w]]``,
    ``u`` white of intensity ``q = 4 zeta w^3 rms^2`` (so that ``var x = rms^2``,
    ``var x' = w^2 rms^2``, uncorrelated). Exact discretisation
    ``s[k+1] = Phi s[k] + L n[k]``, ``Phi = expm(A dt)``, ``L L^T = Q_d`` the noise
    covariance by van Loan's matrix exponential, ``n[k]`` standard normal pairs;
    ``x`` is then the sum of three linear recursions with the denominator
    ``det(I - Phi z^-1)`` (``lfilter``): the free response to ``s[0] ~ N(0, diag(rms^2,
    w^2 rms^2))`` and the response to each noise channel. Spectrum (one-sided, per Hz)
    ``G(f) = 8 zeta w^3 rms^2 / ((w^2 - W^2)^2 + (2 zeta w W)^2)``, ``W = 2 pi f``:
    flat below ``bandwidth_hz``, falling at 40 dB/decade above (a resonant peak for
    ``zeta < 1/sqrt(2)``), :func:`turbulence_psd`.

    References
    ----------
    C. F. Van Loan, "Computing integrals involving the matrix exponential", IEEE Trans.
    Automatic Control 23(3), 395-404 (1978), doi:10.1109/TAC.1978.1101743.
    """
    if rms <= 0 or n == 0:
        return np.zeros(n)
    phi, qd = second_order_discretisation(dt_s, rms, bandwidth_hz, damping_ratio)
    w0 = 2.0 * math.pi * bandwidth_hz
    chol = np.linalg.cholesky(qd)
    z = rng.standard_normal((n, 2))
    s0 = (rms * z[0, 0], w0 * rms * z[0, 1])
    a = [1.0, -(phi[0, 0] + phi[1, 1]), phi[0, 0] * phi[1, 1] - phi[0, 1] * phi[1, 0]]
    impulse = np.zeros(n)
    impulse[0] = 1.0
    x = lfilter([s0[0], phi[0, 1] * s0[1] - phi[1, 1] * s0[0]], a, impulse)
    u = np.zeros(n)
    for j in range(2):
        u[:-1] = z[1:, j]
        b = [0.0, chol[0, j], phi[0, 1] * chol[1, j] - phi[1, 1] * chol[0, j]]
        x += lfilter(b, a, u)
    return x


def second_order_discretisation(
    dt_s: float, rms: float, bandwidth_hz: float, damping_ratio: float
) -> tuple[NDArray, NDArray]:
    """``(Phi, Q_d)`` of :func:`second_order_noise` over one step (van Loan)."""
    from scipy.linalg import expm

    w0 = 2.0 * math.pi * bandwidth_hz
    z = damping_ratio
    a = np.array([[0.0, 1.0], [-w0 * w0, -2.0 * z * w0]])
    qc = np.array([[0.0, 0.0], [0.0, 4.0 * z * w0**3 * rms * rms]])
    m = np.zeros((4, 4))
    m[:2, :2] = -a
    m[:2, 2:] = qc
    m[2:, 2:] = a.T
    e = expm(m * dt_s)
    phi = e[2:, 2:].T
    qd = phi @ e[:2, 2:]
    return phi, 0.5 * (qd + qd.T)


def turbulence(rng: np.random.Generator, n: int, dt_s: float, spec: Any) -> NDArray:
    """Turbulence ``Cl`` of a spec's ``effects.turbulence`` section, by its ``shape``.

    ``first_order``: :func:`coloured_noise` (one pole at ``bandwidth_hz``);
    ``second_order``: :func:`second_order_noise` (two poles, natural frequency
    ``bandwidth_hz``, ``damping_ratio``); both of standard deviation ``rms_cl``.
    """
    if spec.shape == "first_order":
        return coloured_noise(rng, n, dt_s, spec.rms_cl, spec.bandwidth_hz)
    return second_order_noise(rng, n, dt_s, spec.rms_cl, spec.bandwidth_hz, spec.damping_ratio)


def turbulence_psd(
    f_hz: ArrayLike, rms: float, bandwidth_hz: float, shape: str, damping_ratio: float = 0.7
) -> NDArray:
    """One-sided power spectral density [1/Hz] of the continuous turbulence process.

    ``first_order``: ``G(f) = 4 w rms^2 / (w^2 + W^2)``; ``second_order``:
    ``G(f) = 8 zeta w^3 rms^2 / ((w^2 - W^2)^2 + (2 zeta w W)^2)``, with
    ``w = 2 pi bandwidth_hz``, ``W = 2 pi f``; each integrates to ``rms^2`` over
    ``f >= 0``. A record sampled every ``dt`` has this spectrum aliased (summed over
    ``f + k/dt``).
    """
    big_w = 2.0 * math.pi * np.asarray(f_hz, dtype=float)
    w0 = 2.0 * math.pi * bandwidth_hz
    if shape == "first_order":
        return 4.0 * w0 * rms**2 / (w0**2 + big_w**2)
    if shape == "second_order":
        z = damping_ratio
        return 8.0 * z * w0**3 * rms**2 / ((w0**2 - big_w**2) ** 2 + (2.0 * z * w0 * big_w) ** 2)
    raise ValueError(f"shape: expected first_order or second_order, found {shape!r}")


def structural_vibration(
    rng: np.random.Generator,
    n: int,
    dt_s: float,
    rms: float,
    frequency_hz: float,
    damping_ratio: float,
) -> NDArray:
    """Narrow-band response of a lightly damped structural mode to white noise.

    Notes
    -----
    AR(2) with poles ``r exp(+/- i omega_d dt)``, ``r = exp(-zeta omega dt)``, scaled
    to ``rms`` by its stationary variance
    ``(1 - a2) / ((1 + a2) ((1 - a2)^2 - a1^2))``; a burn-in of ``5/(zeta omega)``
    is discarded.
    """
    if rms <= 0 or n == 0:
        return np.zeros(n)
    w0 = 2.0 * math.pi * frequency_hz
    r = math.exp(-damping_ratio * w0 * dt_s)
    wd = w0 * math.sqrt(1.0 - damping_ratio**2)
    a1 = 2.0 * r * math.cos(wd * dt_s)
    a2 = -r * r
    var = (1.0 - a2) / ((1.0 + a2) * ((1.0 - a2) ** 2 - a1 * a1))
    burn = int(math.ceil(5.0 / (damping_ratio * w0 * dt_s)))
    w = rng.standard_normal(n + burn)
    y = lfilter([1.0], [1.0, -a1, -a2], w)[burn:]
    return y * (rms / math.sqrt(var))


def spike_train(
    rng: np.random.Generator, n: int, dt_s: float, rate_per_s: float, amplitude: float
) -> tuple[NDArray, NDArray]:
    """Rare single-sample spikes: Poisson count, uniform positions, random sign.

    Returns the additive series and the sorted sample indices of the spikes. Each
    spike's size is ``amplitude`` times a factor uniform in [0.5, 1.5].
    """
    out = np.zeros(n)
    if rate_per_s <= 0 or amplitude <= 0 or n == 0:
        return out, np.zeros(0, dtype=int)
    count = int(rng.poisson(rate_per_s * n * dt_s))
    idx = np.sort(rng.choice(n, size=min(count, n), replace=False))
    size = amplitude * rng.uniform(0.5, 1.5, idx.size) * rng.choice([-1.0, 1.0], idx.size)
    out[idx] = size
    return out, idx


def encoder_reading(
    rng: np.random.Generator, phi_deg: ArrayLike, noise_deg: float, resolution_deg: float
) -> NDArray:
    """Roll encoder: white noise then quantisation to ``resolution_deg`` (if > 0)."""
    phi = np.asarray(phi_deg, dtype=float)
    out = phi + noise_deg * rng.standard_normal(phi.size) if noise_deg > 0 else phi.copy()
    if resolution_deg > 0:
        out = np.round(out / resolution_deg) * resolution_deg
    return out


def white(rng: np.random.Generator, n: int, rms: float) -> NDArray:
    """White Gaussian noise of standard deviation ``rms``."""
    return rms * rng.standard_normal(n) if rms > 0 else np.zeros(n)


def delayed(t_s: ArrayLike, t_fine: ArrayLike, y_fine: ArrayLike, delay_s: float) -> NDArray:
    """``y(t - delay)`` from a finely sampled ``y`` (cubic Hermite on the fine grid).

    Times before the first (after the last) fine sample take the end value.
    """
    t = np.asarray(t_s, dtype=float) - delay_s
    tf = np.asarray(t_fine, dtype=float)
    yf = np.asarray(y_fine, dtype=float)
    if delay_s == 0.0:
        return np.interp(t, tf, yf)
    from scipy.interpolate import CubicSpline

    return CubicSpline(tf, yf)(np.clip(t, tf[0], tf[-1]))
