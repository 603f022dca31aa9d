"""Per-run ingest figure: the roll angle over the run (envelope) and zooms of a few cycles."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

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


def _layout(fig: Figure) -> list:
    gs = grid(fig, 2, 2, height_ratios=[1.2, 1.0])
    return subplots(fig, gs, [(0, slice(None)), (1, 0), (1, 1)])


def ingest_figure(frame: pd.DataFrame, title_text: str, scalars: dict | None = None) -> Figure:
    """Free to roll: phi over the run (cycle envelope, running mean +- local amplitude;
    the local frequency in the title) and zooms of the release and the steady part.
    Forced oscillation: the motion over the run, and with the response over a few cycles."""
    t = column(frame, "time_s")
    period = period_of(frame, scalars)
    fig, (whole, *zooms) = reused("ingest", 4.4, _layout)
    if "motion_rad" not in frame.columns:  # free to roll
        phi = np.rad2deg(column(frame, "phi_rad"))
        amp = np.rad2deg(column(frame, "amp_local_rad"))
        plot_envelope(whole, t, phi, period, "k", "phi, envelope over each cycle")
        window_n = max(3, int(round(2.0 * period / float(np.median(np.diff(t))))))
        mean = pd.Series(phi).rolling(window_n, center=True, min_periods=1).mean().to_numpy()
        whole.plot(*decimate(t, mean + amp), lw=0.7, color="C3", label="mean +- local amplitude")
        whole.plot(*decimate(t, mean - amp), lw=0.7, color="C3")
        style(whole, "roll angle [deg]", "time [s]")
        legend(whole)
        f_loc = column(frame, "freq_local_hz")
        k_per_hz = float(np.median(column(frame, "k_local") / f_loc))
        subtitle(
            whole,
            f"local frequency median {float(np.median(f_loc)):.3g} Hz "
            f"(range {np.nanmin(f_loc):.3g}-{np.nanmax(f_loc):.3g}); reduced frequency "
            f"k = omega b/2V = {k_per_hz:.4g} x f",
        )
        for ax, (label, a, b) in zip(zooms, zoom_windows(t, period)[:2], strict=True):
            sl = window(t, a, b)
            ax.plot(t[sl], phi[sl], lw=0.8, color="k")
            ax.plot(t[sl], (mean + amp)[sl], lw=0.6, color="C3")
            ax.plot(t[sl], (mean - amp)[sl], lw=0.6, color="C3")
            subtitle(ax, f"zoom, {label}", fontsize=7)
            style(ax, "roll angle [deg]" if ax is zooms[0] else "", "time [s]")
    else:
        motion = np.rad2deg(column(frame, "motion_rad"))
        response = column(frame, "response")
        whole.plot(*decimate(t, motion), lw=0.6, color="k")
        style(whole, "motion [deg]", "time [s]")
        scale = np.ptp(motion) / max(float(np.ptp(response)), 1e-12)
        for ax, (label, a, b) in zip(zooms, zoom_windows(t, period)[:2], strict=True):
            sl = window(t, a, b)
            ax.plot(t[sl], motion[sl], lw=0.8, color="k")
            ax.plot(t[sl], (response[sl] - np.mean(response)) * scale, lw=0.7, color="C2")
            subtitle(ax, f"zoom, {label}: motion [deg] and the response (scaled)", fontsize=7)
            style(ax, "motion [deg]" if ax is zooms[0] else "", "time [s]")
    title(fig, title_text)
    return fig


def ingest_figures(frame: pd.DataFrame, scalars: dict, meta: dict) -> dict[str, Figure]:
    """The ingest stage's report figure (unnamed: ``ingest.png``)."""
    return {"": ingest_figure(frame, f"{meta['run_id']}: ingest", scalars)}
