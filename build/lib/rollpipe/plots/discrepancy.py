"""Report figure of the discrepancy stage: where the identified model's replay misses."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from rollpipe.plots.ftr import _figure


def discrepancy_figure(frame: pd.DataFrame, scalars: dict[str, Any], meta: dict[str, Any]):
    """Measured roll angle with the windowed and whole-run replays, and the window errors."""
    fig, axes = _figure(3, height=2.3)
    t = frame["time_s"].to_numpy()
    deg = np.rad2deg
    axes[0].plot(t, deg(frame["phi_rad"]), lw=0.7, color="k", label="measured")
    axes[0].plot(t, deg(frame["phi_window_rad"]), lw=0.6, color="C0", label="baseline, windows")
    axes[0].set_ylabel("roll angle [deg]")
    axes[0].legend(fontsize=7, loc="upper right")
    axes[1].plot(t, deg(frame["phi_rad"]), lw=0.7, color="k", label="measured")
    axes[1].plot(t, deg(frame["phi_replay_rad"]), lw=0.6, color="C0", label="baseline, whole run")
    if "phi_replay_ext_rad" in frame.columns:
        axes[1].plot(
            t,
            deg(frame["phi_replay_ext_rad"]),
            lw=0.6,
            color="C3",
            label=f"extended ({scalars.get('cause')})",
        )
    axes[1].set_ylabel("roll angle [deg]")
    axes[1].legend(fontsize=7, loc="upper right")
    axes[2].plot(t, frame["window_error_deg"], lw=1.0, color="C0")
    axes[2].set_ylabel("window RMS error [deg]")
    fig.suptitle(
        f"{meta['run_id']}: cause {scalars.get('cause')}"
        + (f", gain {scalars['gain_pct']:.1f} %" if scalars.get("gain_pct") is not None else ""),
        fontsize=10,
    )
    return {"": fig}
