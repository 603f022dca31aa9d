"""fuzzy_fit's filter-error correction of the equation-error model (issue 12).

:class:`rollpipe.models.fuzzy_filter.FuzzyFilterML` over the whole run: the fuzzy model
tabulated on the rig, the friction stage's bearing in the equation of motion, a
Gauss-Markov forcing, and ``dK``, ``dD``, ``c0`` fitted by maximum likelihood on the
innovations. The corrected model (:func:`rollpipe.models.fuzzy_correction.plus_affine`) is
again a fuzzy model. Scalars (docs/OUTPUT_FORMAT.md, fuzzy_fit): ``fuzzy_ml_dK``,
``fuzzy_ml_dD`` and their ``_se``, ``fuzzy_ml_c0``, ``fuzzy_ml_forcing_order``,
``fuzzy_ml_fit_p``, ``fuzzy_ml_converged``, ``fuzzy_ml_stiffness``, ``fuzzy_ml_damping``
(the corrected model's medians along the run), ``fuzzy_ml_wald``, ``_dof``, ``_p`` (the
test that the correction is at most a constant, which ``auto`` reads), with the local
correction ``fuzzy_ml_knots_rad``, ``fuzzy_ml_theta``, ``fuzzy_ml_local`` and the
parameters of least squares' table projected onto its form, ``fuzzy_ml_base_theta`` (the
corrected model is that form with the sum of the two), and
``fuzzy_ml_status`` (``ok``,
``misfit: ...``, ``not_identifiable: ...`` or ``not computed: ...``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from rollpipe.models import local_correction
from rollpipe.models.fuzzy import FuzzyModel
from rollpipe.models.fuzzy_correction import plus_affine, plus_local
from rollpipe.models.fuzzy_filter import FuzzyFilterML, _interp
from rollpipe.models.linear_ml import RigConstants
from rollpipe.models.local_correction import LocalCorrection
from rollpipe.models.replay import TabulatedAero
from rollpipe.physics.stats import despike
from rollpipe.stages.handoffs import BearingTorque

META_KEYS = ("ixx_kgm2", "qbar_pa", "area_m2", "span_m", "velocity_mps", "theta_deg")
COLUMNS = ("time_s", "phi_rad", "p_rad_s", "cl_balance")
#: the inputs that carry the correction (K on the roll angle, D on the rate)
CARRIERS = ("phi_rad", "p_hat")


def ml_correction(
    model: FuzzyModel,
    frame: pd.DataFrame,
    meta: Mapping[str, Any],
    bearing: BearingTorque | None,
    max_stuck: float,
    misfit_p: float,
    correction: str = "uniform",
    knot_gap_deg: float = math.degrees(local_correction.MAX_GAP),
) -> tuple[FuzzyModel | None, dict[str, Any]]:
    """(the corrected model or None, the ``fuzzy_ml_*`` scalars) of one run;
    ``correction`` ``uniform`` (one dK, dD, c0) or ``local`` (per knot at the model's
    equilibria within the data and its ends, gaps filled to ``knot_gap_deg``, the table
    projected onto the correction's form first: :mod:`rollpipe.models.local_correction`)."""
    missing = [k for k in META_KEYS if meta.get(k) is None]
    if missing:
        return None, {"fuzzy_ml_status": f"not computed: metadata key '{missing[0]}' missing"}
    absent = [c for c in COLUMNS if c not in frame.columns]
    if absent:
        return None, {"fuzzy_ml_status": f"not computed: no {absent[0]} column"}
    off = [c for c in CARRIERS if c not in model.active_features_]
    if off:
        return None, {
            "fuzzy_ml_status": f"not computed: the model has no active input {off[0]} to "
            "carry the correction"
        }
    stick = bearing.stick_fraction if bearing else None
    if stick is not None and stick > max_stuck:
        return None, {
            "fuzzy_ml_status": f"not_identifiable: the bearing is stuck {stick:.0%} of the "
            f"time (friction stage; more than {max_stuck:.0%})"
        }
    names = list(model.feature_names_)
    aero = TabulatedAero.from_model(lambda f: model.predict(f[names]), names, frame, dict(meta))
    fc, cv = bearing_rates(frame, meta, bearing)
    col = {c: frame[c].to_numpy(dtype=float) for c in COLUMNS}
    rig = RigConstants.from_meta(dict(meta))
    knots = base = None
    if correction == "local":
        knots, base, aero = local_start(
            aero, col["phi_rad"], col["p_rad_s"], rig.beta, knot_gap_deg
        )
    try:
        ml = FuzzyFilterML().fit(
            col["time_s"],
            col["phi_rad"],
            despike(col["cl_balance"]),
            col["p_rad_s"],
            aero,
            rig,
            fc,
            cv,
            knots=knots,
        )
    except (ValueError, np.linalg.LinAlgError, FloatingPointError) as exc:
        return None, {"fuzzy_ml_status": f"not computed: {exc}"}
    out = {
        **ml.summary(),
        "fuzzy_ml_stiffness": ml.stiffness_,
        "fuzzy_ml_damping": ml.damping_,
        "fuzzy_ml_correction": correction,
    }
    if knots is not None:
        out["fuzzy_ml_knots_rad"] = [float(x) for x in knots]
        out["fuzzy_ml_theta"] = [float(v) for v in ml.theta_]
        out["fuzzy_ml_base_theta"] = [float(v) for v in base]
        out["fuzzy_ml_local"] = [
            dict(zip(("dK", "dK_se", "dD", "dD_se"), ml.correction_at(x), strict=True))
            | {"phi_deg": math.degrees(x)}
            for x in knots
        ]
    if not ml.converged_:
        return None, {**out, "fuzzy_ml_status": "not computed: the likelihood did not converge"}
    if not (math.isfinite(ml.dD_se_) and ml.dD_se_ > 0):
        return None, {**out, "fuzzy_ml_status": "not computed: singular information matrix"}
    if ml.whiteness_p_ < misfit_p:
        return None, {
            **out,
            "fuzzy_ml_status": f"misfit: the filter's innovations are not white (Ljung-Box "
            f"p {ml.whiteness_p_:.2g} < {misfit_p:g})",
        }
    if knots is not None:
        corrected = plus_local(model, LocalCorrection(knots, ml.theta_, base))
    else:
        corrected = plus_affine(model, {"phi_rad": -ml.dK_, "p_hat": ml.dD_}, ml.c0_)
    return corrected, {**out, "fuzzy_ml_status": "ok"}


def local_start(
    aero: TabulatedAero,
    phi_rad,
    p_rad_s,
    beta: float,
    knot_gap_deg: float = math.degrees(local_correction.MAX_GAP),
) -> tuple[np.ndarray, np.ndarray, TabulatedAero]:
    """Where the local correction's fit starts: (its knots, the projection's parameters,
    the projected table). Knots at the table's equilibria at p = 0 within the data and at
    the data's ends, gaps filled to ``knot_gap_deg``
    (:func:`rollpipe.models.local_correction.knots_for`); the table projected onto the
    correction's form (:func:`project_table`)."""
    g = aero.phi_grid
    m0 = _interp(aero, aero.table, np.column_stack([g, np.zeros(g.size)]))
    knots = local_correction.knots_for(g, m0, phi_rad, math.radians(knot_gap_deg))
    base, projected = project_table(aero, knots, phi_rad, p_rad_s, beta)
    return knots, base, projected


def project_table(
    aero: TabulatedAero, knots, phi_rad, p_rad_s, beta: float
) -> tuple[np.ndarray, TabulatedAero]:
    """(the parameters, the table) of the local correction's form nearest ``aero``
    (:func:`rollpipe.models.local_correction.projection`): least squares over the record's
    states ``(phi, p)``, and at ``GRID_WEIGHT`` over the grid's points within the record's
    range of both (where the record never goes the projection follows the table)."""
    phi = np.asarray(phi_rad, dtype=float)
    p = np.asarray(p_rad_s, dtype=float)
    G, P = np.meshgrid(aero.phi_grid, aero.p_grid, indexing="ij")
    inside = (G >= phi.min()) & (G <= phi.max()) & (np.abs(P) <= np.max(np.abs(p)))
    gp = np.column_stack([G[inside], P[inside]])
    pts = np.vstack([np.column_stack([phi, p]), gp])
    value = _interp(aero, aero.table, pts)
    w = np.concatenate(
        [
            np.ones(phi.size),
            np.full(len(gp), local_correction.GRID_WEIGHT * phi.size / max(len(gp), 1)),
        ]
    )
    base = local_correction.projection(knots, pts[:, 0], beta * pts[:, 1], value, w)
    table, _, _ = local_correction.tables(knots, base, aero.phi_grid, aero.p_grid, beta)
    return base, TabulatedAero(aero.phi_grid, aero.p_grid, table)


def bearing_rates(
    frame: pd.DataFrame, meta: Mapping[str, Any], bearing: BearingTorque | None
) -> tuple[float, float]:
    """The bearing in the filter's equation of motion: (Coulomb ``f_c`` [rad/s^2] at the
    run's median radial load, viscous ``c_v`` [1/s]), both per the inertia; (0, 0) with
    no bearing."""
    if bearing is None:
        return 0.0, 0.0
    ixx = float(meta["ixx_kgm2"])
    load = None
    if "radial_load_n" in frame.columns:
        n = frame["radial_load_n"].to_numpy(dtype=float)
        load = float(np.nanmedian(np.abs(n))) if np.isfinite(n).any() else None
    return bearing.coulomb_torque_nm(load) / ixx, max(bearing.viscous_nms or 0.0, 0.0) / ixx


def significant(scalars: Mapping[str, Any], alpha: float) -> bool:
    """Whether the correction is more than a constant moment at size ``alpha``: the joint
    Wald test of its stiffness and damping parameters (and, local, of its values but one;
    :meth:`~rollpipe.models.fuzzy_filter.FuzzyFilterML.no_correction_test`). ``auto``:
    where it is not, least squares and ml agree and least squares is kept."""
    p = float(scalars.get("fuzzy_ml_wald_p", math.nan))
    return math.isfinite(p) and p < alpha
