"""Report figures of the discrepancy stage: where the identified model's replay misses."""

from __future__ import annotations

import textwrap
from typing import Any

import numpy as np
import pandas as pd

from rollpipe.plots._draw import (
    column,
    decimate,
    grid,
    legend,
    period_of,
    plot_envelope,
    reused,
    style,
    subplots,
    subtitle,
    title,
    window,
    zoom_windows,
)


def _extension_comment(scalars: dict[str, Any]) -> str:
    """A line on the accepted extension's whole-run replay, which is not what is judged."""
    ext, measured = scalars.get("replay_extended"), scalars.get("replay_measured") or {}
    if not ext or scalars.get("cause") in (None, "none"):
        return ""
    a_ext, a_meas = ext.get("amplitude_deg"), measured.get("amplitude_deg")
    if a_ext is None or a_meas is None:
        return ""
    text = (
        f"extension judged on the held-out windows (red: gain {scalars.get('gain_pct', 0.0):.0f} %"
        f" of the baseline's SSE); its whole-run replay swings {a_ext:.1f} deg against "
        f"{a_meas:.1f} deg measured"
    )
    if a_meas > 1.0 and a_ext < 0.5 * a_meas:
        text += ": it does not hold the measured cycle over the whole run"
    return text


def _window_rms(t: np.ndarray, phi: np.ndarray, sim: np.ndarray, window_s: float) -> np.ndarray:
    """Each sample's window RMS of ``sim - phi`` (the windows tile the run from its
    first sample, ``window_s`` long; NaN where ``sim`` is)."""
    n = max(1, int(round(window_s / float(np.median(np.diff(t))))))
    err = np.full(t.size, np.nan)
    for s in range(0, t.size, n):
        d = sim[s : s + n] - phi[s : s + n]
        if np.isfinite(d).all():
            err[s : s + n] = np.sqrt(np.mean(d**2))
    return err


def _layout(fig):  # noqa: ANN001, ANN202
    return subplots(fig, grid(fig, 3, 1, height_ratios=[1.1, 1.0, 0.7]), [0, 1, 2])


def discrepancy_figure(frame: pd.DataFrame, scalars: dict[str, Any], meta: dict[str, Any]):
    """The replays over the measurement: the whole run (envelopes); a zoom of the replays
    over windows restarted from the measured state, the baseline's and, where an
    extension is accepted, the extension's held-out ones (what the gain is computed
    on); the window errors; and the phase portrait (``discrepancy_phase``)."""
    t, period = column(frame, "time_s"), period_of(frame)
    deg = np.rad2deg
    phi = deg(column(frame, "phi_rad"))
    win = deg(column(frame, "phi_window_rad"))
    replay = deg(column(frame, "phi_replay_rad"))
    ext = deg(column(frame, "phi_replay_ext_rad")) if "phi_replay_ext_rad" in frame else None
    held = "phi_heldout_ext_rad" in frame
    base_w = deg(column(frame, "phi_heldout_base_rad")) if held else win
    ext_w = deg(column(frame, "phi_heldout_ext_rad")) if held else None
    cause = scalars.get("cause")
    fig, (whole, z_win, err) = reused("discrepancy", 5.0, _layout)
    plot_envelope(whole, t, phi, period, "k", "measured")
    plot_envelope(whole, t, replay, period, "C0", "baseline, whole run", band=False)
    if ext is not None:
        plot_envelope(whole, t, ext, period, "C3", f"extended ({cause}), whole run", band=False)
    style(whole, "roll angle [deg]")
    legend(whole)
    window_s = float(scalars.get("replay_window_s") or 0.0)
    _, a, b = zoom_windows(t, period, cycles=6)[1]
    if window_s > 0:  # a zoom of 1.5 windows shows a restart
        a, b = max(a, float(t[0])), max(a, float(t[0])) + 1.5 * window_s
    sl = window(t, a, b)
    z_win.plot(t[sl], phi[sl], lw=0.9, color="k", label="measured")
    z_win.plot(t[sl], base_w[sl], lw=0.7, color="C0", label="baseline, windows")
    if ext_w is not None:
        z_win.plot(t[sl], ext_w[sl], lw=0.8, color="C3", label=f"extended ({cause}), held out")
    if window_s > 0:
        for ts in np.arange(float(t[0]), b, window_s)[1:]:
            if ts > a:
                z_win.axvline(ts, color="0.5", lw=0.6, ls=":")
    what = "held-out windows, each block's extension fitted without it" if held else "windows"
    subtitle(z_win, f"zoom: replays over {what}, restarted from the measured state (dotted)")
    style(z_win, "roll angle [deg]")
    legend(z_win)
    err.plot(*decimate(t, column(frame, "window_error_deg")), lw=0.9, color="C0")
    if ext_w is not None and window_s > 0:
        err.plot(
            *decimate(t, _window_rms(t, phi, ext_w, window_s)),
            lw=0.9,
            color="C3",
        )
    style(err, "window RMS err. [deg]", "time [s]")
    comment = _extension_comment(scalars)
    if comment:
        subtitle(err, textwrap.fill(comment, 120), fontsize=6.5, color="C3")
    gain = scalars.get("gain_pct")
    title(
        fig,
        f"{meta['run_id']}: cause {cause}" + (f", gain {gain:.1f} %" if gain is not None else ""),
    )
    phase = _phase_figure(frame, phi, base_w, ext_w, replay, ext, cause, meta, window_s)
    return {"": fig, "phase": phase}


def _phase_layout(fig):  # noqa: ANN001, ANN202
    return subplots(fig, grid(fig, 1, 2, bottom=0.5), [0, 1])


def _window_rate(x: np.ndarray, t: np.ndarray, window_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Window replays and their rates by differencing inside each window: the last
    sample of every window is a gap (no line, no rate across a restart)."""
    x = np.array(x, dtype=float)
    if window_s > 0:
        n = max(2, int(round(window_s / float(np.median(np.diff(t))))))
        x[n - 1 :: n] = np.nan
    return x, np.gradient(x, t)


def _phase_figure(frame, phi, win, ext_w, replay, ext, cause, meta, window_s):  # noqa: ANN001, ANN202
    """Phase portrait (phi, p) of the measurement with the window replays (left: the
    baseline's and the extension's held-out ones, viewed over the measurement's range) and
    the whole-run replays (right); the replays' rates by differencing."""
    fig, (ax, ax2) = reused("discrepancy_phase", 3.6, _phase_layout)
    t = column(frame, "time_s")
    p = np.rad2deg(column(frame, "p_rad_s"))
    ax.plot(*_thin(phi, p), lw=0.35, color="k", alpha=0.6, label="measured")
    ax.plot(*_thin(*_window_rate(win, t, window_s)), lw=0.35, color="C0", alpha=0.7)
    text = "measured (black), baseline over windows (blue)"
    if ext_w is not None:
        ax.plot(*_thin(*_window_rate(ext_w, t, window_s)), lw=0.35, color="C3", alpha=0.7)
        text += ", extension held out (red)"
    style(ax, "roll rate p [deg/s]", "roll angle [deg]")
    subtitle(ax, text)
    ax2.plot(*_thin(phi, p), lw=0.35, color="k", alpha=0.6)
    ax2.plot(*_thin(replay, np.gradient(replay, t)), lw=0.5, color="C0")
    text = "whole-run replays: measured (black), baseline (blue)"
    if ext is not None:
        ax2.plot(*_thin(ext, np.gradient(ext, t)), lw=0.5, color="C3")
        text += f", extended ({cause}, red)"
    subtitle(ax2, text, fontsize=7)
    style(ax2, "", "roll angle [deg]")
    ax.set_xlim(*_around(phi))  # a window replay may run away before its restart
    ax.set_ylim(*_around(p))
    title(fig, f"{meta['run_id']}: phase portrait (phi, p) with the replays")
    return fig


def _around(x: np.ndarray, margin: float = 0.3) -> tuple[float, float]:
    """The measurement's range widened by ``margin`` of it on each side."""
    lo, hi = float(np.nanmin(x)), float(np.nanmax(x))
    pad = margin * max(hi - lo, 1e-6)
    return lo - pad, hi + pad


def _thin(x: np.ndarray, y: np.ndarray, n: int = 4000) -> tuple[np.ndarray, np.ndarray]:
    step = max(1, x.size // n)
    return x[::step], y[::step]
