"""Forced oscillation: reduced frequency, derivatives, the frequency response.

Pure functions on arrays (no I/O). Conventions used throughout:

- The motion ``x(t)`` (e.g. ``alpha`` or ``beta``) is in [rad], the response ``y(t)``
  (a coefficient) is dimensionless.
- A sinusoid ``a sin(w t) + b cos(w t)`` has the complex phasor ``a + i b``, so that
  ``y = Im[(a + i b) exp(i w t)]``. The transfer function at ``w`` is the ratio of the
  response phasor to the motion phasor, ``G = Y / X``.
- With the motion referenced to ``x0 sin(w t)`` the response is
  ``A sin(w t) + B cos(w t)`` (the paper's Eq. 6), ``A = Re(G) x0`` is the in-phase
  part, ``B = Im(G) x0`` the quadrature part, and (the paper's Eq. 7)
  ``static = A / x0 = Re G`` and ``dynamic = B / (x0 omega_hat) = Im G / omega_hat``.
  For ``G(s) = C_x + C_xdot s`` with ``s = i omega_hat`` this returns ``C_x`` and
  ``C_xdot`` exactly.
- Reduced frequency ``omega_hat = omega l / (2 V)`` with ``l`` the reference length of
  the nondimensional rate (``span_m`` in the run format).

Here: :func:`reduced_frequency`, :func:`oscillation_derivatives` (Eq. 7) and the
:class:`FrequencyResponse` table. Sine runs (least-squares projection at the forcing
frequency) are in :mod:`rollpipe.physics.sine`, sweeps (many frequencies in one run) in
:mod:`rollpipe.physics.sweep`; the coloured-noise covariances in
:mod:`rollpipe.physics.stats`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "FrequencyResponse",
    "oscillation_derivatives",
    "reduced_frequency",
]


def reduced_frequency(
    frequency_hz: ArrayLike, velocity_mps: float, length_m: float
) -> NDArray | float:
    """Reduced (nondimensional) frequency of an oscillation.

    Parameters
    ----------
    frequency_hz : array_like
        Oscillation frequency [Hz].
    velocity_mps : float
        Free-stream speed ``V`` [m/s].
    length_m : float
        Reference length ``l`` of the nondimensional rates [m] (span ``b`` for roll and
        sideslip, the run format's ``span_m``).

    Returns
    -------
    omega_hat : ndarray or float
        ``omega l / (2 V)`` [-].

    Notes
    -----
    ``omega_hat = 2 pi f l / (2 V)`` (the paper's ``Omega = omega b / 2U``).
    """
    if velocity_mps <= 0 or length_m <= 0:
        raise ValueError(
            f"velocity_mps and length_m must be > 0, got {velocity_mps!r} and {length_m!r}"
        )
    out = 2.0 * np.pi * np.asarray(frequency_hz, dtype=float) * length_m / (2.0 * velocity_mps)
    return float(out) if out.ndim == 0 else out


def oscillation_derivatives(
    g: ArrayLike, omega_hat: ArrayLike, g_cov: ArrayLike | None = None
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Static and dynamic derivatives from the transfer function at ``omega_hat``.

    Parameters
    ----------
    g : array_like of complex
        ``G = Y / X`` [y per rad], response phasor over motion phasor.
    omega_hat : array_like
        Reduced frequency [-].
    g_cov : array_like, shape (..., 2, 2), optional
        Covariance of ``(Re G, Im G)``.

    Returns
    -------
    static, dynamic, static_se, dynamic_se : ndarray
        ``Re G`` and ``Im G / omega_hat`` [per rad] and their standard errors (NaN
        without ``g_cov``).

    Notes
    -----
    The paper's Eq. 7: ``C_x,omega = A / x0`` and ``C_xdot,omega = B / (x0 omega_hat)``
    with ``A + i B = G x0``.
    """
    gg = np.asarray(g, dtype=complex)
    om = np.asarray(omega_hat, dtype=float)
    static = gg.real
    dynamic = gg.imag / om
    if g_cov is None:
        nan = np.full(np.broadcast(gg, om).shape, np.nan)
        return static, dynamic, nan, nan.copy()
    c = np.asarray(g_cov, dtype=float)
    return static, dynamic, np.sqrt(c[..., 0, 0]), np.sqrt(c[..., 1, 1]) / np.abs(om)


@dataclass
class FrequencyResponse:
    """Measured frequency response of a response coefficient to a motion.

    All arrays have one entry per analysed frequency.

    Attributes
    ----------
    frequency_hz : ndarray
        [Hz].
    omega_hat : ndarray
        Reduced frequency ``omega l / 2V`` [-].
    g : ndarray of complex
        ``Y / X`` [per rad].
    g_cov : ndarray, shape (n, 2, 2)
        Covariance of ``(Re G, Im G)`` [per rad squared].
    amplitude_rad : ndarray
        Motion amplitude at each frequency [rad].
    method : str
        How ``g`` and ``g_cov`` were obtained.
    """

    frequency_hz: NDArray
    omega_hat: NDArray
    g: NDArray
    g_cov: NDArray
    amplitude_rad: NDArray
    method: str = ""
    info: dict = field(default_factory=dict)

    @property
    def static_deriv(self) -> NDArray:
        """In-phase derivative ``Re G`` [per rad] (:func:`oscillation_derivatives`)."""
        return oscillation_derivatives(self.g, self.omega_hat)[0]

    @property
    def dynamic_deriv(self) -> NDArray:
        """Quadrature derivative ``Im G / omega_hat`` [per rad]."""
        return oscillation_derivatives(self.g, self.omega_hat)[1]

    @property
    def static_se(self) -> NDArray:
        """Standard error of :attr:`static_deriv` [per rad]."""
        return oscillation_derivatives(self.g, self.omega_hat, self.g_cov)[2]

    @property
    def dynamic_se(self) -> NDArray:
        """Standard error of :attr:`dynamic_deriv` [per rad]."""
        return oscillation_derivatives(self.g, self.omega_hat, self.g_cov)[3]

    @property
    def in_phase(self) -> NDArray:
        """Response in phase with the motion, ``Re(G) x0`` [y]."""
        return self.g.real * self.amplitude_rad

    @property
    def quadrature(self) -> NDArray:
        """Response in quadrature (leading by 90 deg), ``Im(G) x0`` [y]."""
        return self.g.imag * self.amplitude_rad

    def columns(self) -> dict[str, NDArray]:
        """Columns of the series artifact (OUTPUT_FORMAT.md) that this holds."""
        return {
            "frequency_hz": self.frequency_hz,
            "omega_hat": self.omega_hat,
            "in_phase": self.in_phase,
            "quadrature": self.quadrature,
            "static_deriv": self.static_deriv,
            "dynamic_deriv": self.dynamic_deriv,
            "static_se": self.static_se,
            "dynamic_se": self.dynamic_se,
        }

    @classmethod
    def concatenate(cls, parts: list[FrequencyResponse]) -> FrequencyResponse:
        """Join responses (e.g. the sine runs of one series), sorted by frequency."""
        f = np.concatenate([p.frequency_hz for p in parts])
        order = np.argsort(f)
        return cls(
            frequency_hz=f[order],
            omega_hat=np.concatenate([p.omega_hat for p in parts])[order],
            g=np.concatenate([p.g for p in parts])[order],
            g_cov=np.concatenate([p.g_cov for p in parts])[order],
            amplitude_rad=np.concatenate([p.amplitude_rad for p in parts])[order],
            method="; ".join(sorted({p.method for p in parts})),
        )
