"""Classify's maximum-likelihood damping and stiffness on a stationary stable run.

On a turbulence-driven run equation error cannot see the damping (docs/IDENTIFICATION.md,
issue 11); maximum likelihood on the stationary stretch (from where the release transient
has died out to the end) can: the filter-error method
(:class:`rollpipe.models.coulomb_filter.CoulombFilterML`), the innovations likelihood of a
Kalman filter over the linear rig with the friction stage's bearing (Coulomb and viscous)
as a torque in its equation of motion, started from Whittle's likelihood of the linear rig
(:class:`rollpipe.models.linear_ml.LinearRollML`, whose damping is the total with the
bearing's share).
Scalars (docs/OUTPUT_FORMAT.md, classify):

- ``damping_ml``, ``damping_ml_se``: the aerodynamic ``damping_total`` (per p_hat, the
  bearing excluded) and its standard error (Cramer-Rao, plus the friction stage's Coulomb
  uncertainty through the bearing's share where it gave one);
- ``stiffness_ml``, ``stiffness_ml_se``: ``K = -dcl_dphi_total`` [1/rad];
- ``forcing_order`` (1 or 2, by likelihood ratio), ``ml_fit_p`` (goodness of fit: the
  periodograms against their law for Whittle, the innovations' whiteness for the filter;
  small means the model misses something, said in the evidence);
- ``damping_ml_total``: the rig's equivalent linear damping: ``damping_ml`` plus the
  viscous share and Booton's share of the Coulomb bearing at the record's rate spread
  (until session 10, Whittle's starting fit, which could run away);
- ``ml_method`` (``filter``), ``ml_stuck_fraction`` (the friction stage's),
  ``ml_from_s``, ``ml_duration_s``, ``ml_bearing_nm`` (the Coulomb torque used; NaN: no
  friction stage), ``ml_binding_gap`` (NaN: kept for the indirect inference of 0.4.0),
  ``ml_status``: ``ok``, ``not_identifiable: ...`` (the bearing stuck more than
  ``ml_max_stuck`` of the time: the motion then says little about the aerodynamics; or a
  resonant forcing, whose resonance and the roll mode can be exchanged),
  ``misfit: ...`` (the innovations' whiteness p below ``ml_misfit_p``: estimates withheld,
  diagnostics kept) or ``not computed: ...`` (why).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from rollpipe.models.coulomb_filter import CoulombFilterML
from rollpipe.models.linear_ml import RigConstants
from rollpipe.physics.stats import despike
from rollpipe.stages.handoffs import BearingTorque

#: innovations whiteness p-value below which a fit is withheld as a misfit (decided
#: before the session-8 grid: on seeds 40-79 only the runaway fit and one of a forcing
#: outside the model were below it, of 506 fitted)
MISFIT_P = 1e-3
#: K's standard error on the log scale above which the roll mode is ``not_identifiable``
#: (the 30 % of issue 13's gate; decided in session 10 before the grid on seeds 200-279).
#: Cramer-Rao describes an estimator only where the likelihood is quadratic over its
#: confidence set; a heavily damped roll mode (zeta near 1: nearly two real poles) can trade
#: places with the forcing's pole, and its likelihood is then flat over a factor 4 in K:
#: session 9's D -0.5 cell had four fits at 3.8-4.5x K (with D 2x) preferred by their
#: records, and the same without a bearing at D -0.7, so it is the mode, not the bearing
MAX_STIFFNESS_LOG_SE = 0.30
RIG_KEYS = ("ixx_kgm2", "qbar_pa", "area_m2", "span_m", "velocity_mps")
NAN_SCALARS = {
    "damping_ml": math.nan,
    "damping_ml_se": math.nan,
    "stiffness_ml": math.nan,
    "stiffness_ml_se": math.nan,
    "forcing_order": None,
    "ml_fit_p": math.nan,
    "damping_ml_total": math.nan,
    "ml_method": None,
    "ml_stuck_fraction": math.nan,
    "ml_binding_gap": math.nan,
    "ml_stiffness_log_se": math.nan,
}


def stationary_ml(
    frame: pd.DataFrame,
    meta: Mapping[str, Any],
    start_s: float | None,
    bearing: BearingTorque | None,
    max_stuck: float,
    min_duration_s: float,
    misfit_p: float = MISFIT_P,
    max_stiffness_se: float = MAX_STIFFNESS_LOG_SE,
) -> dict[str, Any]:
    """The ``*_ml`` scalars of one stationary stable run (module doc)."""
    out: dict[str, Any] = dict(NAN_SCALARS)
    out.update(ml_from_s=math.nan, ml_duration_s=math.nan)
    missing = [k for k in RIG_KEYS if meta.get(k) is None]
    if missing:
        return {**out, "ml_status": f"not computed: metadata key '{missing[0]}' missing"}
    if "cl_balance" not in frame.columns:
        return {**out, "ml_status": "not computed: no cl_balance column (ingest)"}
    stick = bearing.stick_fraction if bearing else None
    if stick is not None and stick > max_stuck:
        return {
            **out,
            "ml_status": f"not_identifiable: the bearing is stuck {stick:.0%} of the time "
            f"(friction stage; more than {max_stuck:.0%})",
        }
    if start_s is None:
        return {
            **out,
            "ml_status": "not computed: not stationary (the halves' spreads differ by more "
            "than 2x: a decay or a transient, not a turbulence-driven record)",
        }
    t = frame["time_s"].to_numpy(dtype=float)
    keep = t >= start_s
    dur = float(t[keep][-1] - t[keep][0]) if keep.sum() > 1 else 0.0
    out.update(ml_from_s=float(start_s), ml_duration_s=dur)
    if dur < min_duration_s:
        return {
            **out,
            "ml_status": f"not computed: stationary stretch {dur:.1f} s < {min_duration_s:g} s",
        }
    rig = RigConstants.from_meta(dict(meta))
    ixx = float(meta["ixx_kgm2"])
    load = None
    if "radial_load_n" in frame.columns:
        n = frame["radial_load_n"].to_numpy(dtype=float)[keep]
        load = float(np.nanmedian(np.abs(n))) if np.isfinite(n).any() else None
    f_nm = bearing.coulomb_torque_nm(load) if bearing else 0.0
    visc = max(bearing.viscous_nms or 0.0, 0.0) if bearing else 0.0
    phi = frame["phi_rad"].to_numpy(dtype=float)[keep]
    cl = despike(frame["cl_balance"].to_numpy(dtype=float)[keep])
    try:
        ml = CoulombFilterML().fit(t[keep], phi, cl, rig, f_nm / ixx, visc / ixx)
    except (ValueError, np.linalg.LinAlgError, FloatingPointError) as exc:
        return {**out, "ml_status": f"not computed: {exc}"}
    if not (math.isfinite(ml.damping_se_) and ml.damping_se_ > 0):
        return {
            **out,
            "ml_status": "not computed: the likelihood's information matrix is singular at "
            "its optimum (no standard errors)",
        }
    out.update(ml.summary())
    # the identifiability gate's statistic, kept where the estimates are withheld
    out["ml_stiffness_log_se"] = float(ml.stiffness_log_se_)
    status = gate(ml, misfit_p, max_stiffness_se)
    if status != "ok":
        return _withheld(out, status)
    out["ml_stuck_fraction"] = float(stick) if stick is not None else math.nan
    out["ml_bearing_nm"] = f_nm if bearing is not None else math.nan
    if f_nm > 0 and bearing is not None:
        # the Coulomb torque's own uncertainty, through the bearing's share of the total
        f_se = bearing.coulomb_torque_se_nm(load)
        share = ml.coulomb_share_per_rad_s2_ / ixx
        out["damping_ml_se"] = math.hypot(ml.damping_se_, share * f_se)
    return {**out, "ml_status": "ok"}


def gate(ml: CoulombFilterML, misfit_p: float, max_stiffness_se: float) -> str:
    """``ok``, or why the filter's estimates are withheld (in this order: not converged; a
    misfit; two islands; a stiffness too broad)."""
    if not ml.converged_:
        return "not computed: the filter's likelihood did not converge"
    # a misfit is said, not hidden: innovations this far from white mean the model misses
    # what drives the record (a runaway order-2 optimum, K 8.2x, had p 0 and status ok)
    if ml.whiteness_p_ < misfit_p:
        return (
            f"misfit: the filter's innovations are not white (Ljung-Box p "
            f"{ml.whiteness_p_:.2g} < {misfit_p:g}): the linear rig model misses something"
        )
    # two stiffnesses the record cannot tell apart (CoulombFilterML.exchanged_)
    if ml.exchanged_ is not None:
        return f"not_identifiable: {ml.ambiguity_}"
    # a likelihood too broad in K for a standard error to mean anything (MAX_STIFFNESS_LOG_SE)
    if ml.stiffness_log_se_ > max_stiffness_se:
        lo, hi = ml.stiffness_interval_
        return (
            f"not_identifiable: the stiffness is known only within a factor {hi / lo:.1f} "
            f"(95 % set K {lo:.4g} to {hi:.4g}, log SE {ml.stiffness_log_se_:.2f} > "
            f"{max_stiffness_se:g}): a heavily damped roll mode (zeta {ml.damping_ratio_:.2f}) "
            "and the forcing's pole are not told apart"
        )
    return "ok"


def _withheld(out: dict[str, Any], status: str) -> dict[str, Any]:
    """The fit's diagnostics with its estimates left out, and the status saying why."""
    estimates = (
        "damping_ml",
        "damping_ml_se",
        "stiffness_ml",
        "stiffness_ml_se",
        "damping_ml_total",
    )
    return {**out, **dict.fromkeys(estimates, math.nan), "ml_status": status}


def evidence(ml: Mapping[str, Any]) -> str:
    """The ML's clause of a stable run's evidence ('' where it was not computed)."""
    status = str(ml.get("ml_status") or "")
    if not status:
        return ""
    if status != "ok":
        return f"; maximum likelihood {status}"
    f_nm = ml.get("ml_bearing_nm")
    if f_nm is None or not math.isfinite(f_nm):
        how = "no bearing known (friction stage not run): the damping includes its share"
    elif f_nm > 0:
        how = f"bearing {f_nm:.2g} N m in the rig (filter-error method)"
    else:
        how = "no bearing"
    fit = float(ml["ml_fit_p"])
    misfit = f", MISFIT (fit p {fit:.2g})" if fit < 0.01 else f", fit p {fit:.2f}"
    return (
        f"; maximum likelihood ({ml['ml_duration_s']:.0f} s stationary, {how}, forcing order "
        f"{ml['forcing_order']}{misfit}): damping_total {ml['damping_ml']:+.3f} +- "
        f"{ml['damping_ml_se']:.3f}, K {ml['stiffness_ml']:.4f} +- {ml['stiffness_ml_se']:.4f}"
    )
