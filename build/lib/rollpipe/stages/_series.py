"""Forced-oscillation series: the series id of a run and frequency responses as scalars."""

from __future__ import annotations

from typing import Any

import numpy as np

from rollpipe.physics.oscillation import FrequencyResponse


def series_id(meta: dict[str, Any]) -> str:
    """RUN_FORMAT ``series_id``, else the default key of the run's metadata.

    Default key: ``model``, ``motion``, ``motion_variable``, ``response``, ``alpha_deg``
    to 0.1 deg and ``mach`` to 0.01.
    """
    if meta.get("series_id") not in (None, ""):
        return str(meta["series_id"])
    return "_".join(
        [
            str(meta.get("model") or "model"),
            str(meta["motion"]),
            str(meta["motion_variable"]),
            str(meta["response"]),
            f"a{float(meta['alpha_deg']):.1f}",
            f"m{float(meta['mach']):.2f}",
        ]
    )


def fr_to_dict(fr: FrequencyResponse) -> dict[str, Any]:
    """JSON-able form of a frequency response (kept in the artifact's scalars)."""
    return {
        "frequency_hz": fr.frequency_hz.tolist(),
        "omega_hat": fr.omega_hat.tolist(),
        "g_re": fr.g.real.tolist(),
        "g_im": fr.g.imag.tolist(),
        "g_cov": fr.g_cov.tolist(),
        "amplitude_rad": fr.amplitude_rad.tolist(),
        "method": fr.method,
    }


def fr_from_dict(d: dict[str, Any]) -> FrequencyResponse:
    """Inverse of :func:`fr_to_dict`."""
    return FrequencyResponse(
        frequency_hz=np.asarray(d["frequency_hz"], dtype=float),
        omega_hat=np.asarray(d["omega_hat"], dtype=float),
        g=np.asarray(d["g_re"], dtype=float) + 1j * np.asarray(d["g_im"], dtype=float),
        g_cov=np.asarray(d["g_cov"], dtype=float).reshape(-1, 2, 2),
        amplitude_rad=np.asarray(d["amplitude_rad"], dtype=float),
        method=str(d.get("method", "")),
    )
