"""Sine runs: least-squares projection at a known frequency, and the frequency response.

A forced sine run is projected on ``sin, cos`` at its forcing frequency (with a mean
and a linear trend); the transfer function is the response phasor over the motion
phasor (conventions in :mod:`rollpipe.physics.oscillation`: phasor ``a + i b`` of
``a sin(w t) + b cos(w t)``, the paper's Eqs. 6-7). Standard errors allow for coloured
noise (:func:`~rollpipe.physics.stats.spectral_covariance`,
:func:`~rollpipe.physics.stats.hac_covariance`). Pure functions on arrays (no I/O).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rollpipe.physics.oscillation import FrequencyResponse, reduced_frequency
from rollpipe.physics.stats import andrews_bandwidth, hac_covariance, spectral_covariance

__all__ = [
    "SineProjection",
    "project_sine",
    "sine_frequency_response",
]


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
