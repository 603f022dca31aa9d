"""Per-run ingest plot: roll angle with its local envelope, roll rate, local frequency."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure


def ingest_figure(frame: pd.DataFrame, title: str) -> Figure:
    """Three panels over time: phi with mean +- local amplitude, p, local frequency / k."""
    fig = Figure(figsize=(9.0, 6.5), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 1, sharex=True)
    t = frame["time_s"].to_numpy()
    if "motion_rad" not in frame.columns:  # free to roll
        phi = np.rad2deg(frame["phi_rad"].to_numpy())
        amp = np.rad2deg(frame["amp_local_rad"].to_numpy())
        axes[0].plot(t, phi, lw=0.6, color="k", label="phi (encoder)")
        dt = float(np.median(np.diff(t)))
        period = 1.0 / float(np.median(frame["freq_local_hz"]))
        window = max(3, int(round(2.0 * period / dt)))  # two periods: the running mean roll
        mean = pd.Series(phi).rolling(window, center=True, min_periods=1).mean()
        axes[0].plot(t, mean + amp, lw=0.9, color="C3", label="mean +- local amplitude")
        axes[0].plot(t, mean - amp, lw=0.9, color="C3")
        axes[0].set_ylabel("roll angle [deg]")
        axes[1].plot(t, np.rad2deg(frame["p_rad_s"]), lw=0.6, color="C0")
        axes[1].set_ylabel("roll rate p [deg/s]")
        axes[2].plot(t, frame["freq_local_hz"], lw=0.9, color="C2")
        axes[2].set_ylabel("local frequency [Hz]")
        axes[2].ticklabel_format(axis="y", useOffset=False)
        f_loc = frame["freq_local_hz"].to_numpy()
        scale = float(np.median(frame["k_local"].to_numpy() / f_loc))  # k per Hz: 2 pi b / 2V
        k_med = float(np.median(frame["k_local"]))
        axes[2].set_title(
            f"reduced frequency k = omega b/2V = {scale:.4g} x f (median k {k_med:.4g})", fontsize=9
        )
        axes[0].legend(loc="upper right", fontsize=8)
    else:
        axes[0].plot(t, np.rad2deg(frame["motion_rad"]), lw=0.6, color="k")
        axes[0].set_ylabel("motion [deg]")
        axes[1].plot(t, np.rad2deg(frame["motion_rate_rad_s"]), lw=0.6, color="C0")
        axes[1].set_ylabel("motion rate [deg/s]")
        axes[2].plot(t, frame["response"], lw=0.6, color="C2")
        axes[2].set_ylabel("response coefficient")
    axes[-1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    return fig


def ingest_figures(frame: pd.DataFrame, scalars: dict, meta: dict) -> dict[str, Figure]:
    """The ingest stage's report figure (unnamed: ``NN_ingest.png``)."""
    return {"": ingest_figure(frame, f"{meta['run_id']}: ingest")}
