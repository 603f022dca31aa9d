"""Spec building blocks of the sample campaign (``configs/synth/sample_runs.yaml``).

One source for the ~1/10-scale fighter on the free-to-roll rig at M 0.8 that tests and
benchmarks simulate; a test checks these agree with the YAML spec's defaults.
"""

from __future__ import annotations

import copy
from typing import Any

FLOW = {"mach": 0.8, "qbar_pa": 29800.0, "velocity_mps": 262.0}
GEOMETRY = {"span_m": 1.36, "area_m2": 0.465}
RIG = {
    "ixx_kgm2": 0.9,
    "weight_n": 420.0,
    "counterweight_n": 80.0,
    "bearing_radius_m": 0.04,
    "bearing_mu": 0.004,
    "viscous_nms": 0.02,
    "static_friction_factor": 1.2,
    "roll_stop_deg": 60.0,
}
NORMAL_FORCE = {"cn0": 0.02, "cn_alpha": 4.0}
#: the sample runs' measurement effects
SAMPLE_EFFECTS = {
    "turbulence": {"rms_cl": 0.0003, "bandwidth_hz": 8.0},
    "balance_noise": {"rms_cl": 0.0001},
    "vibration": {"rms_cl": 0.0006, "frequency_hz": 45.0, "damping_ratio": 0.03},
    "spikes": {"rate_per_s": 0.05, "amplitude_cl": 0.004},
    "encoder": {"noise_deg": 0.03, "resolution_deg": 0.0055},
    "normal_force_noise": {"rms_n": 20.0},
}
#: a low-noise variant (no vibration, no spikes)
LOW_NOISE_EFFECTS = {
    "turbulence": {"rms_cl": 0.0001, "bandwidth_hz": 8.0},
    "balance_noise": {"rms_cl": 0.00005},
    "encoder": {"noise_deg": 0.01, "resolution_deg": 0.0055},
}
#: wing rock driven by a positive Clbetadot at small beta (the sample run at 4.85 deg)
WING_ROCK_AERO = {
    "model": "derivative",
    "cl_beta": [-0.10],
    "cl_beta3": -20.0,
    "cl_p": -0.30,
    "cl_betadot": 4.0,
    "cl_betadot_beta2": -2060.0,
}


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def ftr_spec(
    run_id: str,
    aero: dict[str, Any] | None = None,
    effects: dict[str, Any] | None = None,
    **over: Any,
) -> dict[str, Any]:
    """One free-to-roll run spec of the sample fighter; ``over`` is merged in (deep)."""
    base = {
        "run_id": run_id,
        "test_type": "free_to_roll",
        "verdict": "stable",
        "seed": 0,
        "duration_s": 45.0,
        "sample_rate_hz": 200.0,
        "flow": FLOW,
        "geometry": GEOMETRY,
        "rig": {"theta_deg": 4.85, **RIG},
        "normal_force": NORMAL_FORCE,
        "initial": {"phi_deg": 2.0},
        "aero": WING_ROCK_AERO if aero is None else aero,
        "effects": {} if effects is None else effects,
    }
    return _merge(base, over)
