"""Forced oscillation by sweep: the frequency response on the excited lines.

A multi-sine or Schroeder sweep excites many frequencies in one run. The frequency
response is taken on the excited lines by a direct finite Fourier integral (no FFT
grid), with local-polynomial standard errors; the band comes from the metadata or is
found from the motion's spectrum. Conventions (phasors, static and dynamic
derivatives) as in :mod:`rollpipe.physics.oscillation`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rollpipe.physics.oscillation import FrequencyResponse, reduced_frequency

__all__ = ["excited_lines", "fourier_integral", "sweep_frequency_response"]


def fourier_integral(time_s: ArrayLike, x: ArrayLike, frequency_hz: ArrayLike) -> NDArray:
    """Finite Fourier integral at arbitrary frequencies (direct summation).

    Parameters
    ----------
    time_s : array_like
        [s], increasing.
    x : array_like
        Signal [any unit].
    frequency_hz : array_like
        Frequencies [Hz].

    Returns
    -------
    X : ndarray of complex
        ``sum_k x_k exp(-i w t_k) dt_k`` [unit s], with ``dt_k`` the trapezoid weights
        of the (possibly non-uniform) grid.

    Notes
    -----
    ``X(w) ~ integral x(t) exp(-i w t) dt``. For a uniform record of ``N`` samples and a
    frequency on the grid ``k / (N dt)`` this is ``dt`` times the DFT line ``k``.
    A uniform grid uses rectangle weights (equal to the DFT), a non-uniform one the
    trapezoid rule.
    """
    t = np.asarray(time_s, dtype=float)
    xx = np.asarray(x, dtype=float)
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    dt = np.diff(t)
    if np.allclose(dt, np.median(dt), rtol=0.01):
        wts = np.full(t.size, np.median(dt))
    else:
        wts = np.empty(t.size)
        wts[0] = dt[0] / 2
        wts[-1] = dt[-1] / 2
        wts[1:-1] = (dt[:-1] + dt[1:]) / 2
    out = np.empty(f.size, dtype=complex)
    # chunk to bound memory: (chunk x n) complex
    step = max(1, int(4e6 // max(t.size, 1)))
    for i in range(0, f.size, step):
        ph = np.exp(-2j * np.pi * np.outer(f[i : i + step], t))
        out[i : i + step] = ph @ (xx * wts)
    return out


def excited_lines(
    time_s: ArrayLike,
    x: ArrayLike,
    band_hz: tuple[float, float] | None = None,
    rel_threshold: float = 0.01,
) -> NDArray:
    """Frequencies of the lines excited by a multi-sine / sweep input.

    Parameters
    ----------
    time_s : array_like
        [s], uniform (within 1 %).
    x : array_like
        Motion [any unit].
    band_hz : (float, float), optional
        Search band [Hz]; default all lines above 0.
    rel_threshold : float
        A line is excited when its power exceeds ``rel_threshold`` times the strongest
        line's power in the band (default 1 %, i.e. 10 % in amplitude).

    Returns
    -------
    frequency_hz : ndarray
        Excited frequencies on the record's grid ``k / (N dt)`` [Hz].

    Notes
    -----
    A periodic multi-sine (Schroeder sweep) analysed over whole periods puts its power
    on exact DFT lines, leakage-free; a chirp or a record of non-integer periods
    spreads it, and every line above the threshold in the band is kept.
    """
    t = np.asarray(time_s, dtype=float)
    xx = np.asarray(x, dtype=float)
    n = t.size
    dt = float(np.median(np.diff(t)))
    xx = xx - xx.mean()  # no linear detrend: a fitted ramp would leak into every line
    P = np.abs(np.fft.rfft(xx)) ** 2
    f = np.fft.rfftfreq(n, dt)
    lo, hi = band_hz if band_hz is not None else (f[1], f[-1])
    inband = (f > 0) & (f >= lo * (1 - 1e-9)) & (f <= hi * (1 + 1e-9))
    if not np.any(inband):
        raise ValueError(f"no frequency line of the record lies in band {band_hz!r} Hz")
    Pb = P[inband]
    return f[inband][Pb > rel_threshold * float(Pb.max())]


def sweep_frequency_response(
    time_s: ArrayLike,
    motion_rad: ArrayLike,
    response: ArrayLike,
    *,
    velocity_mps: float,
    length_m: float,
    frequency_hz: ArrayLike | None = None,
    band_hz: tuple[float, float] | None = None,
    half_window: int = 3,
    detrend: str = "mean",
) -> FrequencyResponse:
    """Frequency response of a sweep / multi-sine run at its excited frequencies.

    Parameters
    ----------
    time_s : array_like
        [s], uniform (resample first otherwise).
    motion_rad : array_like
        Motion [rad].
    response : array_like
        Response coefficient [-].
    velocity_mps, length_m : float
        ``V`` [m/s] and ``l`` [m].
    frequency_hz : array_like, optional
        Analysis frequencies [Hz]; default the excited lines of the motion in
        ``band_hz`` (:func:`excited_lines`).
    band_hz : (float, float), optional
        Band [Hz] (metadata ``frequency_band_hz``).
    half_window : int
        Half-width ``R`` [lines] of the local-polynomial window used for the noise
        variance (standard errors).
    detrend : {"mean", "linear", "none"}
        What to remove from both signals before transforming. ``"mean"`` (default)
        keeps a periodic multi-sine analysed over whole periods leakage-free;
        ``"linear"`` also removes a fitted ramp (for drifting records), at the cost of
        leaking that ramp into every line.

    Returns
    -------
    FrequencyResponse

    Notes
    -----
    ``G(w) = Y(w) / X(w)`` with ``X, Y`` the finite Fourier integrals
    (:func:`fourier_integral`) at the analysis frequencies.

    Standard errors by a local polynomial method (Pintelon & Schoukens): on the record's
    DFT grid, over the ``2R+1`` lines around each analysis line,
    ``Y_j = (g0 + g1 d_j) X_j + (t0 + t1 d_j) + E_j`` (``d_j`` the line offset; the
    ``t`` terms absorb leakage / transients) is solved by complex least squares. The
    residuals give the local noise variance ``s2`` of ``Y`` (coloured noise allowed:
    ``s2`` follows the noise spectrum), and ``var(Re G) = var(Im G) = s2 / (2 |X|^2)``.
    """
    t = np.asarray(time_s, dtype=float)
    x = np.asarray(motion_rad, dtype=float)
    y = np.asarray(response, dtype=float)
    ok = np.isfinite(t) & np.isfinite(x) & np.isfinite(y)
    t, x, y = t[ok], x[ok], y[ok]
    dtv = np.diff(t)
    dt = float(np.median(dtv))
    if not np.allclose(dtv, dt, rtol=0.01):
        raise ValueError("sweep_frequency_response needs a uniform time grid; resample first")
    if detrend == "linear":
        x = x - np.polyval(np.polyfit(t, x, 1), t)
        y = y - np.polyval(np.polyfit(t, y, 1), t)
    elif detrend == "mean":
        x = x - x.mean()
        y = y - y.mean()
    elif detrend != "none":
        raise ValueError(f"detrend must be 'mean', 'linear' or 'none', got {detrend!r}")
    if frequency_hz is None:
        fa = excited_lines(t, x, band_hz)
    else:
        fa = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    X = fourier_integral(t, x, fa)
    Y = fourier_integral(t, y, fa)
    g = Y / X

    # local-polynomial noise estimate on the DFT grid
    n = t.size
    Xd = np.fft.rfft(x) * dt
    Yd = np.fft.rfft(y) * dt
    fd = np.fft.rfftfreq(n, dt)
    df = fd[1]
    R = int(half_window)
    s2 = np.empty(fa.size)
    for i, fi in enumerate(fa):
        k = int(round(fi / df))
        lo = max(1, k - R)
        hi = min(fd.size - 1, k + R)
        if hi - lo + 1 < 2 * R + 1:  # shift the window inside the grid
            if lo == 1:
                hi = min(fd.size - 1, lo + 2 * R)
            else:
                lo = max(1, hi - 2 * R)
        j = np.arange(lo, hi + 1)
        d = (j - k).astype(float)
        A = np.column_stack([Xd[j], d * Xd[j], np.ones_like(d), d])
        coef, *_ = np.linalg.lstsq(A, Yd[j], rcond=None)
        e = Yd[j] - A @ coef
        dof = max(j.size - A.shape[1], 1)
        s2[i] = float(np.sum(np.abs(e) ** 2)) / dof
    var = s2 / (2.0 * np.abs(X) ** 2)
    cov = np.zeros((fa.size, 2, 2))
    cov[:, 0, 0] = var
    cov[:, 1, 1] = var
    # motion amplitude at the line: |X| -> amplitude of the sinusoid (2|X| / T_record)
    amp = 2.0 * np.abs(X) / (n * dt)
    return FrequencyResponse(
        frequency_hz=fa,
        omega_hat=np.asarray(reduced_frequency(fa, velocity_mps, length_m), dtype=float),
        g=g,
        g_cov=cov,
        amplitude_rad=amp,
        method=f"fourier integral; local polynomial noise (R={R})",
        info={"record_s": n * dt},
    )
