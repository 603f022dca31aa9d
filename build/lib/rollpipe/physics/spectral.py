"""Damping and stiffness of a turbulence-driven roll from its spectrum (model-free).

A stable free-to-roll run moves because turbulence drives it. Near its resonance the
rig is a second-order system, ``I phi'' + c phi' + k phi = forcing``, and with a
forcing spectrum flat across the resonance the roll angle's power spectral density is

    S(w) = A / ((w_n^2 - w^2)^2 + (2 zeta w_n w)^2)

:func:`resonance_fit` fits ``(A, w_n, zeta)`` to the Welch PSD in log space;
:func:`rig_totals` turns ``w_n`` and ``zeta`` into the path totals of the roll model:
``K = I w_n^2 / (qbar S b)`` and ``damping_total = -2 zeta w_n I / (qbar S b (b/2V))``
(what the bearing dissipates is included: it is the motion's total damping).

Why: an equation-error fit of the balance moment biases the damping on exactly these
runs (the turbulence is in the balance and drove the rate), and a deterministic replay
cannot arbitrate (it cannot reproduce the forcing); the spectrum does not need either.
Measured on the simulated stable runs (tests/physics/test_spectral.py): damping within
10 % on the 45 s sample run, 20-35 % low on 20 s runs (fewer spectral averages, and the
turbulence's 8 Hz roll-off is not flat across a broad resonance).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares
from scipy.signal import welch


@dataclass(frozen=True)
class Resonance:
    """A fitted second-order resonance of the roll angle's spectrum."""

    frequency_hz: float  #: undamped natural frequency w_n / 2 pi
    zeta: float  #: damping ratio
    zeta_se: float  #: its standard error from the log-PSD fit
    n_segments: int  #: Welch segments averaged
    log_amplitude: float = 0.0  #: log A of the fitted spectrum [rad^2 s^-3]

    def psd(self, frequency_hz: NDArray[np.float64]) -> NDArray[np.float64]:
        """The fitted spectrum at ``frequency_hz`` [rad^2/Hz]."""
        w = 2.0 * math.pi * np.asarray(frequency_hz, dtype=float)
        wn = 2.0 * math.pi * self.frequency_hz
        return np.exp(self.log_amplitude) / ((wn**2 - w**2) ** 2 + (2 * self.zeta * wn * w) ** 2)


def welch_psd(
    t: NDArray[np.float64], phi: NDArray[np.float64], segment_s: float = 8.0
) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """Welch PSD of ``phi`` (segments of ``segment_s``, at most a quarter of the record)."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(phi, dtype=float)
    dt = float(np.median(np.diff(t)))
    seg = int(round(min(segment_s, 0.25 * float(t[-1] - t[0])) / dt))
    if seg < 16:
        return None
    f, psd = welch(x - x.mean(), fs=1.0 / dt, nperseg=seg)
    return f, psd


def resonance_fit(
    t: NDArray[np.float64],
    phi: NDArray[np.float64],
    f_lo: float = 0.2,
    f_hi: float = 8.0,
    segment_s: float = 8.0,
) -> Resonance | None:
    """Fit the resonance of ``phi`` (rad) over ``[f_lo, f_hi]`` Hz; None if it cannot.

    Welch segments of ``segment_s`` (at most a quarter of the record), Hann window,
    half overlap; the fit weights every frequency line equally in log power (the Welch
    estimate's log has a constant variance).
    """
    spectrum = welch_psd(t, phi, segment_s)
    if spectrum is None:
        return None
    f, psd = spectrum
    x = np.asarray(phi, dtype=float)
    dt = float(np.median(np.diff(np.asarray(t, dtype=float))))
    seg = int(round(min(segment_s, 0.25 * float(t[-1] - t[0])) / dt))
    band = (f >= f_lo) & (f <= f_hi) & (psd > 0)
    if band.sum() < 6:
        return None
    w = 2.0 * math.pi * f[band]
    y = np.log(psd[band])
    peak = int(np.argmax(psd[band]))

    def resid(q: NDArray[np.float64]) -> NDArray[np.float64]:
        log_a, wn, z = q
        return log_a - np.log((wn**2 - w**2) ** 2 + (2.0 * z * wn * w) ** 2) - y

    wn0 = float(w[peak])
    q0 = np.array([float(y[peak]) + math.log((2 * 0.3 * wn0**2) ** 2), wn0, 0.3])
    sol = least_squares(
        resid, q0, bounds=([-np.inf, float(w[0]), 0.005], [np.inf, float(w[-1]), 5.0])
    )
    if not sol.success:
        return None
    dof = max(band.sum() - 3, 1)
    s2 = float(sol.fun @ sol.fun) / dof
    try:
        cov = np.linalg.inv(sol.jac.T @ sol.jac) * s2
        zeta_se = float(math.sqrt(max(cov[2, 2], 0.0)))
    except np.linalg.LinAlgError:
        zeta_se = math.nan
    n_seg = max(1, int((x.size - seg) // (seg // 2)) + 1)
    return Resonance(
        float(sol.x[1] / (2 * math.pi)), float(sol.x[2]), zeta_se, n_seg, float(sol.x[0])
    )


def rig_totals(res: Resonance, meta: dict) -> dict[str, float]:
    """``stiffness_k`` and ``damping_total`` (per p_hat) of a resonance on the rig."""
    wn = 2.0 * math.pi * res.frequency_hz
    ixx = float(meta["ixx_kgm2"])
    qsb = float(meta["qbar_pa"]) * float(meta["area_m2"]) * float(meta["span_m"])
    b2v = float(meta["span_m"]) / (2.0 * float(meta["velocity_mps"]))
    scale = ixx / (qsb * b2v)
    return {
        "stiffness_k": ixx * wn**2 / qsb,
        "damping_total": -2.0 * res.zeta * wn * scale,
        "damping_total_se": 2.0 * res.zeta_se * wn * scale,
    }
