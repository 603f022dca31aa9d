"""Time-domain comparison plot of the forced-oscillation models."""

from __future__ import annotations

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from rollpipe.plots._draw import fixed_margins

LABELS = {"qs": "derivative model", "atf": "transfer function"}


def holdout_figure(t, measured, predictions: dict, title: str) -> Figure:
    """Measured response and both models' simulations, with residuals below."""
    fig = Figure(figsize=(9.0, 5.5))  # fixed margins, no constrained layout: cheaper
    FigureCanvasAgg(fig)
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=[2, 1])
    fixed_margins(fig)
    top.plot(t, measured, color="k", lw=0.7, label="measured")
    for i, (name, pred) in enumerate(predictions.items()):
        top.plot(t, pred, lw=0.9, color=f"C{i}", label=LABELS.get(name, name))
        e = np.asarray(measured) - np.asarray(pred)
        rms = float(np.sqrt(np.mean(e[np.isfinite(e)] ** 2)))
        bottom.plot(t, e, lw=0.6, color=f"C{i}", label=f"{LABELS.get(name, name)} (RMS {rms:.3g})")
    top.set_ylabel("response coefficient")
    bottom.set_ylabel("residual")
    bottom.set_xlabel("time [s]")
    top.legend(fontsize=8, loc="upper right")
    bottom.legend(fontsize=8, loc="upper right")
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    return fig


def compare_figures(plot_data: dict) -> dict:
    """The compare stage's figure: one run's held-out fit (``t``, ``y``, ``preds``, ``title``)."""
    d = plot_data
    return {"time": holdout_figure(d["t"], d["y"], d["preds"], title=d["title"])}
