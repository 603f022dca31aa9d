"""Ground truth of a simulated free-to-roll run: totals along the path, wells, events.

Definitions (docs/SIMULATOR.md):

- ``dcl_dphi_total = dCl_aero/dphi`` along the rig's path: phi varied with alpha and
  beta following the kinematics at fixed theta, the rates ``p``, ``alphadot``,
  ``betadot`` and any internal (lag) state held at their instantaneous values
  (central difference, step 1e-4 rad). ``K = -dcl_dphi_total`` (positive restoring).
- ``damping_total = dCl_aero/dp_hat`` along the path: ``p`` varied with
  ``alphadot = (dalpha/dphi) p`` and ``betadot = (dbeta/dphi) p`` following it, phi
  and internal states fixed; equals ``Clp + Clbetadot dbeta/dphi +
  Clalphadot dalpha/dphi`` of a derivative model.
- For lag models also the quasi-steady stiffness (internal states at their
  steady values, i.e. the static curve's slope).

Turbulence and measurement noise are not part of ``Cl_aero``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rollpipe.physics import motion
from rollpipe.physics.kinematics import ftr_alpha_beta, ftr_path_slopes, ftr_rates

D_PHI = 1e-4
D_P_HAT = 1e-4


def _cl(model: Any, phi, p, alpha, beta, alphadot, betadot, x) -> NDArray:  # noqa: ANN001
    cl, _ = model(phi, p, alpha, beta, alphadot, betadot, 0.0, x)
    return np.asarray(cl, dtype=float) * np.ones_like(np.asarray(phi, dtype=float))


def path_totals(
    model: Any, theta_rad: float, b_over_2v: float, phi: NDArray, p: NDArray, x: NDArray
) -> dict[str, NDArray]:
    """``dcl_dphi_total``, ``damping_total`` (and quasi-steady stiffness) per sample."""
    phi = np.asarray(phi, dtype=float)
    p = np.asarray(p, dtype=float)
    xs = tuple(np.asarray(x, dtype=float)[:, i] for i in range(model.n_states))
    alphadot, betadot = ftr_rates(phi, theta_rad, p)

    def cl_at(ph: NDArray, pk: NDArray, ad: NDArray, bd: NDArray, xk: tuple) -> NDArray:
        a, b = ftr_alpha_beta(ph, theta_rad)
        return _cl(model, ph, pk, a, b, ad, bd, xk)

    up = cl_at(phi + D_PHI, p, alphadot, betadot, xs)
    dn = cl_at(phi - D_PHI, p, alphadot, betadot, xs)
    out = {"dcl_dphi_total": (up - dn) / (2 * D_PHI)}
    dadphi, dbdphi = ftr_path_slopes(phi, theta_rad)
    dp = D_P_HAT / b_over_2v
    up = cl_at(phi, p + dp, dadphi * (p + dp), dbdphi * (p + dp), xs)
    dn = cl_at(phi, p - dp, dadphi * (p - dp), dbdphi * (p - dp), xs)
    out["damping_total"] = (up - dn) / (2 * D_P_HAT)
    if model.n_states:
        out["dcl_dphi_quasi_steady"] = (
            static_cl(model, theta_rad, phi + D_PHI) - static_cl(model, theta_rad, phi - D_PHI)
        ) / (2 * D_PHI)
    return out


def static_cl(model: Any, theta_rad: float, phi: NDArray) -> NDArray:
    """Aerodynamic ``Cl`` at rest along the path (internal states at steady state)."""
    phi = np.asarray(phi, dtype=float)
    a, b = ftr_alpha_beta(phi, theta_rad)
    zero = np.zeros_like(phi)
    xs = model.steady_states(phi, a, b) if model.n_states else ()
    return _cl(model, phi, zero, a, b, zero, zero, xs)


def equilibria(model: Any, theta_rad: float, limit_rad: float) -> list[dict[str, Any]]:
    """Static equilibria along the path in ``[-limit, limit]``: roll angle, K, stable."""
    grid = np.linspace(-limit_rad, limit_rad, 7200)  # even: phi = 0 is not a node
    cl = static_cl(model, theta_rad, grid)
    out = []
    sign = np.sign(cl)
    idx = np.flatnonzero(sign[:-1] * sign[1:] < 0)
    for i in idx:
        lo, hi = grid[i], grid[i + 1]
        for _ in range(50):  # bisection on the static curve
            mid = 0.5 * (lo + hi)
            if np.sign(static_cl(model, theta_rad, np.array([mid]))[0]) == sign[i]:
                lo = mid
            else:
                hi = mid
        root = 0.5 * (lo + hi)
        slope = (
            static_cl(model, theta_rad, np.array([root + D_PHI]))[0]
            - static_cl(model, theta_rad, np.array([root - D_PHI]))[0]
        ) / (2 * D_PHI)
        out.append({"phi_deg": math.degrees(root), "stiffness_k": -slope, "stable": slope < 0})
    return out


def well_events(
    t: NDArray, phi: NDArray, wells_rad: list[float], barriers_rad: list[float]
) -> list[dict[str, float]]:
    """Well-to-well transitions of the true motion (:func:`rollpipe.physics.motion.well_events`).

    A transition into well ``j`` is committed when phi comes within half the
    barrier-to-well distance of ``w_j``; its time is the (interpolated) last barrier
    crossing before that; ``peak_phi_deg`` is the largest excursion after it.
    """
    events = []
    for d in motion.well_events(t, phi, np.asarray(wells_rad), np.asarray(barriers_rad)):
        e = {
            "t_s": round(d.t_s, 4),
            "from_phi_deg": round(math.degrees(d.from_level), 3),
            "to_phi_deg": round(math.degrees(d.to_level), 3),
        }
        if math.isfinite(d.peak):
            e["peak_phi_deg"] = round(math.degrees(d.peak), 3)
        events.append(e)
    return events


def motion_summary(t: NDArray, phi: NDArray) -> dict[str, float]:
    """Mean, oscillation amplitude and dominant frequency of the true roll angle.

    Amplitude: median half peak-to-valley of successive extrema over the second
    half of the run; frequency: the largest FFT bin of the detrended second half.
    """
    half = phi.size // 2
    seg = np.degrees(phi[half:])
    dt = float(t[1] - t[0])
    d = np.diff(seg)
    ext = np.flatnonzero(np.sign(d[:-1]) * np.sign(d[1:]) < 0) + 1
    if ext.size >= 2:
        swings = np.abs(np.diff(seg[ext])) / 2
        amp = float(np.median(swings))
    else:
        amp = 0.0
    spec = np.abs(np.fft.rfft((seg - seg.mean()) * np.hanning(seg.size)))
    freqs = np.fft.rfftfreq(seg.size, dt)
    f_dom = float(freqs[1 + int(np.argmax(spec[1:]))]) if seg.size > 4 else 0.0
    return {
        "phi_mean_deg": float(np.degrees(phi).mean()),
        "phi_mean_second_half_deg": float(seg.mean()),
        "phi_std_deg": float(np.degrees(phi).std()),
        "phi_amplitude_deg": amp,
        "dominant_frequency_hz": f_dom,
    }


def decimate_series(t: NDArray, rate_hz: float) -> NDArray:
    """Indices of ``t`` at roughly ``rate_hz`` (every n-th sample)."""
    dt = float(t[1] - t[0])
    step = max(1, int(round(1.0 / (rate_hz * dt))))
    return np.arange(0, t.size, step)


def sig(values: Any, digits: int = 6) -> Any:
    """Round floats (and lists of them) to ``digits`` significant digits."""
    if isinstance(values, np.ndarray):
        values = values.tolist()
    if isinstance(values, list | tuple):
        return [sig(v, digits) for v in values]
    if isinstance(values, dict):
        return {k: sig(v, digits) for k, v in values.items()}
    if isinstance(values, bool) or not isinstance(values, float | np.floating):
        return values
    v = float(values)
    if not math.isfinite(v) or v == 0.0:
        return v
    return float(f"{v:.{digits}g}")
