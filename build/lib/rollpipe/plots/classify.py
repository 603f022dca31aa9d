"""Report figure of the classify stage: the motion, its wells and events, and K."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from rollpipe.plots.ftr import _figure


def classify_figure(frame: pd.DataFrame, scalars: dict[str, Any], meta: dict[str, Any]):
    """Roll angle with dwell levels and departures; path stiffness with K-against points."""
    has_k = "stiffness_k" in frame.columns or "dcl_dphi_total" in frame.columns
    has_psd = scalars.get("spectral_frequency_hz") is not None
    fig, axes = _figure(2 if has_k else 1, height=2.6)
    if has_psd:
        _spectrum_inset(fig, frame, scalars)
    t = frame["time_s"].to_numpy()
    phi = np.rad2deg(frame["phi_rad"].to_numpy())
    ax = axes[0]
    ax.plot(t, phi, lw=0.6, color="k", label="roll angle")
    for level in scalars.get("well_levels_deg") or []:
        ax.axhline(level, color="C2", lw=0.6, ls=":")
    for i, ts in enumerate(scalars.get("wing_drop_times_s") or []):
        ax.axvline(ts, color="C3", lw=1.0, label="wing drop" if i == 0 else None)
    for i, ts in enumerate(scalars.get("wing_drop_times_paper_s") or []):
        ax.axvline(ts, color="C1", lw=0.6, ls="--", label="paper's criterion" if i == 0 else None)
    ax.set_ylabel("roll angle [deg]")
    ax.legend(fontsize=7, loc="upper left" if has_psd else "upper right")
    if has_k:
        k = (
            frame["stiffness_k"].to_numpy(dtype=float)
            if "stiffness_k" in frame.columns
            else -frame["dcl_dphi_total"].to_numpy(dtype=float)
        )
        axes[1].plot(t, k, lw=0.6, color="C0", label="K = -dCl/dphi along the path")
        sign = scalars.get("k_sign_of_run") or 1.0
        against = np.isfinite(k) & (k * sign < 0)
        axes[1].plot(t[against], k[against], ".", ms=2, color="C3", label="against the run")
        axes[1].axhline(0.0, color="0.4", lw=0.6)
        axes[1].set_ylabel("stiffness K [per rad]")
        axes[1].legend(fontsize=7, loc="upper right")
    fig.suptitle(f"{meta['run_id']}: {scalars.get('verdict')}", fontsize=10)
    return {"": fig}


def _spectrum_inset(fig, frame: pd.DataFrame, scalars: dict[str, Any]) -> None:  # noqa: ANN001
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
    ax = fig.axes[0].inset_axes([0.70, 0.52, 0.28, 0.42])
    ax.loglog(f[band], psd[band], lw=0.7, color="k")
    ax.loglog(f[band], res.psd(f[band]), lw=0.9, color="C3")
    ax.set_title(
        f"spectrum: {res.frequency_hz:.2f} Hz, zeta {res.zeta:.2f}, "
        f"damping {scalars['spectral_damping_total']:+.3f}",
        fontsize=6,
    )
    ax.tick_params(labelsize=5)
