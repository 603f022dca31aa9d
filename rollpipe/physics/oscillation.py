"""Forced oscillation: in-phase/quadrature parts, frequency response, derivatives.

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

Sweeps (many frequencies in one run) are in :mod:`rollpipe.physics.sweep`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rollpipe.physics.stats import andrews_bandwidth, hac_covariance, spectral_covariance

__all__ = [
    "FrequencyResponse",
    "SineProjection",
    "oscillation_derivatives",
    "project_sine",
    "reduced_frequency",
    "sine_frequency_response",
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


# --------------------------------------------------------------------------------------
# Sine runs: least-squares projection at a known frequency
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SineProjection:
    """Least-squares fit ``y = c0 + c1 (t - tm) + a sin(w t) + b cos(w t) + e``.

    Attributes
    ----------
    frequency_hz : float
        Projection frequency [Hz].
    in_phase, quadrature : float
        ``a`` and ``b`` [units of y].
    cov : ndarray, shape (2, 2)
        Covariance of ``(a, b)`` [units of y squared] (HAC, see ``se_method``).
    mean, trend : float
        ``c0`` [y] and ``c1`` [y/s].
    residual_rms : float
        RMS of ``e`` [y].
    bandwidth : float
        Bartlett lag truncation used [samples].
    se_method : str
        How ``cov`` was estimated.
    """

    frequency_hz: float
    in_phase: float
    quadrature: float
    cov: NDArray
    mean: float
    trend: float
    residual_rms: float
    bandwidth: float
    se_method: str

    @property
    def phasor(self) -> complex:
        """Complex phasor ``a + i b`` [y]."""
        return complex(self.in_phase, self.quadrature)

    @property
    def in_phase_se(self) -> float:
        """Standard error of ``a`` [y]."""
        return float(np.sqrt(self.cov[0, 0]))

    @property
    def quadrature_se(self) -> float:
        """Standard error of ``b`` [y]."""
        return float(np.sqrt(self.cov[1, 1]))

    @property
    def amplitude(self) -> float:
        """``sqrt(a^2 + b^2)`` [y]."""
        return float(np.hypot(self.in_phase, self.quadrature))


def project_sine(
    time_s: ArrayLike,
    y: ArrayLike,
    frequency_hz: float,
    *,
    detrend: bool = True,
    se: str = "spectral",
    bandwidth: float | None = None,
    half_width: int = 8,
) -> SineProjection:
    """In-phase and quadrature parts of a signal at a known frequency.

    Parameters
    ----------
    time_s : array_like
        Sample times [s] (need not be uniform).
    y : array_like
        Signal [any unit]; NaNs are dropped.
    frequency_hz : float
        Known forcing frequency [Hz].
    detrend : bool
        Fit a mean and a linear trend together with the sinusoid (default) or a mean
        only.
    se : {"spectral", "hac", "ols"}
        ``"spectral"`` (default): sandwich covariance from the residual periodogram
        smoothed over ``half_width`` lines each side of the forcing line
        (:func:`spectral_covariance`), valid for coloured residuals, needs a uniform grid
        (falls back to ``"hac"`` otherwise); ``"hac"``: Newey-West with Andrews' AR(1)
        bandwidth (too short a bandwidth when white noise rides on coloured noise);
        ``"ols"``: classical, white-noise covariance.
    bandwidth : float, optional
        Override the Newey-West lag truncation [samples] (``se="hac"``).
    half_width : int
        Daniell half-width [lines] for ``se="spectral"``.

    Returns
    -------
    SineProjection

    Notes
    -----
    Ordinary least squares on the regressors ``[1, t - tm, sin(w t), cos(w t)]``,
    ``w = 2 pi f``, ``tm`` the mean time. The fit is exact (to rounding) for a
    noise-free sinusoid plus mean and linear trend at any record length, not only
    over whole cycles.
    """
    t = np.asarray(time_s, dtype=float)
    yy = np.asarray(y, dtype=float)
    ok = np.isfinite(t) & np.isfinite(yy)
    t, yy = t[ok], yy[ok]
    if t.size < 8:
        raise ValueError(f"project_sine needs at least 8 finite samples, got {t.size}")
    w = 2.0 * np.pi * float(frequency_hz)
    cols = [np.sin(w * t), np.cos(w * t), np.ones_like(t)]
    if detrend:
        cols.append(t - t.mean())
    X = np.column_stack(cols)
    coef, *_ = np.linalg.lstsq(X, yy, rcond=None)
    resid = yy - X @ coef
    n, p = X.shape
    if se == "spectral":
        dtv = np.diff(t)
        if np.allclose(dtv, np.median(dtv), rtol=0.01):
            cov = spectral_covariance(X, resid, half_width)
            bw = float(half_width)
            method = f"spectral sandwich (daniell, +-{half_width} lines)"
        else:
            se = "hac"
    if se == "hac":
        bw = andrews_bandwidth(X * resid[:, None]) if bandwidth is None else float(bandwidth)
        cov = hac_covariance(X, resid, bw, small_sample=True, pseudo_inverse=True)
        method = "newey-west (bartlett, andrews ar1 bandwidth)"
    elif se == "ols":
        s2 = float(resid @ resid) / max(n - p, 1)
        cov = s2 * np.linalg.pinv(X.T @ X)
        bw = 0.0
        method = "ols (white residuals)"
    elif se != "spectral":
        raise ValueError(f"se must be 'spectral', 'hac' or 'ols', got {se!r}")
    return SineProjection(
        frequency_hz=float(frequency_hz),
        in_phase=float(coef[0]),
        quadrature=float(coef[1]),
        cov=np.asarray(cov[:2, :2]),
        mean=float(coef[2]),
        trend=float(coef[3]) if detrend else 0.0,
        residual_rms=float(np.sqrt(np.mean(resid**2))),
        bandwidth=float(bw),
        se_method=method,
    )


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
        """In-phase derivative ``Re G`` [per rad]."""
        return self.g.real

    @property
    def dynamic_deriv(self) -> NDArray:
        """Quadrature derivative ``Im G / omega_hat`` [per rad]."""
        return self.g.imag / self.omega_hat

    @property
    def static_se(self) -> NDArray:
        """Standard error of :attr:`static_deriv` [per rad]."""
        return np.sqrt(self.g_cov[:, 0, 0])

    @property
    def dynamic_se(self) -> NDArray:
        """Standard error of :attr:`dynamic_deriv` [per rad]."""
        return np.sqrt(self.g_cov[:, 1, 1]) / np.abs(self.omega_hat)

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


def sine_frequency_response(
    time_s: ArrayLike,
    motion_rad: ArrayLike,
    response: ArrayLike,
    frequency_hz: float,
    *,
    velocity_mps: float,
    length_m: float,
    detrend: bool = True,
    se: str = "spectral",
) -> FrequencyResponse:
    """Transfer function of one sine run at its forcing frequency.

    Parameters
    ----------
    time_s : array_like
        [s].
    motion_rad : array_like
        Measured motion [rad] (its phase is the reference).
    response : array_like
        Response coefficient [-].
    frequency_hz : float
        Forcing frequency [Hz].
    velocity_mps, length_m : float
        ``V`` [m/s] and ``l`` [m] for ``omega_hat``.
    detrend : bool
        Remove mean and linear trend (default).
    se : {"spectral", "hac", "ols"}
        Standard-error method of the response's projection (:func:`project_sine`).

    Returns
    -------
    FrequencyResponse
        One frequency.

    Notes
    -----
    Both signals are projected on ``sin, cos`` at ``w``; ``G = Y / X``. The covariance
    of ``(Re G, Im G)`` propagates the response's (coloured-noise) covariance through the linear map
    ``[Re G, Im G]' = M [a, b]'``, ``M = [[xr, xi], [-xi, xr]] / |X|^2``; the motion's
    own noise is neglected (it is usually far smaller than the balance noise).
    """
    px = project_sine(time_s, motion_rad, frequency_hz, detrend=detrend, se="ols")
    py = project_sine(time_s, response, frequency_hz, detrend=detrend, se=se)
    X, Y = px.phasor, py.phasor
    g = Y / X
    xr, xi = X.real, X.imag
    M = np.array([[xr, xi], [-xi, xr]]) / abs(X) ** 2
    cov = M @ py.cov @ M.T
    return FrequencyResponse(
        frequency_hz=np.array([float(frequency_hz)]),
        omega_hat=np.atleast_1d(reduced_frequency(frequency_hz, velocity_mps, length_m)),
        g=np.array([g]),
        g_cov=cov[None],
        amplitude_rad=np.array([abs(X)]),
        method="sine projection, " + py.se_method,
        info={"bandwidth": py.bandwidth, "residual_rms": py.residual_rms},
    )
