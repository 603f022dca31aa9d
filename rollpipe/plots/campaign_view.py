"""The campaign page's figures: verdicts, limit cycles and derivatives against alpha.

Drawn by the report (:mod:`rollpipe.pipeline.site`) from the verdict rows of a
campaign's runs plus a few of their scalars: each point is one run, at its
``alpha_level_deg`` (the median angle of attack over the run).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

from rollpipe.plots._draw import grid, legend, new_figure, style, title

#: verdict -> (colour, marker)
VERDICT_STYLE = {
    "stable": ("C2", "o"),
    "wing_rock": ("C1", "s"),
    "wing_drop": ("C3", "v"),
    "roll_off": ("C4", "D"),
    "divergent": ("k", "X"),
}


def _value(p: dict[str, Any], key: str) -> float:
    v = p.get(key)
    return float(v) if v is not None else np.nan


def verdict_map(points: list[dict[str, Any]], campaign: str) -> Figure:
    """Each run's verdict at its angle of attack, one row per configuration."""
    configs = sorted({str(p.get("configuration") or "-") for p in points})
    fig = new_figure(0.9 + 0.45 * max(len(configs), 2))
    ax = fig.add_subplot(grid(fig, 1, bottom=0.45, top=0.3, left=0.3)[0])
    seen = set()
    for p in points:
        verdict = str(p.get("verdict") if p.get("status") == "ok" else "error")
        color, marker = VERDICT_STYLE.get(verdict, ("0.5", "x"))
        y = configs.index(str(p.get("configuration") or "-"))
        ax.scatter(
            _value(p, "alpha_level_deg"),
            y,
            color=color,
            marker=marker,
            s=40,
            label=None if verdict in seen else verdict,
            zorder=3,
        )
        seen.add(verdict)
        ax.annotate(
            p["run_id"],
            (_value(p, "alpha_level_deg"), y),
            fontsize=5.5,
            xytext=(0, 6),
            textcoords="offset points",
            ha="center",
        )
    ax.set_yticks(range(len(configs)), configs, fontsize=7)
    ax.set_ylim(-0.7, len(configs) - 0.3)
    style(ax, "", "alpha level (median angle of attack over the run) [deg]")
    legend(ax, loc="lower right", ncols=3)
    title(fig, f"{campaign}: verdict map over alpha x configuration")
    return fig


def lco_figure(points: list[dict[str, Any]], campaign: str) -> Figure:
    """Limit-cycle amplitude and frequency against alpha (runs with a limit cycle)."""
    fig = new_figure(2.8)
    gs = grid(fig, 1, 2, bottom=0.5)
    ax_a, ax_f = fig.add_subplot(gs[0]), fig.add_subplot(gs[1])
    for p in points:
        a, f = _value(p, "lco_amplitude_deg"), _value(p, "lco_frequency_hz")
        if not np.isfinite(a):
            continue
        color, marker = VERDICT_STYLE.get(str(p.get("verdict")), ("0.5", "x"))
        alpha = _value(p, "alpha_level_deg")
        ax_a.scatter(alpha, a, color=color, marker=marker, s=25)
        ax_f.scatter(alpha, f, color=color, marker=marker, s=25)
    style(ax_a, "LCO amplitude [deg]", "alpha level [deg]")
    style(ax_f, "LCO frequency [Hz]", "alpha level [deg]")
    n = sum(np.isfinite(_value(p, "lco_amplitude_deg")) for p in points)
    title(fig, f"{campaign}: limit cycles against alpha ({n} of {len(points)} runs have one)")
    return fig


def derivatives_figure(points: list[dict[str, Any]], campaign: str) -> Figure:
    """Damping and stiffness against alpha: each run's median along the path +- its
    bootstrap SE, and classify's maximum likelihood +- SE where it was computed."""
    fig = new_figure(3.0)
    gs = grid(fig, 1, 2, bottom=0.5)
    panels = (
        (
            fig.add_subplot(gs[0]),
            "damping_total_median",
            "damping_total_median_se",
            "damping_ml",
            "damping_ml_se",
            "damping [per p_hat]",
        ),
        (
            fig.add_subplot(gs[1]),
            "stiffness_k_median",
            "dcl_dphi_total_median_se",
            "stiffness_ml",
            "stiffness_ml_se",
            "stiffness K [1/rad]",
        ),
    )
    for ax, med, med_se, ml, ml_se, label in panels:
        alpha = np.array([_value(p, "alpha_level_deg") for p in points])
        for key, se, fmt, color, name in (
            (med, med_se, "o", "C0", "median along the path"),
            (ml, ml_se, "s", "C3", "maximum likelihood"),
        ):
            y = np.array([_value(p, key) for p in points])
            e = np.array([_value(p, se) for p in points])
            ok = np.isfinite(alpha) & np.isfinite(y)
            if ok.any():
                ax.errorbar(
                    alpha[ok],
                    y[ok],
                    yerr=np.nan_to_num(e[ok]),
                    fmt=fmt,
                    ms=4,
                    color=color,
                    capsize=2,
                    lw=0.8,
                    label=name,
                )
        ax.axhline(0.0, color="0.4", lw=0.6)
        style(ax, label, "alpha level [deg]")
        if ax.get_legend_handles_labels()[0]:
            legend(ax)
    title(fig, f"{campaign}: damping and stiffness against alpha (+-1 SE)")
    return fig


def campaign_view_figures(points: list[dict[str, Any]], campaign: str) -> dict[str, Figure]:
    """The campaign page's figures (``view_<name>``) from one dict per run (its verdict
    row, ``configuration`` and the derivatives' medians)."""
    return {
        "verdicts": verdict_map(points, campaign),
        "lco": lco_figure(points, campaign),
        "derivatives": derivatives_figure(points, campaign),
    }
