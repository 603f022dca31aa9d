"""Local frequency and amplitude from harmonic fits over sliding windows."""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import ArrayLike, NDArray


def _basis(tau: NDArray, omega: NDArray) -> NDArray:
    """Design matrices [1, tau, cos(w tau), sin(w tau)]: shape (len(omega), len(tau), 4)."""
    wt = omega[:, None] * tau[None, :]
    ones = np.ones_like(wt)
    return np.stack([ones, np.broadcast_to(tau, wt.shape), np.cos(wt), np.sin(wt)], axis=-1)


def sliding_harmonic_fit(
    x: ArrayLike,
    dt_s: float,
    window_samples: int,
    stride_samples: int,
    fmin_hz: float,
    fmax_hz: float,
    grid_ratio: float = 1.01,
) -> tuple[NDArray, NDArray, NDArray]:
    """Fit ``c0 + c1 tau + A sin(omega tau + psi)`` in sliding windows.

    Parameters
    ----------
    x : array_like
        Signal on a uniform grid [u].
    dt_s : float
        Sample step [s].
    window_samples : int
        Window length [samples]; should span at least one period.
    stride_samples : int
        Step between window starts [samples].
    fmin_hz, fmax_hz : float
        Frequency search band [Hz].
    grid_ratio : float
        Ratio between neighbouring trial frequencies of the log-spaced grid.

    Returns
    -------
    t_center_s : ndarray
        Window centre times relative to the first sample [s].
    freq_hz : ndarray
        Local frequency [Hz].
    amp : ndarray
        Local amplitude ``A`` [u].

    Notes
    -----
    Variable projection: for each trial ``omega`` the four linear coefficients are
    the least-squares solution, so the residual sum of squares is
    ``|x|^2 - |Q^T x|^2`` with ``Q`` an orthonormal basis of the window's design
    matrix (one QR per trial frequency, shared by all windows). The best grid point
    is refined by a parabola through the RSS of its neighbours, and the
    amplitude is refitted at the refined frequency. A mean and a linear trend are
    removed with the harmonic so a drifting mean roll does not bias the amplitude.
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    w = int(min(window_samples, n))
    stride = max(1, int(stride_samples))
    starts = np.arange(0, n - w + 1, stride)
    if starts[-1] != n - w:
        starts = np.append(starts, n - w)
    windows = sliding_window_view(x, w)[starts]  # (nw, w)
    tau = (np.arange(w) - 0.5 * (w - 1)) * dt_s
    n_grid = max(3, int(np.ceil(np.log(fmax_hz / fmin_hz) / np.log(grid_ratio))) + 1)
    freqs = np.geomspace(fmin_hz, fmax_hz, n_grid)
    omegas = 2.0 * np.pi * freqs
    energy = np.einsum("ij,ij->i", windows, windows)
    rss = np.empty((starts.size, n_grid))
    basis = _basis(tau, omegas)
    for k in range(n_grid):
        q, _ = np.linalg.qr(basis[k])
        proj = windows @ q
        rss[:, k] = energy - np.einsum("ij,ij->i", proj, proj)
    scale = np.maximum(energy, np.finfo(float).tiny)
    rss = np.maximum(rss, 1e-14 * scale[:, None]) if rss.size else rss
    best = np.argmin(rss, axis=1)
    inner = np.clip(best, 1, n_grid - 2)
    rows = np.arange(starts.size)
    # near its minimum the RSS is quadratic in the frequency offset (the phase error
    # across the window is small at a 1 % grid step): a parabola through it is exact
    ya = rss[rows, inner - 1]
    yb = rss[rows, inner]
    yc = rss[rows, inner + 1]
    denom = ya - 2.0 * yb + yc
    with np.errstate(divide="ignore", invalid="ignore"):
        shift = np.where(denom > 0, 0.5 * (ya - yc) / denom, 0.0)
    shift = np.where(best == inner, np.clip(shift, -1.0, 1.0), 0.0)
    log_f = np.log(freqs[inner]) + shift * np.log(grid_ratio)
    freq = np.exp(log_f)
    # amplitude at the refined frequency, one small least-squares problem per window
    design = _basis(tau, 2.0 * np.pi * freq)  # (nw, w, 4)
    gram = np.einsum("nwi,nwj->nij", design, design)
    rhs = np.einsum("nwi,nw->ni", design, windows)
    coef = np.linalg.solve(gram, rhs[..., None])[..., 0]
    amp = np.hypot(coef[:, 2], coef[:, 3])
    centers = (starts + 0.5 * (w - 1)) * dt_s
    return centers, freq, amp


def local_frequency_amplitude(
    x: ArrayLike,
    dt_s: float,
    window_samples: int,
    stride_samples: int,
    fmin_hz: float,
    fmax_hz: float,
) -> tuple[NDArray, NDArray]:
    """Local frequency [Hz] and amplitude [u] at every sample.

    Harmonic fits over sliding windows (:func:`sliding_harmonic_fit`), evaluated at a
    stride and linearly interpolated to every sample (held constant beyond the first
    and last window centres).
    """
    x = np.asarray(x, dtype=float)
    centers, freq, amp = sliding_harmonic_fit(
        x, dt_s, window_samples, stride_samples, fmin_hz, fmax_hz
    )
    t = np.arange(x.size) * dt_s
    return np.interp(t, centers, freq), np.interp(t, centers, amp)
