"""Is the roll motion a deterministic cycle or the response to random forcing?

``auto`` (issue 12) keeps least squares "where the motion is deterministic and ml
agrees". Equation error is consistent where the regressors are known and the equation
error is small against the motion (a limit cycle of several degrees); where turbulence
drives the motion the turbulent moment has pushed the rate and least squares' damping is
biased (DOMAIN.md, "Turbulence-driven runs"). This module tells the two apart from the
roll angle alone, before any model is fitted.

The statistic: the envelope of the roll angle band-passed around its dominant frequency
``f0`` (0.5-1.5 f0, the analytic signal's modulus), after the first ``skip_s`` seconds
(the release), and its coefficient of variation ``cv = std / mean``. A limit cycle with
additive turbulence has a nearly constant envelope (cv ~0.1 at the rig's turbulence). The
response of a linear system to Gaussian forcing is Gaussian; narrowband, its envelope is
Rayleigh, whose cv is ``sqrt(4 / pi - 1) = 0.523`` whatever the damping (a lightly damped
response has a slower envelope, not a steadier one, so a finite record reads somewhat
lower). Intermittent motion (drops, roll-off) reads higher.

The test: the same cv of phase-randomised surrogates of the band (Theiler et al., Physica
D 58, 1992: the record's periodogram kept, its phases drawn uniformly: a Gaussian process
with the record's spectrum, so with its envelope time scale and record length). ``p`` is
the rank of the record's cv among theirs; the motion is called deterministic where ``p <=
alpha`` and ``cv <= max_cv``. The first condition makes the call's false-positive rate on
a Gaussian (driven, linear) run at most ``alpha`` whatever its damping and length; the
second keeps it away from what is merely less random than Gaussian (a half-way cv is
still mostly forcing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

#: a Rayleigh envelope's coefficient of variation: sqrt(4/pi - 1)
RAYLEIGH_CV = math.sqrt(4.0 / math.pi - 1.0)


@dataclass(frozen=True)
class Determinism:
    """The envelope test of one record."""

    cv: float  #: the band envelope's coefficient of variation (nan: too short)
    p: float  #: its rank among the surrogates' (small: steadier than Gaussian)
    f0_hz: float  #: the dominant frequency the band is centred on
    deterministic: bool  #: p <= alpha and cv <= max_cv

    def scalars(self, prefix: str = "fuzzy_motion") -> dict[str, float | bool]:
        return {
            f"{prefix}_envelope_cv": self.cv,
            f"{prefix}_envelope_p": self.p,
            f"{prefix}_f0_hz": self.f0_hz,
            f"{prefix}_deterministic": self.deterministic,
        }


def _band_envelope(spec: NDArray, mask: NDArray, n: int, trim: int) -> NDArray:
    """Envelopes (rows) of the analytic signals whose positive-frequency spectra are
    ``spec`` (rows) restricted to ``mask``; ``trim`` samples dropped at each end."""
    full = np.zeros(spec.shape[:-1] + (n,), dtype=complex)
    full[..., : spec.shape[-1]] = np.where(mask, 2.0 * spec, 0.0)
    env = np.abs(np.fft.ifft(full, axis=-1))
    return env[..., trim : n - trim] if trim else env


def _cv(env: NDArray) -> NDArray:
    return env.std(axis=-1) / env.mean(axis=-1)


def envelope_test(
    t_s: NDArray,
    phi: NDArray,
    skip_s: float = 5.0,
    alpha: float = 0.01,
    max_cv: float = 0.25,
    n_surrogates: int = 199,
    f_max_hz: float = 5.0,
    seed: int = 0,
) -> Determinism:
    """The envelope test of the roll angle ``phi`` sampled at ``t_s`` (module doc).

    ``f0`` is the periodogram's peak between two cycles per record and ``f_max_hz``; the
    envelope drops two periods of ``f0`` at each end (the FFT's wrap-around). Records
    with fewer than ten cycles of ``f0`` after ``skip_s`` read ``cv`` nan, not
    deterministic."""
    t = np.asarray(t_s, dtype=float)
    x = np.asarray(phi, dtype=float)
    nan = Determinism(math.nan, math.nan, math.nan, False)
    if len(t) < 64:
        return nan
    keep = t >= t[0] + skip_s
    t, x = t[keep], x[keep]
    n = len(x)
    if n < 64:
        return nan
    dt = float(np.median(np.diff(t)))
    x = x - np.polyval(np.polyfit(t - t[0], x, 1), t - t[0])
    spec = np.fft.rfft(x)
    f = np.fft.rfftfreq(n, dt)
    span = n * dt
    search = (f >= 2.0 / span) & (f <= f_max_hz)
    if not search.any():
        return nan
    f0 = float(f[search][np.argmax(np.abs(spec[search]))])
    if f0 * span < 10.0:
        return Determinism(math.nan, math.nan, f0, False)
    mask = (f >= 0.5 * f0) & (f <= 1.5 * f0)
    trim = int(round(2.0 / (f0 * dt)))
    cv = float(_cv(_band_envelope(spec, mask, n, trim)))
    rng = np.random.default_rng(seed)
    phases = np.exp(2j * np.pi * rng.random((n_surrogates, len(f))))
    cvs = _cv(_band_envelope(np.abs(spec) * phases, mask, n, trim))
    p = float((1 + np.count_nonzero(cvs <= cv)) / (n_surrogates + 1))
    return Determinism(cv, p, f0, bool(p <= alpha and cv <= max_cv))
