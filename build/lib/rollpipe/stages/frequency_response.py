"""Stage ``frequency_response``: static and dynamic derivatives of a forced-oscillation run.

Sine runs: in-phase and quadrature parts at the forcing frequency by least-squares
projection (mean and trend removed), standard errors that allow for coloured noise
(:func:`rollpipe.physics.sine.sine_frequency_response`). Sweeps (multi-sine,
Schroeder, chirp): the frequency response at the excited lines of the band by a
Fourier integral (:func:`~rollpipe.physics.sweep.sweep_frequency_response`).
Static derivative = in-phase / amplitude, dynamic = quadrature / (amplitude x
omega_hat), ``omega_hat = omega l / 2V`` with ``l = span_m``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from rollpipe.errors import RunDataError
from rollpipe.options import option
from rollpipe.physics.sine import sine_frequency_response
from rollpipe.physics.sweep import sweep_frequency_response
from rollpipe.stages._series import fr_to_dict, series_id
from rollpipe.stages.base import Contract, StageResult, StageSpec
from rollpipe.stages.handoffs import SeriesPoint


@dataclass(frozen=True)
class FrequencyResponseConfig:
    """Settings of the frequency_response stage."""

    se: str = option(
        "spectral",
        choices=("spectral", "hac", "ols"),
        doc="sine standard errors: spectral sandwich (default), Newey-West, or white noise",
    )
    detrend: bool = option(True, doc="sine: remove mean and linear trend")
    sweep_detrend: str = option("mean", choices=("mean", "linear", "none"))
    half_window: int = option(3, lo=1, hi=20, doc="sweep: lines each side for the noise estimate")


def run(
    frame: pd.DataFrame,
    meta: dict[str, Any],
    cfg: FrequencyResponseConfig,
    upstream: Mapping[str, dict] | None = None,
) -> StageResult:
    """The run's frequency response; the frame passes through unchanged."""
    t = frame["time_s"].to_numpy()
    x = frame["motion_rad"].to_numpy()
    y = frame["response"].to_numpy()
    vel, length = float(meta["velocity_mps"]), float(meta["span_m"])
    if meta["forcing"] == "sine":
        fr = sine_frequency_response(
            t,
            x,
            y,
            float(meta["frequency_hz"]),
            velocity_mps=vel,
            length_m=length,
            detrend=cfg.detrend,
            se=cfg.se,
        )
    else:
        band = meta.get("frequency_band_hz")
        fr = sweep_frequency_response(
            t,
            x,
            y,
            velocity_mps=vel,
            length_m=length,
            band_hz=tuple(band) if band else None,
            half_window=cfg.half_window,
            detrend=cfg.sweep_detrend,
        )
        if fr.frequency_hz.size == 0:
            raise RunDataError(
                f"column '{meta['motion_variable']}': expected excited frequencies in the "
                f"sweep band {band}, found none"
            )
    scalars: dict[str, Any] = {
        "series_id": series_id(meta),
        "fr": fr_to_dict(fr),
        "n_frequencies": int(fr.frequency_hz.size),
        "fr_method": fr.method,
    }
    if fr.frequency_hz.size == 1:
        scalars.update(
            static_deriv=float(fr.static_deriv[0]),
            dynamic_deriv=float(fr.dynamic_deriv[0]),
            static_se=float(fr.static_se[0]),
            dynamic_se=float(fr.dynamic_se[0]),
            omega_hat=float(fr.omega_hat[0]),
        )
    else:
        scalars["band_hz"] = [float(np.min(fr.frequency_hz)), float(np.max(fr.frequency_hz))]
    notes = []
    if meta.get("tare_run"):
        notes.append(
            f"tare_run {meta['tare_run']!r} named but not subtracted: this version does not "
            "apply wind-off inertial tares"
        )
    return StageResult(frame, scalars, notes)


SPEC = StageSpec(
    name="frequency_response",
    run=run,
    config_cls=FrequencyResponseConfig,
    test_types=("forced_oscillation",),
    doc="in-phase / quadrature parts -> static and dynamic derivatives per frequency",
    requires=Contract(columns=("time_s", "motion_rad", "response")),
    provides=Contract(scalars=("fr", "series_id")),
    verdict=("series_id",),
    handoff=SeriesPoint,
)
