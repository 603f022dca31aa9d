"""Schema of the simulator spec: every key, its kind, default and range.

Each section becomes a frozen dataclass (``CLASSES``) built by
:mod:`rollpipe.sim.spec`; docs/SIMULATOR.md describes the keys.
"""

from __future__ import annotations

from dataclasses import dataclass, make_dataclass
from typing import Any

from rollpipe.physics.verdict import VERDICTS

REQUIRED = object()
TEST_TYPES = ("free_to_roll", "forced_oscillation")
AERO_MODELS = ("derivative", "polynomial", "lag", "goman_khrabrov")
#: turbulence spectra (rollpipe.sim.effects.turbulence)
TURBULENCE_SHAPES = ("first_order", "second_order")


@dataclass(frozen=True)
class F:
    """One spec field: kind, default and range.

    kind: ``num``, ``int``, ``str``, ``bool``, ``choice``, ``numlist`` (a number or a
    list of numbers, stored as a tuple), ``pair`` (two increasing numbers),
    ``section`` (a nested schema), ``sections`` (a list of them), ``mapping`` (free
    mapping, passed through).
    """

    kind: str
    default: Any = REQUIRED
    positive: bool = False
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[str, ...] = ()
    schema: str | None = None


def _f(kind: str, default: Any = REQUIRED, **kw: Any) -> F:
    return F(kind, default, **kw)


_DERIVATIVE_FIELDS: dict[str, F] = {
    "cl0": _f("num", 0.0),
    "cl_beta": _f("numlist", (0.0,)),
    "alpha_ref_deg": _f("num", None),
    "cl_beta3": _f("num", 0.0),
    "cl_beta5": _f("num", 0.0),
    "cl_alpha_phi": _f("num", 0.0),
    "cl_p": _f("num", 0.0),
    "cl_betadot": _f("num", 0.0),
    "cl_betadot_beta2": _f("num", 0.0),
    "cl_alphadot": _f("num", 0.0),
}

SCHEMAS: dict[str, dict[str, F]] = {
    "top": {
        "defaults": _f("mapping", None),
        "runs": _f("mapping", REQUIRED),  # validated by hand (a list)
        "description": _f("str", None),
    },
    "run": {
        "run_id": _f("str"),
        "test_type": _f("choice", choices=TEST_TYPES),
        "seed": _f("int", 0, minimum=0),
        "duration_s": _f("num", positive=True),
        "sample_rate_hz": _f("num", positive=True),
        "internal_rate_hz": _f("num", None, positive=True),
        "format": _f("choice", "csv", choices=("csv", "parquet")),
        "verdict": _f("choice", None, choices=VERDICTS),
        "description": _f("str", None),
        "meta": _f("mapping", None),
        "flow": _f("section", schema="flow"),
        "geometry": _f("section", schema="geometry"),
        "rig": _f("section", None, schema="rig"),
        "initial": _f("section", None, schema="initial"),
        "aero": _f("section", None, schema="aero"),
        "normal_force": _f("section", None, schema="normal_force"),
        "effects": _f("section", None, schema="effects"),
        "motion": _f("section", None, schema="motion"),
        "forcing": _f("section", None, schema="forcing"),
        "response": _f("section", None, schema="response"),
    },
    "flow": {
        "mach": _f("num", minimum=0.0),
        "qbar_pa": _f("num", None, positive=True),
        "velocity_mps": _f("num", positive=True),
        "reynolds": _f("num", None, minimum=0.0),
    },
    "geometry": {
        "span_m": _f("num", positive=True),
        "area_m2": _f("num", None, positive=True),
    },
    "rig": {
        "theta_deg": _f("num", minimum=-89.0, maximum=89.0),
        "ixx_kgm2": _f("num", positive=True),
        "weight_n": _f("num", 0.0, minimum=0.0),
        "counterweight_n": _f("num", 0.0, minimum=0.0),
        "bearing_radius_m": _f("num", 0.0, minimum=0.0),
        "bearing_mu": _f("num", 0.0, minimum=0.0),
        "viscous_nms": _f("num", 0.0, minimum=0.0),
        "static_friction_factor": _f("num", 1.0, minimum=1.0),
        "roll_stop_deg": _f("num", None, positive=True, maximum=180.0),
        "restitution": _f("num", 0.3, minimum=0.0, maximum=1.0),
    },
    "initial": {
        "phi_deg": _f("num", 0.0),
        "p_deg_s": _f("num", 0.0),
    },
    "normal_force": {
        "cn0": _f("num", 0.0),
        "cn_alpha": _f("num", 0.0),
    },
    "aero_derivative": {"model": _f("choice", choices=AERO_MODELS), **_DERIVATIVE_FIELDS},
    "aero_polynomial": {
        "model": _f("choice", choices=AERO_MODELS),
        "cl0": _f("num", 0.0),
        "a1": _f("num", 0.0),
        "a2": _f("num", 0.0),
        "a3": _f("num", 0.0),
        "a4": _f("num", 0.0),
        "a5": _f("num", 0.0),
    },
    "aero_lag": {
        "model": _f("choice", choices=AERO_MODELS),
        **_DERIVATIVE_FIELDS,
        "c_sep": _f("num"),
        "t_lag": _f("num", positive=True),
        "beta_sat_deg": _f("num", None, positive=True),
    },
    "aero_goman_khrabrov": {
        "model": _f("choice", choices=AERO_MODELS),
        **_DERIVATIVE_FIELDS,
        "c_gk": _f("num"),
        "alpha_star_deg": _f("num"),
        "width_deg": _f("num", positive=True),
        "k_beta": _f("num", 1.0),
        "eta_p": _f("num", 0.5),
        "tau1": _f("num", positive=True),
        "tau2": _f("num", 0.0, minimum=0.0),
    },
    "effects": {
        "turbulence": _f("section", None, schema="turbulence"),
        "balance_noise": _f("section", None, schema="balance_noise"),
        "vibration": _f("section", None, schema="vibration"),
        "spikes": _f("section", None, schema="spikes"),
        "encoder": _f("section", None, schema="encoder"),
        "normal_force_noise": _f("section", None, schema="normal_force_noise"),
        "time_skew": _f("section", None, schema="time_skew"),
        "inertia_error": _f("section", None, schema="inertia_error"),
    },
    "turbulence": {
        "rms_cl": _f("num", 0.0, minimum=0.0),
        "bandwidth_hz": _f("num", 5.0, positive=True),
        "shape": _f("choice", "first_order", choices=TURBULENCE_SHAPES),
        "damping_ratio": _f("num", 0.7, positive=True),  # second_order only
    },
    "balance_noise": {"rms_cl": _f("num", 0.0, minimum=0.0)},
    "vibration": {
        "rms_cl": _f("num", 0.0, minimum=0.0),
        "frequency_hz": _f("num", 40.0, positive=True),
        "damping_ratio": _f("num", 0.02, positive=True, maximum=0.5),
    },
    "spikes": {
        "rate_per_s": _f("num", 0.0, minimum=0.0),
        "amplitude_cl": _f("num", 0.0, minimum=0.0),
    },
    "encoder": {
        "noise_deg": _f("num", 0.0, minimum=0.0),
        "resolution_deg": _f("num", 0.0, minimum=0.0),
    },
    "normal_force_noise": {"rms_n": _f("num", 0.0, minimum=0.0)},
    "time_skew": {"balance_delay_s": _f("num", 0.0)},
    "inertia_error": {"fraction": _f("num", 0.0, minimum=-0.9, maximum=10.0)},
    "motion": {
        "motion": _f("choice", "sway", choices=("roll", "pitch", "yaw", "sway")),
        "variable": _f("choice", "beta_deg", choices=("beta_deg", "alpha_deg", "phi_deg")),
        "alpha_deg": _f("num"),
        "mean_deg": _f("num", 0.0),
    },
    "forcing": {
        "type": _f("choice", choices=("sine", "sweep")),
        "frequency_hz": _f("num", None, positive=True),
        "amplitude_deg": _f("num", positive=True),
        "band_hz": _f("pair", None),
        "n_frequencies": _f("int", 8, minimum=2),
        "lead_in_s": _f("num", None, minimum=0.0),
    },
    "response": {
        "column": _f("choice", "cl", choices=("cl", "cy", "cn", "cm", "cnorm", "caxial")),
        "static0": _f("num", 0.0),
        "c_att": _f("num"),
        "c_xdot": _f("num", 0.0),
        "lags": _f("sections", (), schema="lag_term"),
        "noise_rms": _f("num", 0.0, minimum=0.0),
        "motion_noise_deg": _f("num", 0.0, minimum=0.0),
    },
    "lag_term": {
        "c_sep": _f("num"),
        "t": _f("num", positive=True),
    },
}

#: Metadata keys the simulator writes itself (a run's ``meta`` may not set them).
RESERVED_META = {
    "free_to_roll": (
        "run_id test_type mach qbar_pa velocity_mps span_m area_m2 ixx_kgm2 theta_deg "
        "weight_n counterweight_n bearing_radius_m bearing_mu sample_rate_hz roll_stop_deg "
        "reynolds"
    ).split(),
    "forced_oscillation": (
        "run_id test_type mach qbar_pa velocity_mps span_m area_m2 motion motion_variable "
        "response forcing amplitude_deg alpha_deg sample_rate_hz frequency_hz frequency_band_hz"
    ).split(),
}

FTR_ONLY = ("rig", "initial", "aero", "normal_force", "effects")
FO_ONLY = ("motion", "forcing", "response")


def _make_classes() -> dict[str, type]:
    classes: dict[str, type] = {}
    for name, schema in SCHEMAS.items():
        if name == "top":
            continue
        fields = [(key, Any) for key in schema]
        cls_name = "".join(part.capitalize() for part in name.split("_")) + "Spec"
        classes[name] = make_dataclass(cls_name, fields, frozen=True)
    return classes


CLASSES = _make_classes()
