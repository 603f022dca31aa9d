"""Forced-oscillation runs: a sine or a Schroeder multi-sine through an aerodynamic
transfer function, integrated in the time domain.

The response to the motion variable ``u`` [rad] (deviation included, the mean
passes through the static gain) is

    y = static0 + c_att u + c_xdot (l/2V) u' + sum_i x_i,
    T_i (l/2V) x_i' + x_i = c_sep,i u,

i.e. ``G(s) = c_att + c_xdot s + sum_i c_sep,i / (1 + T_i s)`` with ``s`` nondimensional
(``omega l/2V``), ``l = span_m``. The lag states are integrated by RK4 (as a linear
recursion, vectorised with ``lfilter``) from rest at the mean input, over a lead-in
that is discarded.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd
from scipy.signal import lfilter

from rollpipe.sim import effects as fx
from rollpipe.sim.ftr import output_times
from rollpipe.sim.spec import spec_to_dict
from rollpipe.sim.truth import sig


def transfer_function(s_hat: complex | np.ndarray, response: Any) -> Any:
    """``G(s) = c_att + c_xdot s + sum c_sep/(1 + T s)`` at nondimensional ``s``."""
    g = response.c_att + response.c_xdot * s_hat
    for lag in response.lags:
        g = g + lag.c_sep / (1.0 + lag.t * s_hat)
    return g


def forcing_components(run: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Frequencies [Hz], amplitudes [rad] and phases [rad] of the motion's sinusoids.

    Sweep: ``n_frequencies`` equally spaced in the band, each snapped to a whole
    number of cycles over the run, Schroeder phases ``-pi k (k-1)/N``, scaled so the
    peak of the sum equals ``amplitude_deg``.
    """
    f = run.forcing
    amp = math.radians(f.amplitude_deg)
    if f.type == "sine":
        return np.array([f.frequency_hz]), np.array([amp]), np.array([0.0])
    lo, hi = f.band_hz
    dur = run.duration_s
    freqs = np.unique(np.round(np.linspace(lo, hi, f.n_frequencies) * dur) / dur)
    freqs = freqs[freqs > 0]
    nf = freqs.size
    k = np.arange(1, nf + 1)
    phases = -np.pi * k * (k - 1) / nf
    t = output_times(dur, run.sample_rate_hz)
    unit = np.sin(2 * np.pi * freqs[None, :] * t[:, None] + phases[None, :]).sum(axis=1)
    scale = amp / np.abs(unit).max()
    return freqs, np.full(nf, scale), phases


def _motion(t: np.ndarray, mean: float, freqs, amps, phases) -> tuple[np.ndarray, np.ndarray]:  # noqa: ANN001
    arg = 2 * np.pi * freqs[None, :] * t[:, None] + phases[None, :]
    u = mean + (amps[None, :] * np.sin(arg)).sum(axis=1)
    ud = (amps[None, :] * 2 * np.pi * freqs[None, :] * np.cos(arg)).sum(axis=1)
    return u, ud


def _lag_rk4(
    u0: np.ndarray, um: np.ndarray, u1: np.ndarray, h: float, tau: float, c: float, x0: float
) -> np.ndarray:
    """RK4 of ``tau x' + x = c u`` as ``x[n+1] = R x[n] + S[n]``; returns x at nodes."""
    a = -1.0 / tau
    b = c / tau
    ha = h * a
    r = 1.0 + ha + ha**2 / 2 + ha**3 / 6 + ha**4 / 24
    k1 = b * u0
    k2 = a * (0.5 * h) * k1 + b * um
    k3 = a * (0.5 * h) * k2 + b * um
    k4 = a * h * k3 + b * u1
    s = h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    x, _ = lfilter([1.0], [1.0, -r], s, zi=[r * x0])
    return np.concatenate([[x0], x])


def simulate_fo_run(run: Any) -> tuple[pd.DataFrame, dict[str, Any], dict[str, Any]]:
    """Frame, metadata and truth of one forced-oscillation run spec."""
    l2v = run.geometry.span_m / (2.0 * run.flow.velocity_mps)
    resp = run.response
    mot = run.motion
    var = mot.variable
    mean_deg = mot.alpha_deg if var == "alpha_deg" else mot.mean_deg
    mean = math.radians(mean_deg)
    freqs, amps, phases = forcing_components(run)
    taus = [lag.t * l2v for lag in resp.lags]
    t = output_times(run.duration_s, run.sample_rate_hz)
    dt = 1.0 / run.sample_rate_hz
    lead = run.forcing.lead_in_s
    if lead is None:
        lead = max(1.0, 20.0 * max(taus, default=0.0))
    h_max = min([dt / 4] + [tau / 4 for tau in taus])
    sub = max(1, math.ceil(dt / h_max - 1e-9))
    h = dt / sub
    n_lead = math.ceil(lead / h)
    n_fine = n_lead + (t.size - 1) * sub + 1
    tf = (np.arange(n_fine) - n_lead) * h
    u_f, _ = _motion(tf, mean, freqs, amps, phases)
    u_m, _ = _motion(tf[:-1] + 0.5 * h, mean, freqs, amps, phases)
    y_f = np.zeros(n_fine)
    for lag, tau in zip(resp.lags, taus, strict=True):
        y_f += _lag_rk4(u_f[:-1], u_m, u_f[1:], h, tau, lag.c_sep, lag.c_sep * mean)
    keep = slice(n_lead, None, sub)
    lag_out = y_f[keep]
    u, ud = _motion(t, mean, freqs, amps, phases)
    y = resp.static0 + resp.c_att * u + resp.c_xdot * l2v * ud + lag_out
    rngs = fx.streams(run.seed)
    y_meas = y + fx.white(rngs["balance_noise"], t.size, resp.noise_rms)
    u_meas_deg = np.degrees(u) + fx.white(rngs["encoder"], t.size, resp.motion_noise_deg)
    frame = pd.DataFrame({"time_s": t, var: u_meas_deg, resp.column: y_meas})

    meta: dict[str, Any] = {"run_id": run.run_id, "test_type": "forced_oscillation"}
    meta.update(run.meta or {})
    meta.update({"run_id": run.run_id, "test_type": "forced_oscillation"})
    meta.update(
        {
            "mach": run.flow.mach,
            "velocity_mps": run.flow.velocity_mps,
            "span_m": run.geometry.span_m,
            "motion": mot.motion,
            "motion_variable": var,
            "response": resp.column,
            "forcing": run.forcing.type,
            "amplitude_deg": run.forcing.amplitude_deg,
            "alpha_deg": mot.alpha_deg,
            "sample_rate_hz": run.sample_rate_hz,
        }
    )
    if run.forcing.type == "sine":
        meta["frequency_hz"] = run.forcing.frequency_hz
    else:
        meta["frequency_band_hz"] = [float(freqs[0]), float(freqs[-1])]
    if run.flow.qbar_pa is not None:
        meta["qbar_pa"] = run.flow.qbar_pa
    if run.geometry.area_m2 is not None:
        meta["area_m2"] = run.geometry.area_m2

    w = 2 * np.pi * freqs * l2v
    g = transfer_function(1j * w, resp)
    truth = {
        "truth_version": 1,
        "run_id": run.run_id,
        "test_type": "forced_oscillation",
        "description": run.description,
        "seed": run.seed,
        "spec": spec_to_dict(run),
        "transfer_function": {
            "form": "G(s) = c_att + c_xdot s + sum c_sep_i/(1 + T_i s), s = omega l/2V",
            "reference_length_m": run.geometry.span_m,
            "l_over_2v_s": sig(l2v),
            "c_att": resp.c_att,
            "c_xdot": resp.c_xdot,
            "lags": [
                {"c_sep": lag.c_sep, "T": lag.t, "time_constant_s": sig(lag.t * l2v)}
                for lag in resp.lags
            ],
            "static_gain": sig(float(np.real(transfer_function(0.0, resp)))),
        },
        "motion": {
            "variable": var,
            "mean_deg": mean_deg,
            "frequencies_hz": sig(freqs.tolist()),
            "amplitudes_deg": sig(np.degrees(amps).tolist()),
            "phases_rad": sig(phases.tolist()),
        },
        "response_per_rad": {
            "reduced_frequency": sig(w.tolist()),
            "in_phase": sig(np.real(g).tolist()),
            "quadrature": sig(np.imag(g).tolist()),
            "static_derivative": sig(np.real(g).tolist()),
            "dynamic_derivative": sig((np.imag(g) / w).tolist()),
        },
        "integration": {"internal_step_s": sig(h), "lead_in_s": sig(n_lead * h)},
    }
    return frame, meta, truth
