"""Report figure of the classify stage: the motion, its wells and events, and K."""

from __future__ import annotations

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


def _marks(ax, scalars: dict[str, Any], first: bool) -> None:  # noqa: ANN001
    for i, ts in enumerate(scalars.get("wing_drop_times_s") or []):
        ax.axvline(ts, color="C3", lw=1.0, label="wing drop" if first and i == 0 else None)
    for i, ts in enumerate(scalars.get("wing_drop_times_paper_s") or []):
        label = "paper's criterion" if first and i == 0 else None
        ax.axvline(ts, color="C1", lw=0.6, ls="--", label=label)


#: panel height ratios: the whole run, the zooms at the events, K along the path
_RATIOS = {"whole": 1.2, "zoom": 0.9, "k": 1.0}


def _layout(rows: tuple[str, ...]):  # noqa: ANN202
    """Build the classify figure's axes for ``rows`` (the whole run and K span both
    columns, the zoom row has two)."""

    def build(fig):  # noqa: ANN001, ANN202
        gs = grid(fig, len(rows), 2, height_ratios=[_RATIOS[r] for r in rows])
        cells = []
        for i, r in enumerate(rows):
            cells += [(i, 0), (i, 1)] if r == "zoom" else [(i, slice(None))]
        return subplots(fig, gs, cells)

    return build


def classify_figure(frame: pd.DataFrame, scalars: dict[str, Any], meta: dict[str, Any]):
    """Roll angle over the run (envelope) with dwell levels and departures, zooms at
    each event (a run without events has its release and steady part zoomed on the
    ingest figure), and the path stiffness K with the points where it is against the
    run."""
    has_k = "stiffness_k" in frame.columns or "dcl_dphi_total" in frame.columns
    has_psd = scalars.get("spectral_frequency_hz") is not None
    t, period = column(frame, "time_s"), period_of(frame)
    phi = np.rad2deg(column(frame, "phi_rad"))
    events = list(scalars.get("wing_drop_times_s") or [])
    rows = ("whole",) + (("zoom",) if events else ()) + (("k",) if has_k else ())
    height = 1.68 + 1.2 * sum(_RATIOS[r] for r in rows)
    fig, axes = reused("classify:" + ",".join(rows), height, _layout(rows))
    ax = axes[0]
    plot_envelope(ax, t, phi, period, "k", "roll angle (envelope)")
    for level in scalars.get("well_levels_deg") or []:
        ax.axhline(level, color="C2", lw=0.6, ls=":")
    _marks(ax, scalars, True)
    style(ax, "roll angle [deg]", "" if has_k or events else "time [s]")
    legend(ax, loc="upper left" if has_psd else "upper right")
    if not events:
        subtitle(ax, "no wing-drop event (the release and the steady part: ingest figure)")
    if has_psd:
        _spectrum_inset(ax, frame, scalars)
    if events:
        wins = zoom_windows(t, period, events, cycles=4)[2:4]
        if len(wins) == 1:
            wins = [zoom_windows(t, period)[0], wins[0]]
        for j, (zoom, (label, a, b)) in enumerate(zip(axes[1:3], wins, strict=True)):
            sl = window(t, a, b)
            zoom.plot(t[sl], phi[sl], lw=0.8, color="k")
            zoom.set_xlim(a, b)
            _marks(zoom, scalars, False)
            subtitle(zoom, f"zoom, {label}", fontsize=7)
            style(zoom, "roll angle [deg]" if j == 0 else "", "" if has_k else "time [s]")
    if has_k:
        k = (
            column(frame, "stiffness_k")
            if "stiffness_k" in frame.columns
            else -column(frame, "dcl_dphi_total")
        )
        ax_k = axes[-1]
        ax_k.plot(*decimate(t, k), lw=0.6, color="C0")
        sign = scalars.get("k_sign_of_run") or 1.0
        against = np.isfinite(k) & (k * sign < 0)
        step = max(1, int(against.sum()) // 2000)
        ax_k.plot(t[against][::step], k[against][::step], ".", ms=2, color="C3")
        ax_k.axhline(0.0, color="0.4", lw=0.6)
        _marks(ax_k, scalars, False)
        style(ax_k, "stiffness K [1/rad]", "time [s]")
        subtitle(ax_k, "K = -dCl/dphi along the path (blue), against the run (red dots)")
    title(fig, f"{meta['run_id']}: {scalars.get('verdict')}")
    return {"": fig}


def _spectrum_inset(ax, frame: pd.DataFrame, scalars: dict[str, Any]) -> None:  # noqa: ANN001
    """The roll angle's Welch PSD and the fitted resonance, inset in the first panel."""
    from rollpipe.physics.spectral import Resonance, welch_psd

    spectrum = welch_psd(frame["time_s"].to_numpy(), frame["phi_rad"].to_numpy())
    if spectrum is None:
        return
    f, psd = spectrum
    res = Resonance(
        scalars["spectral_frequency_hz"],
        scalars["spectral_zeta"],
        0.0,
        0,
        scalars.get("spectral_log_amplitude", 0.0),
    )
    band = (f > 0.1) & (f < 10.0)
    inset = ax.inset_axes([0.70, 0.52, 0.28, 0.42])
    inset.loglog(f[band], psd[band], lw=0.7, color="k")
    inset.loglog(f[band], res.psd(f[band]), lw=0.9, color="C3")
    subtitle(
        inset,
        f"spectrum: {res.frequency_hz:.2f} Hz, zeta {res.zeta:.2f}, "
        f"damping {scalars['spectral_damping_total']:+.3f}",
        fontsize=6,
    )
    inset.tick_params(labelsize=5)
