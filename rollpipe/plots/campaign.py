"""Campaign-fit figure: the lateral stability derivative against angle of attack."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from rollpipe.plots._draw import fixed_margins


def campaign_figure(table: pd.DataFrame, title: str) -> Figure:
    """clbeta and its identifiability against the run's sting pitch, one colour per run."""
    fig = Figure(figsize=(9.0, 5.0))  # fixed margins, no constrained layout: cheaper
    FigureCanvasAgg(fig)
    ax, ax_id = fig.subplots(1, 2)
    fixed_margins(fig, left=0.75, bottom=0.55, wspace=0.85)
    for i, (run_id, d) in enumerate(table.groupby("run_id", sort=True)):
        theta = np.rad2deg(d["theta_rad"].to_numpy())
        ax.scatter(theta, d["clbeta"], s=3, alpha=0.3, color=f"C{i % 10}", label=run_id)
        ax_id.scatter(theta, d["clbeta_ident"], s=3, alpha=0.3, color=f"C{i % 10}")
    ax.set_xlabel("sting pitch theta (angle of attack at phi = 0) [deg]")
    ax.set_ylabel("clbeta [per rad]")
    ax_id.set_xlabel("sting pitch theta [deg]")
    ax_id.set_ylabel("identifiability of clbeta [0-1]")
    ax_id.set_ylim(-0.05, 1.05)
    ax.legend(fontsize=7, markerscale=3)
    for a in (ax, ax_id):
        a.grid(alpha=0.3)
    fig.suptitle(title)
    return fig


def campaign_figures(plot_data: dict) -> dict[str, Figure]:
    """The campaign_fit stage's figure from its ``plot_data`` (``table``, ``title``)."""
    return {"clbeta": campaign_figure(plot_data["table"], title=plot_data["title"])}
