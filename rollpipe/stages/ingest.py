"""Stage ``ingest``: SI/radian conversion, rig kinematics, rates, local frequency.

Input is a validated run frame in docs/RUN_FORMAT.md units (:func:`rollpipe.io.runfile.read_run`
does the file checks and the sampling rule); output has the canonical columns of
docs/OUTPUT_FORMAT.md plus every other input column carried through.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from rollpipe.columns import INGEST_FO, INGEST_FTR
from rollpipe.errors import RunDataError
from rollpipe.options import option
from rollpipe.physics import motion
from rollpipe.physics.differentiate import (
    butter_derivatives,
    dominant_frequency,
    pchip_derivatives,
    savgol_derivatives,
    savgol_window,
)
from rollpipe.physics.harmonic import local_frequency_amplitude
from rollpipe.physics.kinematics import ftr_alpha_beta, ftr_rates, nondim_rate
from rollpipe.stages.base import Contract, StageResult, StageSpec
from rollpipe.stages.handoffs import IngestSummary

FALLBACK_FREQ_HZ = 1.0


@dataclass(frozen=True)
class IngestConfig:
    """Settings of the ingest stage."""

    differentiator: str = option(
        "savgol",
        choices=("savgol", "butter", "pchip"),
        doc="savgol (default), butter (zero-phase low-pass + differences), pchip (paper; clean signals only)",
    )
    diff_window_periods: float = option(
        0.35, lo=0.05, hi=2.0, doc="Savitzky-Golay window in periods of the window frequency"
    )
    diff_window_s: float | None = option(
        None, lo=0.0, lo_open=True, doc="fixed window [s]; overrides diff_window_periods"
    )
    polyorder: int = option(5, lo=2, hi=9, doc="Savitzky-Golay polynomial order")
    cutoff_factor: float = option(
        10.0, lo=1.0, hi=100.0, doc="butter: cutoff as a multiple of the window frequency"
    )
    min_swings: int = option(
        6,
        lo=2,
        hi=10_000,
        doc="free-to-roll: fewest half-swings for the window frequency to be the swings' (else the spectrum's peak)",
    )
    swing_delta_deg: float = option(
        0.5, lo=0.0, lo_open=True, doc="free-to-roll: hysteresis of a swing's extrema [deg]"
    )
    harmonic_window_periods: float = option(
        2.0, lo=1.0, hi=20.0, doc="harmonic-fit window in periods of the window frequency (>= 1)"
    )
    harmonic_stride_s: float | None = option(
        None, lo=0.0, lo_open=True, doc="stride between harmonic fits [s]; default window/8"
    )
    freq_min_hz: float | None = option(
        None, lo=0.0, lo_open=True, doc="lowest frequency searched [Hz]"
    )
    freq_max_hz: float | None = option(
        None, lo=0.0, lo_open=True, doc="highest frequency searched [Hz]"
    )
    max_gap_samples: int = option(
        10, lo=0, hi=10_000, doc="longest gap of missing samples dropped (then resampled)"
    )
    max_missing_fraction: float = option(
        0.02, lo=0.0, hi=0.5, doc="largest fraction of missing samples accepted"
    )


def _derivatives(x: np.ndarray, t: np.ndarray, dt: float, f_hz: float, cfg: IngestConfig):
    """Smoothed signal and its two derivatives; returns them and a settings dict."""
    if cfg.differentiator == "pchip":
        return pchip_derivatives(t, x), {"differentiator": "pchip"}
    if cfg.differentiator == "butter":
        cutoff = min(cfg.cutoff_factor * f_hz, 0.45 / dt)
        return butter_derivatives(x, dt, cutoff), {
            "differentiator": "butter",
            "diff_cutoff_hz": cutoff,
        }
    window_s = (
        cfg.diff_window_s if cfg.diff_window_s is not None else cfg.diff_window_periods / f_hz
    )
    n = savgol_window(dt, x.size, cfg.polyorder, window_s)
    if n <= cfg.polyorder:
        raise RunDataError(
            f"column 'time_s': expected at least {cfg.polyorder + 2} samples for the differentiator, found {x.size}"
        )
    return savgol_derivatives(x, dt, n, cfg.polyorder), {
        "differentiator": "savgol",
        "diff_window_samples": int(n),
        "diff_window_s": float(n * dt),
        "diff_polyorder": int(cfg.polyorder),
    }


def _frequency_scale(
    x: np.ndarray, dt: float, cfg: IngestConfig, hint_hz: float | None
) -> tuple[float, list[str]]:
    notes: list[str] = []
    if hint_hz is not None:
        return float(hint_hz), notes
    f = dominant_frequency(x, dt, cfg.freq_min_hz, cfg.freq_max_hz)
    if not np.isfinite(f) or f <= 0:
        notes.append(f"no dominant frequency found; windows sized for {FALLBACK_FREQ_HZ:g} Hz")
        f = FALLBACK_FREQ_HZ
    return float(f), notes


def _window_frequency(
    t: np.ndarray, phi_deg: np.ndarray, f_dom: float, cfg: IngestConfig
) -> tuple[float, dict[str, Any]]:
    """The frequency the free-to-roll windows are sized from, and where it came from.

    The swings' median frequency (:func:`rollpipe.physics.motion.swings`) where the run
    has at least ``cfg.min_swings`` half-swings of ``cfg.swing_delta_deg``, else the
    spectrum's peak ``f_dom``. On a run that drops between wells the peak is the slow
    drift (0.2 Hz on the 7.85 deg sample run, whose in-well swings are at 2-5 Hz); the
    swings are the oscillation whose rate the differentiator must pass. Six half-swings
    are three cycles, the fewest of which a median period is more than one swing's.
    """
    sw = motion.swings(t, phi_deg, cfg.swing_delta_deg)
    f_sw = sw.frequency_hz if sw.n else None
    use_swings = sw.n >= cfg.min_swings  # then f_sw is finite and > 0 (distinct extrema)
    info = {
        "diff_window_source": "swings" if use_swings else "spectrum",
        "swing_frequency_hz": float(f_sw) if f_sw is not None else None,
        "n_half_swings": int(sw.n),
        "window_frequency_hz": float(f_sw) if use_swings else f_dom,
    }
    return info["window_frequency_hz"], info


def _local_harmonics(
    x: np.ndarray, dt: float, f_hz: float, cfg: IngestConfig
) -> tuple[np.ndarray, np.ndarray, dict]:
    window = int(round(cfg.harmonic_window_periods / f_hz / dt))
    window = int(min(max(window, 8), x.size))
    stride_s = cfg.harmonic_stride_s if cfg.harmonic_stride_s is not None else window * dt / 8.0
    stride = max(1, int(round(stride_s / dt)))
    fmin = cfg.freq_min_hz or 1.0 / (window * dt)  # at least one period in the window
    fmax = cfg.freq_max_hz or min(8.0 * f_hz, 0.2 / dt)
    if fmax <= fmin:
        fmax = 2.0 * fmin
    freq, amp = local_frequency_amplitude(x, dt, window, stride, fmin, fmax)
    return (
        freq,
        amp,
        {
            "harmonic_window_samples": window,
            "harmonic_stride_samples": stride,
            "harmonic_band_hz": [float(fmin), float(fmax)],
        },
    )


def _column_or_meta(frame: pd.DataFrame, meta: Mapping[str, Any], name: str, n: int) -> np.ndarray:
    if name in frame.columns and np.isfinite(frame[name].to_numpy(dtype=float)).all():
        return frame[name].to_numpy(dtype=float)
    if name in meta and meta[name] is not None:
        return np.full(n, float(meta[name]))
    raise RunDataError(f"key '{name}': required (column or metadata), missing")


def _carry(frame: pd.DataFrame, out: dict[str, np.ndarray], consumed: set[str]) -> pd.DataFrame:
    result = pd.DataFrame(out)
    for name in frame.columns:
        if name not in consumed and name not in result.columns:
            result[name] = frame[name].to_numpy()
    return result


def _ingest_ftr(frame: pd.DataFrame, meta: dict[str, Any], cfg: IngestConfig) -> StageResult:
    t = frame["time_s"].to_numpy(dtype=float)
    n = t.size
    dt = float(np.median(np.diff(t)))
    phi = np.deg2rad(frame["phi_deg"].to_numpy(dtype=float))
    theta = np.deg2rad(_column_or_meta(frame, meta, "theta_deg", n))
    span, vel = float(meta["span_m"]), float(meta["velocity_mps"])

    f_dom, notes = _frequency_scale(phi, dt, cfg, None)
    f_win, window_info = _window_frequency(t, np.rad2deg(phi), f_dom, cfg)
    (_, p, pdot), diff_info = _derivatives(phi, t, dt, f_win, cfg)
    theta_varies = float(np.ptp(theta)) > 1e-9
    thetadot = _derivatives(theta, t, dt, f_win, cfg)[0][1] if theta_varies else 0.0

    alpha, beta = ftr_alpha_beta(phi, theta)
    alphadot, betadot = ftr_rates(phi, theta, p, thetadot)
    sources = {"alpha": "kinematics", "beta": "kinematics"}
    for name in ("alpha", "beta"):
        col = f"{name}_deg"
        if col in frame.columns and np.isfinite(frame[col].to_numpy(dtype=float)).all():
            measured = np.deg2rad(frame[col].to_numpy(dtype=float))
            rate = _derivatives(measured, t, dt, f_win, cfg)[0][1]
            if name == "alpha":
                alpha, alphadot = measured, rate
            else:
                beta, betadot = measured, rate
            sources[name] = "measured"

    # the harmonic fits too: sized from the drift (a 10 s window, a band to 8 x 0.2 Hz on
    # the 7.85 deg sample run) they fitted the drift, not the in-well swings at 2-5 Hz
    freq, amp, harm_info = _local_harmonics(phi, dt, f_win, cfg)
    out = {
        "time_s": t,
        "phi_rad": phi,
        "p_rad_s": p,
        "pdot_rad_s2": pdot,
        "theta_rad": theta,
        "alpha_rad": alpha,
        "beta_rad": beta,
        "alphadot_rad_s": np.asarray(alphadot, dtype=float),
        "betadot_rad_s": np.asarray(betadot, dtype=float),
        "p_hat": nondim_rate(p, span, vel),
        "betadot_hat": nondim_rate(betadot, span, vel),
        "alphadot_hat": nondim_rate(alphadot, span, vel),
        "freq_local_hz": freq,
        "k_local": nondim_rate(2.0 * np.pi * freq, span, vel),
        "amp_local_rad": amp,
        "mach": _column_or_meta(frame, meta, "mach", n),
        "qbar_pa": _column_or_meta(frame, meta, "qbar_pa", n),
        "cl_balance": frame["cl"].to_numpy(dtype=float),
    }
    consumed = {"time_s", "phi_deg", "theta_deg", "alpha_deg", "beta_deg", "mach", "qbar_pa", "cl"}
    result = _carry(frame, out, consumed)
    phi_deg = np.rad2deg(phi)
    scalars = {
        "n_samples": int(n),
        "duration_s": float(t[-1] - t[0]),
        "rate_hz": 1.0 / dt,
        "f_dominant_hz": f_dom,
        "mean_roll_deg": float(np.mean(phi_deg)),
        "max_abs_roll_deg": float(np.max(np.abs(phi_deg))),
        "alpha_level_deg": float(np.rad2deg(np.median(alpha))),
        "alpha_source": sources["alpha"],
        "beta_source": sources["beta"],
        **diff_info,
        **harm_info,
        **window_info,
    }
    return StageResult(result, scalars, notes)


def _to_radians(values: np.ndarray, name: str) -> np.ndarray:
    return np.deg2rad(values) if name.endswith("_deg") else values


def _ingest_fo(frame: pd.DataFrame, meta: dict[str, Any], cfg: IngestConfig) -> StageResult:
    t = frame["time_s"].to_numpy(dtype=float)
    dt = float(np.median(np.diff(t)))
    motion_col, response_col = str(meta["motion_variable"]), str(meta["response"])
    motion = _to_radians(frame[motion_col].to_numpy(dtype=float), motion_col)
    hint = None
    if meta.get("forcing") == "sine" and meta.get("frequency_hz"):
        hint = float(meta["frequency_hz"])
    elif meta.get("frequency_band_hz"):
        hint = float(meta["frequency_band_hz"][1])
    f_scale, notes = _frequency_scale(motion, dt, cfg, hint)
    (_, rate, _), diff_info = _derivatives(motion, t, dt, f_scale, cfg)
    span, vel = float(meta["span_m"]), float(meta["velocity_mps"])
    out = {
        "time_s": t,
        "motion_rad": motion,
        "motion_rate_rad_s": rate,
        "motion_rate_hat": nondim_rate(rate, span, vel),
        "response": frame[response_col].to_numpy(dtype=float),
    }
    for name in ("alpha_deg", "beta_deg", "phi_deg", "theta_deg"):
        if name in frame.columns and name != motion_col:
            out[name.replace("_deg", "_rad")] = np.deg2rad(frame[name].to_numpy(dtype=float))
    result = _carry(
        frame, out, {"time_s", "alpha_deg", "beta_deg", "phi_deg", "theta_deg"} - {motion_col}
    )
    scalars = {
        "n_samples": int(t.size),
        "duration_s": float(t[-1] - t[0]),
        "rate_hz": 1.0 / dt,
        "motion_variable": motion_col,
        "response": response_col,
        "frequency_scale_hz": f_scale,
        "motion_amplitude_rad": float(0.5 * np.ptp(motion)),
        **diff_info,
    }
    alpha_deg = meta.get("alpha_deg")
    if "alpha_rad" in out and motion_col != "alpha_deg":
        alpha_deg = float(np.rad2deg(np.median(out["alpha_rad"])))
    if alpha_deg is not None:
        scalars["alpha_level_deg"] = float(alpha_deg)
    return StageResult(result, scalars, notes)


def run(
    frame: pd.DataFrame,
    meta: dict[str, Any],
    cfg: IngestConfig,
    upstream: Mapping[str, dict] | None = None,
) -> StageResult:
    """Convert a validated run frame to canonical SI/radian columns (see module doc)."""
    if meta["test_type"] == "free_to_roll":
        return _ingest_ftr(frame, meta, cfg)
    return _ingest_fo(frame, meta, cfg)


SPEC = StageSpec(
    name="ingest",
    run=run,
    config_cls=IngestConfig,
    test_types=("free_to_roll", "forced_oscillation"),
    columns={"free_to_roll": INGEST_FTR, "forced_oscillation": INGEST_FO},
    doc="read, validate, convert to SI/radians, kinematics, rates, local frequency/amplitude",
    provides=lambda cfg, test_type: Contract(
        columns=("theta_rad", "freq_local_hz", "mach", "qbar_pa")
        if test_type == "free_to_roll"
        else (),
        scalars=("n_samples", "diff_window_samples", "differentiator")
        + (("f_dominant_hz",) if test_type == "free_to_roll" else ()),
    ),
    verdict=("n_samples", "mean_roll_deg", "max_abs_roll_deg", "alpha_level_deg"),
    handoff=IngestSummary,
)
