"""The simulator's aerodynamic model of a spec's ``aero`` section.

The models themselves (derivative, polynomial, lag, Goman-Khrabrov) are in
:mod:`rollpipe.physics.aero_states`; this module only maps a validated spec section
(docs/SIMULATOR.md) onto one of them.
"""

from __future__ import annotations

import math
from typing import Any

from rollpipe.physics.aero_states import (
    DerivativeModel,
    GomanKhrabrovModel,
    LagModel,
    PolynomialModel,
)


def _derivative_from_spec(aero: Any, b_over_2v: float, theta_deg: float) -> DerivativeModel:
    ref = aero.alpha_ref_deg if aero.alpha_ref_deg is not None else theta_deg
    return DerivativeModel(
        b_over_2v=b_over_2v,
        alpha_ref_rad=math.radians(ref),
        cl0=aero.cl0,
        cl_beta=tuple(aero.cl_beta),
        cl_beta3=aero.cl_beta3,
        cl_beta5=aero.cl_beta5,
        cl_alpha_phi=aero.cl_alpha_phi,
        cl_p=aero.cl_p,
        cl_betadot=aero.cl_betadot,
        cl_betadot_beta2=aero.cl_betadot_beta2,
        cl_alphadot=aero.cl_alphadot,
    )


def model_from_spec(aero: Any, span_m: float, velocity_mps: float, theta_deg: float) -> Any:
    """Build the aero model of a validated ``aero`` spec section."""
    k = span_m / (2.0 * velocity_mps)
    if aero.model == "polynomial":
        return PolynomialModel(k, aero.cl0, aero.a1, aero.a2, aero.a3, aero.a4, aero.a5)
    attached = _derivative_from_spec(aero, k, theta_deg)
    if aero.model == "derivative":
        return attached
    if aero.model == "lag":
        sat = math.radians(aero.beta_sat_deg) if aero.beta_sat_deg is not None else None
        return LagModel(attached, aero.c_sep, aero.t_lag, sat)
    if aero.model == "goman_khrabrov":
        return GomanKhrabrovModel(
            attached,
            aero.c_gk,
            math.radians(aero.alpha_star_deg),
            math.radians(aero.width_deg),
            aero.k_beta,
            aero.eta_p,
            aero.tau1,
            aero.tau2,
        )
    raise AssertionError(aero.model)  # pragma: no cover
