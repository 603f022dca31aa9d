"""Report figures of the free-to-roll identification stages (the paper's Figs. 1-5)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure


def _figure(nrows: int, height: float = 2.2) -> tuple[Figure, Any]:
    fig = Figure(figsize=(9.0, 0.6 + height * nrows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(nrows, 1, sharex=True))
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    return fig, axes


def friction_figure(frame: pd.DataFrame, scalars: dict[str, Any], meta: dict[str, Any]):
    """Corrected balance moment and the friction part (paper Fig. 3a), roll angle."""
    fig, (ax, ax_phi) = _figure(2)
    t = frame["time_s"]
    ax.plot(t, frame["cl_balance"], lw=0.5, color="0.6", label="cl_balance")
    ax.plot(t, frame["cl_corr"], lw=0.6, color="C0", label="cl_corr = cl_balance - cl_friction")
    ax.plot(t, frame["cl_friction"], lw=0.8, color="C3", label="cl_friction")
    ax.set_ylabel("rolling-moment coefficient")
    ax.legend(fontsize=8, loc="upper right")
    ax_phi.plot(t, np.rad2deg(frame["phi_rad"]), lw=0.6, color="k")
    ax_phi.set_ylabel("roll angle [deg]")
    c = scalars.get("friction_coulomb_m")
    se = scalars.get("friction_coulomb_m_se")
    text = f"method {scalars.get('friction_method')}"
    if c is not None:
        text += f", mu r = {c:.3g} m" + (f" +- {se:.2g}" if se else "")
    if scalars.get("friction_viscous_nms") is not None:
        text += f", viscous {scalars['friction_viscous_nms']:.3g} N m s"
    fig.suptitle(f"{meta['run_id']}: friction ({text})", fontsize=10)
    return {"": fig}


def filter_figure(frame: pd.DataFrame, scalars: dict[str, Any], meta: dict[str, Any]):
    """Kept and removed points (paper Fig. 1) with the pass each removed point went in."""
    fig, (ax,) = _figure(1, 3.0)
    t = frame["time_s"].to_numpy()
    y = frame["cl_balance"].to_numpy()
    kept = frame["kept"].to_numpy(dtype=bool)
    ax.plot(t[kept], y[kept], ".", ms=1.5, color="C0", label=f"kept ({kept.sum()})")
    passes = frame["removed_in_pass"].to_numpy()
    for k in sorted(set(passes[~kept])):
        m = passes == k
        ax.plot(t[m], y[m], "x", ms=4, color=f"C{(k % 8) + 1}", label=f"removed in pass {k}")
    ax.set_ylabel("cl_balance")
    ax.legend(fontsize=8, loc="upper right", markerscale=2)
    fig.suptitle(f"{meta['run_id']}: model-based filter", fontsize=10)
    return {"": fig}


def fit_figure(frame: pd.DataFrame, scalars: dict[str, Any], meta: dict[str, Any]):
    """Measured coefficient and the fuzzy model (paper Fig. 2)."""
    fig, (ax, ax_r) = _figure(2)
    t = frame["time_s"]
    target = scalars.get("fuzzy_target", "cl_balance")
    ax.plot(t, frame[target], lw=0.5, color="0.5", label=target)
    ax.plot(t, frame["cl_model"], lw=0.8, color="C0", label="fuzzy model")
    ax.set_ylabel("coefficient")
    ax.legend(fontsize=8, loc="upper right")
    ax_r.plot(t, frame[target] - frame["cl_model"], lw=0.5, color="C3")
    ax_r.set_ylabel("residual")
    r2 = scalars.get("fit_r2")
    r2h = scalars.get("fit_r2_heldout")
    title = f"{meta['run_id']}: fuzzy model"
    if r2 is not None:
        title += f" (R^2 {r2:.3f}" + (f", held-out {r2h:.3f}" if r2h is not None else "") + ")"
    fig.suptitle(title, fontsize=10)
    return {"": fig}


def derivatives_figure(frame: pd.DataFrame, scalars: dict[str, Any], meta: dict[str, Any]):
    """Roll derivatives (paper Fig. 4), contributions (Fig. 5) and the path totals."""
    fig, axes = _figure(4)
    t = frame["time_s"]
    med = scalars.get("ident_median") or {}

    def label(name: str, text: str) -> str:
        value = med.get(name)
        if value is None:
            return text
        return f"{text} (ident {value:.2f}{': not fixed by the data' if value < 0.2 else ''})"

    axes[0].plot(t, frame["clp"], lw=0.6, label=label("clp", "Clp"))
    axes[0].plot(t, frame["clp_osc"], lw=0.6, label=label("clp_osc", "(Clp)osc"))
    axes[0].set_ylabel("damping [per p_hat]")
    axes[1].plot(t, frame["clbeta"], lw=0.6, label=label("clbeta", "Clbeta"))
    axes[1].plot(t, frame["c_phi"], lw=0.6, label=label("c_phi", "C_phi (Eq. 4)"))
    axes[1].set_ylabel("stiffness [per rad]")
    axes[2].plot(t, frame["dcl_phi"], lw=0.6, label="dCl_phi")
    axes[2].plot(t, frame["dcl_alphaphi"], lw=0.6, label="dCl_alphaphi")
    axes[2].plot(t, frame["dcl_osc"], lw=0.6, label="dCl_osc")
    axes[2].set_ylabel("contribution to Cl")
    axes[3].plot(
        t,
        frame["dcl_dphi_total"],
        lw=0.7,
        label=label("dcl_dphi_total", "dCl/dphi along the path (= -K)"),
    )
    axes[3].plot(t, frame["damping_total"], lw=0.7, label=label("damping_total", "total damping"))
    axes[3].axhline(0.0, color="0.4", lw=0.6)
    axes[3].set_ylabel("totals (determined)")
    for ax in axes:
        ax.legend(fontsize=7, loc="upper right")
    ident = ", ".join(
        f"{k} {med[k]:.2f}"
        for k in ("clbeta", "clp", "dcl_dphi_total", "damping_total")
        if k in med
    )
    fig.suptitle(
        f"{meta['run_id']}: roll derivatives (median identifiability: {ident})", fontsize=10
    )
    return {"": fig}
