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
    new_figure,
    period_of,
    plot_envelope,
    style,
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
        f"extension judged on held-out short windows (gain {scalars.get('gain_pct', 0.0):.0f} %); "
        f"its whole-run replay swings {a_ext:.1f} deg against {a_meas:.1f} deg measured"
    )
    if a_meas > 1.0 and a_ext < 0.5 * a_meas:
        text += ": it does not hold the measured cycle over the whole run"
    return text


def discrepancy_figure(frame: pd.DataFrame, scalars: dict[str, Any], meta: dict[str, Any]):
    """The replays over the measurement: the whole run (envelopes), a zoom of the window
    replay (what the loop judges), the window errors with a line on the extension's
    whole-run replay; and the phase portrait (``discrepancy_phase``)."""
    t, period = column(frame, "time_s"), period_of(frame)
    deg = np.rad2deg
    phi = deg(column(frame, "phi_rad"))
    win = deg(column(frame, "phi_window_rad"))
    replay = deg(column(frame, "phi_replay_rad"))
    ext = deg(column(frame, "phi_replay_ext_rad")) if "phi_replay_ext_rad" in frame else None
    cause = scalars.get("cause")
    fig = new_figure(5.0)
    gs = grid(fig, 3, 1, height_ratios=[1.1, 1.0, 0.7])
    whole = fig.add_subplot(gs[0, :])
    plot_envelope(whole, t, phi, period, "k", "measured")
    plot_envelope(whole, t, replay, period, "C0", "baseline, whole run", band=False)
    if ext is not None:
        plot_envelope(whole, t, ext, period, "C3", f"extended ({cause}), whole run", band=False)
    style(whole, "roll angle [deg]")
    legend(whole)
    _, a, b = zoom_windows(t, period)[1]
    sl = window(t, a, b)
    z_win = fig.add_subplot(gs[1, :])
    z_win.plot(t[sl], phi[sl], lw=0.9, color="k", label="measured")
    z_win.plot(t[sl], win[sl], lw=0.7, color="C0", label="baseline, windows")
    subtitle(z_win, "zoom: replay over short windows from the measured state (what is judged)")
    style(z_win, "roll angle [deg]")
    legend(z_win)
    err = fig.add_subplot(gs[2, :], sharex=whole)
    err.plot(*decimate(t, column(frame, "window_error_deg")), lw=0.9, color="C0")
    style(err, "window RMS err. [deg]", "time [s]")
    comment = _extension_comment(scalars)
    if comment:
        subtitle(err, textwrap.fill(comment, 120), fontsize=6.5, color="C3")
    gain = scalars.get("gain_pct")
    title(
        fig,
        f"{meta['run_id']}: cause {cause}" + (f", gain {gain:.1f} %" if gain is not None else ""),
    )
    return {"": fig, "phase": _phase_figure(frame, phi, win, replay, ext, cause, meta)}


def _phase_figure(frame, phi, win, replay, ext, cause, meta):  # noqa: ANN001, ANN202
    """Phase portrait (phi, p) of the measurement, the window replay and the whole-run
    replays (their rates by differencing)."""
    fig = new_figure(3.6)
    gs = grid(fig, 1, 2, bottom=0.5)
    t = column(frame, "time_s")
    p = np.rad2deg(column(frame, "p_rad_s"))
    ax = fig.add_subplot(gs[0])
    ax.plot(*_thin(phi, p), lw=0.35, color="k", alpha=0.6, label="measured")
    ax.plot(
        *_thin(win, np.gradient(win, t)), lw=0.35, color="C0", alpha=0.7, label="baseline, windows"
    )
    style(ax, "roll rate p [deg/s]", "roll angle [deg]")
    subtitle(ax, "measured (black), baseline over short windows (blue)")
    ax2 = fig.add_subplot(gs[1], sharex=ax, sharey=ax)
    ax2.plot(*_thin(phi, p), lw=0.35, color="k", alpha=0.6, label="measured")
    ax2.plot(*_thin(replay, np.gradient(replay, t)), lw=0.5, color="C0", label="baseline")
    if ext is not None:
        ax2.plot(*_thin(ext, np.gradient(ext, t)), lw=0.5, color="C3", label=f"extended ({cause})")
    subtitle(ax2, "whole-run replays", fontsize=7)
    style(ax2, "", "roll angle [deg]")
    legend(ax2, loc="upper left")
    title(fig, f"{meta['run_id']}: phase portrait (phi, p) with the replays")
    return fig


def _thin(x: np.ndarray, y: np.ndarray, n: int = 4000) -> tuple[np.ndarray, np.ndarray]:
    step = max(1, x.size // n)
    return x[::step], y[::step]
