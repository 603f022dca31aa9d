"""Report figures of the free-to-roll identification stages (the paper's Figs. 1-5).

Long time histories are drawn as the run's cycle envelope with a zoom of a few cycles
(:mod:`rollpipe.plots._draw`); the derivatives also against the state they depend on.
"""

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


def friction_figure(frame: pd.DataFrame, scalars: dict[str, Any], meta: dict[str, Any]):
    """Balance, corrected and friction moments (paper Fig. 3a): envelope and a zoom."""
    fig, (whole, zoom) = reused("friction", 4.2, lambda f: subplots(f, grid(f, 2, 1), [0, 1]))
    t, period = column(frame, "time_s"), period_of(frame)
    plot_envelope(whole, t, column(frame, "cl_corr"), period, "C0", "cl_corr (envelope)")
    whole.plot(*decimate(t, column(frame, "cl_friction")), lw=0.6, color="C3", label="cl_friction")
    style(whole, "rolling moment")
    subtitle(whole, "whole run: cl_corr (blue, envelope), cl_friction (red)")
    _, a, b = zoom_windows(t, period)[1]
    sl = window(t, a, b)
    zoom.plot(t[sl], column(frame, "cl_balance")[sl], lw=0.6, color="0.6", label="cl_balance")
    zoom.plot(t[sl], column(frame, "cl_corr")[sl], lw=0.8, color="C0", label="cl_corr")
    zoom.plot(t[sl], column(frame, "cl_friction")[sl], lw=0.9, color="C3", label="cl_friction")
    style(zoom, "rolling moment", "time [s]")
    subtitle(
        zoom,
        "zoom, steady part: cl_balance (grey), cl_corr = cl_balance - cl_friction (blue), "
        "cl_friction (red)",
        fontsize=7,
    )
    c = scalars.get("friction_coulomb_m")
    se = scalars.get("friction_coulomb_m_se")
    text = f"method {scalars.get('friction_method')}"
    if c is not None:
        text += f", mu r = {c:.3g} m" + (f" +- {se:.2g}" if se else "")
    if scalars.get("friction_viscous_nms") is not None:
        text += f", viscous {scalars['friction_viscous_nms']:.3g} N m s"
    title(fig, f"{meta['run_id']}: friction ({text})")
    return {"": fig}


def filter_figure(frame: pd.DataFrame, scalars: dict[str, Any], meta: dict[str, Any]):
    """Kept points (paper Fig. 1) and the points each filter pass removed."""
    fig, (ax,) = reused("filter", 2.8, lambda f: subplots(f, grid(f, 1), [0]))
    t = column(frame, "time_s")
    y = column(frame, "cl_balance")
    kept = frame["kept"].to_numpy(dtype=bool)
    plot_envelope(ax, t, np.where(kept, y, np.nan), period_of(frame), "C0", f"kept ({kept.sum()})")
    passes = frame["removed_in_pass"].to_numpy()
    for k in sorted(set(passes[~kept]))[:6]:
        m = passes == k
        ax.plot(t[m], y[m], "x", ms=3, color=f"C{(k % 8) + 1}", label=f"removed in pass {k}")
    style(ax, "cl_balance", "time [s]")
    legend(ax)
    title(fig, f"{meta['run_id']}: model-based filter, {int((~kept).sum())} points removed")
    return {"": fig}


def fit_figure(frame: pd.DataFrame, scalars: dict[str, Any], meta: dict[str, Any]):
    """Measured coefficient and the fuzzy model (paper Fig. 2): a zoom, the residual."""
    fig, (zoom, resid) = reused("fuzzy_fit", 4.0, lambda f: subplots(f, grid(f, 2, 1), [0, 1]))
    t, period = column(frame, "time_s"), period_of(frame)
    target = scalars.get("fuzzy_target", "cl_balance")
    y, model = column(frame, target), column(frame, "cl_model")
    _, a, b = zoom_windows(t, period, cycles=4)[1]
    sl = window(t, a, b)
    zoom.plot(t[sl], y[sl], lw=0.6, color="0.45", label=target)
    zoom.plot(t[sl], model[sl], lw=0.9, color="C0", label="fuzzy model")
    style(zoom, "coefficient")
    subtitle(zoom, f"zoom, steady part: {target} (grey), fuzzy model (blue)", fontsize=7)
    plot_envelope(resid, t, y - model, period, "C3", "residual (envelope)")
    style(resid, "residual", "time [s]")
    subtitle(resid, "residual over the whole run (envelope over each cycle)", fontsize=7)
    r2, r2h = scalars.get("fit_r2"), scalars.get("fit_r2_heldout")
    text = f"{meta['run_id']}: fuzzy model"
    if r2 is not None:
        text += f" (R^2 {r2:.3f}" + (f", held-out {r2h:.3f}" if r2h is not None else "") + ")"
    title(fig, text)
    return {"": fig}


def _with_band(ax, t, y, se, color: str, label: str) -> None:  # noqa: ANN001
    """A decimated trace and its +-1 standard error band (where there is one), named in
    the panel's title (a title is cheaper to draw than a legend)."""
    tt, yy = decimate(t, y)
    ax.plot(tt, yy, lw=0.7, color=color)
    subtitle(ax, label + " (band: +-1 bootstrap SE)", fontsize=7)
    if se is not None and np.isfinite(se).any():
        _, hi = decimate(t, y + se)
        _, lo = decimate(t, y - se)
        n = min(tt.size, hi.size, lo.size)
        ax.fill_between(tt[:n], lo[:n], hi[:n], color=color, alpha=0.25, lw=0)


def _ident_label(med: dict[str, float], name: str, text: str) -> str:
    value = med.get(name)
    if value is None:
        return text
    return f"{text} (ident {value:.2f}{': not fixed by the data' if value < 0.2 else ''})"


def _derivatives_layout(fig):  # noqa: ANN001, ANN202
    """Three panels over the same time: the time's tick labels on the lowest only."""
    axes = subplots(fig, grid(fig, 3, 1, hspace=0.35), [0, 1, 2])
    for ax in axes[:2]:
        ax.sharex(axes[2])
        ax.tick_params(labelbottom=False)
    return axes


def derivatives_figure(frame: pd.DataFrame, scalars: dict[str, Any], meta: dict[str, Any]):
    """The path totals over time with their bootstrap SE (the paper's Fig. 4 partials
    below), and against the state they depend on (``derivatives_state``)."""
    t = column(frame, "time_s")
    med = scalars.get("ident_median") or {}
    k = -column(frame, "dcl_dphi_total")
    damping = column(frame, "damping_total")
    k_se = column(frame, "dcl_dphi_total_se") if "dcl_dphi_total_se" in frame else None
    d_se = column(frame, "damping_total_se") if "damping_total_se" in frame else None
    fig, axes = reused("derivatives", 5.4, _derivatives_layout)
    _with_band(axes[0], t, k, k_se, "C0", _ident_label(med, "dcl_dphi_total", "K = -dCl/dphi"))
    axes[0].axhline(0.0, color="0.4", lw=0.6)
    style(axes[0], "stiffness K [1/rad]")
    _with_band(axes[1], t, damping, d_se, "C1", _ident_label(med, "damping_total", "damping"))
    axes[1].axhline(0.0, color="0.4", lw=0.6)
    style(axes[1], "damping [per p_hat]")
    axes[2].plot(*decimate(t, column(frame, "clp")), lw=0.6, color="C0")
    axes[2].plot(*decimate(t, column(frame, "clbeta")), lw=0.6, color="C1")
    style(axes[2], "paper's partials", "time [s]")
    subtitle(
        axes[2],
        _ident_label(med, "clp", "Clp (blue)")
        + ", "
        + _ident_label(med, "clbeta", "Clbeta (orange)"),
        fontsize=7,
    )
    k_med, d_med = scalars.get("stiffness_k_median"), scalars.get("damping_total_median")
    parts = [f"{meta['run_id']}: roll derivatives along the run"]
    if k_med is not None and d_med is not None:
        parts.append(f"medians K {k_med:.3g}, damping {d_med:.3g}")
    title(fig, "; ".join(parts))
    return {"": fig, "state": _state_figure(frame, k, damping, meta)}


def _state_figure(frame: pd.DataFrame, k, damping, meta: dict[str, Any]):  # noqa: ANN001
    """K against the roll angle, the damping against the local amplitude and the paper's
    partials against the sideslip (on the rig beta follows the roll angle and the
    sting pitch: sin beta = sin theta sin phi), coloured by time."""
    fig, (ax_k, ax_d, ax_b) = reused(
        "derivatives_state", 3.0, lambda f: subplots(f, grid(f, 1, 3, bottom=0.5), [0, 1, 2])
    )
    ok = np.flatnonzero(np.isfinite(k) & np.isfinite(damping))
    step = max(1, ok.size // 1500)
    idx = ok[::step]
    deg = np.rad2deg
    shade = column(frame, "time_s")[idx]
    dots = {"s": 2, "c": shade, "cmap": "viridis", "lw": 0}
    ax_k.scatter(deg(column(frame, "phi_rad"))[idx], k[idx], **dots)
    ax_k.axhline(0.0, color="0.4", lw=0.6)
    style(ax_k, "stiffness K [1/rad]", "roll angle [deg]")
    ax_d.scatter(deg(column(frame, "amp_local_rad"))[idx], damping[idx], **dots)
    ax_d.axhline(0.0, color="0.4", lw=0.6)
    style(ax_d, "damping [per p_hat]", "local amplitude [deg]")
    beta = deg(column(frame, "beta_rad"))[idx] if "beta_rad" in frame else None
    if beta is not None and "clbeta" in frame:
        ax_b.scatter(beta, column(frame, "clbeta")[idx], s=2, color="C1", lw=0)
        if "clp" in frame:
            ax_b.scatter(beta, column(frame, "clp")[idx], s=2, color="C0", lw=0)
        subtitle(ax_b, "Clbeta (orange), Clp (blue)", fontsize=7)
    ax_b.axhline(0.0, color="0.4", lw=0.6)
    style(ax_b, "paper's partials", "sideslip beta [deg]")
    title(fig, f"{meta['run_id']}: derivatives against the state (colour: time, dark = early)")
    return fig
