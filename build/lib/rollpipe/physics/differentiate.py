"""Smoothing differentiators for measured signals on a uniform grid."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import PchipInterpolator
from scipy.signal import butter, savgol_filter, sosfiltfilt, welch


def dominant_frequency(
    x: ArrayLike, dt_s: float, fmin_hz: float | None = None, fmax_hz: float | None = None
) -> float:
    """Frequency of the largest peak of the Welch spectrum of ``x`` [Hz].

    The signal is linearly detrended; segments span about 1/8 of the record (at least
    256 samples) so that low frequencies are resolved; the peak is refined by a
    parabola through the log-spectrum around it. Returns ``nan`` when no peak lies in
    ``[fmin_hz, fmax_hz]``.
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    nperseg = int(min(n, max(256, n // 8)))
    f, pxx = welch(x, fs=1.0 / dt_s, nperseg=nperseg, detrend="linear")
    lo = fmin_hz if fmin_hz is not None else 2.0 * f[1] if f.size > 1 else 0.0
    hi = fmax_hz if fmax_hz is not None else 0.25 / dt_s
    band = (f >= lo) & (f <= hi)
    if not band.any() or not np.any(pxx[band] > 0):
        return float("nan")
    idx = np.flatnonzero(band)
    i = idx[np.argmax(pxx[idx])]
    if 0 < i < f.size - 1 and np.all(pxx[i - 1 : i + 2] > 0):
        ya, yb, yc = np.log(pxx[i - 1 : i + 2])
        denom = ya - 2 * yb + yc
        shift = 0.5 * (ya - yc) / denom if denom < 0 else 0.0
        return float(f[i] + np.clip(shift, -0.5, 0.5) * (f[1] - f[0]))
    return float(f[i])


def savgol_window(
    dt_s: float,
    n_samples: int,
    polyorder: int,
    window_s: float,
) -> int:
    """Odd Savitzky-Golay window length [samples] closest to ``window_s``.

    Clipped to at least ``polyorder + 3`` samples and at most a third of the record.
    """
    shortest = polyorder + 3 + (polyorder + 3 + 1) % 2  # odd, >= polyorder + 3
    # scipy's end handling (mode="interp") breaks once the window passes half the
    # record (measured: 40 deg errors on a smooth 5 deg sinusoid): keep it to a third
    third = n_samples // 3 - (n_samples // 3 + 1) % 2
    longest = min(max(third, shortest), n_samples - (n_samples + 1) % 2)
    length = int(round(window_s / dt_s))
    length += 1 - length % 2  # odd
    return int(min(max(length, shortest), longest))


def savgol_derivatives(
    x: ArrayLike, dt_s: float, window_samples: int, polyorder: int
) -> tuple[NDArray, NDArray, NDArray]:
    """Smoothed signal and its first two time derivatives (Savitzky-Golay).

    Parameters
    ----------
    x : array_like
        Signal on a uniform grid [u].
    dt_s : float
        Sample step [s].
    window_samples : int
        Odd window length [samples].
    polyorder : int
        Local polynomial order (5 keeps harmonics up to ~10x the frequency whose
        period is ~3 windows).

    Returns
    -------
    x_s, dx, d2x : ndarray
        [u], [u/s], [u/s^2].

    Notes
    -----
    A linear, zero-phase (symmetric) filter: applying the same window to another
    signal (the balance moment) keeps the two in step. Ends use a polynomial fit
    to the end window (``mode="interp"``).
    """
    x = np.asarray(x, dtype=float)
    kw = dict(window_length=window_samples, polyorder=polyorder, mode="interp")
    return (
        savgol_filter(x, **kw),
        savgol_filter(x, deriv=1, delta=dt_s, **kw),
        savgol_filter(x, deriv=2, delta=dt_s, **kw),
    )


def butter_derivatives(
    x: ArrayLike, dt_s: float, cutoff_hz: float, order: int = 4
) -> tuple[NDArray, NDArray, NDArray]:
    """Zero-phase Butterworth low-pass, then central differences.

    Returns the filtered signal and its first and second derivatives
    (``numpy.gradient``, second order in the interior).
    """
    x = np.asarray(x, dtype=float)
    nyq = 0.5 / dt_s
    sos = butter(order, min(cutoff_hz / nyq, 0.99), output="sos")
    xs = sosfiltfilt(sos, x)
    dx = np.gradient(xs, dt_s, edge_order=2)
    return xs, dx, np.gradient(dx, dt_s, edge_order=2)


def pchip_derivatives(t_s: ArrayLike, x: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
    """The paper's monotone cubic (PCHIP) derivatives: interpolates the noise.

    Fit for clean signals only (rates 10-75 % wrong at 0.05 deg of encoder noise).
    """
    t = np.asarray(t_s, dtype=float)
    x = np.asarray(x, dtype=float)
    interp = PchipInterpolator(t, x)
    return x.copy(), interp.derivative(1)(t), interp.derivative(2)(t)


_CENTRAL6 = np.array([-1 / 60, 3 / 20, -3 / 4, 0.0, 3 / 4, -3 / 20, 1 / 60])


def central_difference(x: ArrayLike, dt_s: float) -> NDArray:
    """Sixth-order central-difference derivative on a uniform grid [u/s].

    Notes
    -----
    ``x'_i = (-x_{i-3} + 9 x_{i-2} - 45 x_{i-1} + 45 x_{i+1} - 9 x_{i+2} + x_{i+3}) /
    (60 dt)``; its gain error is ``(omega dt)^6 / 140``, below 1e-3 up to a fifth
    of the Nyquist frequency, so differentiating an already low-passed signal this
    way is (to that accuracy) the derivative of the filtered signal: the same linear
    filter then acts on both sides of the rig's equation of motion. The three end
    samples use second-order one-sided differences.
    """
    x = np.asarray(x, dtype=float)
    if x.size < 7:
        return np.gradient(x, dt_s, edge_order=2 if x.size > 2 else 1)
    out = np.empty_like(x)
    out[3:-3] = np.correlate(x, _CENTRAL6, mode="valid") / dt_s
    edge = np.gradient(x, dt_s, edge_order=2)
    out[:3], out[-3:] = edge[:3], edge[-3:]
    return out
