"""Stage ``friction``: bearing friction torque, ``cl_friction`` and ``cl_corr``.

Two methods (DOMAIN.md):

- ``paper``: ``bearing_mu x radius x radial load`` turned into the equivalent viscous
  torque of the local harmonic oscillation (:func:`equivalent_harmonic_friction`).
- ``inertial``: needs no bearing coefficient. On the rig
  ``Ixx phi'' - qbar S b Cl_balance = -T_f``; regress it on ``sign(p) N`` and ``p``
  (plus a constant: a balance zero offset). Both sides go through the *same* linear
  zero-phase filter S (4th-order Butterworth run forward and backward, cutoff 6x the
  dominant roll frequency; its steep roll-off keeps the balance's structural
  vibration out better than a Savitzky-Golay window of the same passband): ``phi''`` is
  the second derivative (sixth-order central differences) of ``S[phi]``, and the
  balance moment and the Coulomb regressor are filtered by S; otherwise the mismatch
  of two smoothers shows up as a fake friction (measured on a clean simulated wing
  rock: the ingest's own Savitzky-Golay ``p'`` against an S-smoothed balance gave a
  viscous coefficient 15x the truth and a negative Coulomb part). Samples where the model sticks
  (``|p|`` below ``stick_rate_deg_s``) and the filter's end windows are left out of
  the regression. Huber weights keep rare balance spikes from pulling the fit;
  standard errors are Newey-West with a bandwidth spanning the residual correlation
  time (residuals are strongly coloured).

``auto`` uses ``paper`` where ``bearing_mu`` and ``bearing_radius_m`` are in the
metadata and ``inertial`` otherwise; the inertial estimate is reported beside the
paper's whenever it can be computed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from scipy.signal import butter, sosfiltfilt

from rollpipe.errors import RunDataError
from rollpipe.options import option
from rollpipe.physics.differentiate import central_difference
from rollpipe.physics.friction import (
    coulomb_viscous_torque,
    equivalent_harmonic_friction,
    inertial_residual_torque,
)
from rollpipe.physics.kinematics import bearing_radial_load
from rollpipe.physics.stats import acf_bandwidth, hac_covariance, huber_fit, r2_score
from rollpipe.stages.base import Contract, StageResult, StageSpec
from rollpipe.stages.handoffs import BearingTorque, IngestSummary, Upstream

COLUMNS = ("radial_load_n", "friction_torque_nm", "cl_friction", "cl_corr")


@dataclass(frozen=True)
class FrictionConfig:
    """Settings of the friction stage."""

    method: str = option("auto", choices=("auto", "inertial", "paper"))
    stick_rate_deg_s: float = option(
        1.0, lo=0.0, doc="samples slower than this are 'stuck': left out of the regression"
    )
    robust: bool = option(True, doc="Huber weights against balance spikes")
    significance_z: float = option(2.0, lo=0.5, hi=10.0, doc="|estimate| / SE for 'significant'")
    stick_guard_periods: float = option(
        0.0,
        lo=0.0,
        hi=10.0,
        doc="samples within this many cutoff periods of a stuck one are left out",
    )
    filter_cutoff_factor: float = option(
        6.0, lo=1.0, hi=50.0, doc="inertial: low-pass cutoff in multiples of the dominant frequency"
    )
    filter_cutoff_hz: float | None = option(
        None, lo=0.0, lo_open=True, doc="inertial: fixed low-pass cutoff [Hz] instead"
    )


def _radial_load(frame: pd.DataFrame, meta: Mapping[str, Any]) -> tuple[np.ndarray | None, str]:
    weights = float(meta.get("weight_n") or 0.0) + float(meta.get("counterweight_n") or 0.0)
    has_fn = "normal_force_n" in frame.columns and np.isfinite(frame["normal_force_n"]).all()
    if not has_fn and weights <= 0:
        return None, "none (no normal_force_n column, no weight_n/counterweight_n)"
    fn = frame["normal_force_n"].to_numpy(dtype=float) if has_fn else 0.0
    load = bearing_radial_load(
        fn, weights, 0.0, frame["theta_rad"].to_numpy(), frame["phi_rad"].to_numpy()
    )
    return np.broadcast_to(load, (len(frame),)).astype(float), (
        "normal_force_n and weights" if has_fn else "weights only"
    )


def _cutoff_hz(frame: pd.DataFrame, upstream: Upstream, cfg: FrictionConfig) -> float:
    dt = float(np.median(np.diff(frame["time_s"].to_numpy())))
    if cfg.filter_cutoff_hz is not None:
        fc = cfg.filter_cutoff_hz
    else:
        ingest = upstream.get(IngestSummary)
        f_dom = float((ingest.f_dominant_hz if ingest else None) or 1.0)
        fc = cfg.filter_cutoff_factor * f_dom
    return float(min(fc, 0.2 / dt))  # central differences stay accurate below 0.2 fs


def inertial_estimate(
    frame: pd.DataFrame,
    meta: Mapping[str, Any],
    load: np.ndarray | None,
    cutoff_hz: float,
    cfg: FrictionConfig,
) -> dict[str, Any]:
    """Regress ``-(Ixx phi'' - qbar S b Cl)`` on filtered ``sign(p) N``, ``p`` and 1."""
    t = frame["time_s"].to_numpy()
    dt = float(np.median(np.diff(t)))
    scale = frame["qbar_pa"].to_numpy() * float(meta["area_m2"]) * float(meta["span_m"])
    sos = butter(4, cutoff_hz * 2.0 * dt, output="sos")

    def smooth(x: np.ndarray) -> np.ndarray:
        return sosfiltfilt(sos, x)

    # derivatives OF the filtered roll angle, so one linear filter S acts on every term:
    # Ixx (S phi)'' - S[qSb Cl] = -S[T_f] = -(c_c S[sign(p) N] + c_v S[p])
    p = central_difference(smooth(frame["phi_rad"].to_numpy()), dt)
    pdot = central_difference(p, dt)
    cl_s = smooth(frame["cl_balance"].to_numpy())
    y = -inertial_residual_torque(pdot, cl_s, float(meta["ixx_kgm2"]), scale)  # = S[T_f]
    n = np.ones(len(frame)) if load is None else load
    coulomb_reg = smooth(np.sign(p) * n)
    viscous_reg = p
    x = np.column_stack([coulomb_reg, viscous_reg, -np.ones(len(frame))])
    stuck = np.abs(p) < np.deg2rad(cfg.stick_rate_deg_s)
    # a stuck bearing holds whatever torque balances the aero moment, not mu r N sign(p);
    # the filter smears that into its neighbours, so keep a filter width away from it
    reach = int(np.ceil(cfg.stick_guard_periods / (cutoff_hz * dt)))
    if reach > 0 and stuck.any():
        stuck = np.convolve(stuck.astype(float), np.ones(2 * reach + 1), mode="same") > 0
    use = ~stuck
    half = int(np.ceil(3.0 / (cutoff_hz * dt))) + 4  # filter start-up at the ends
    use[:half] = False
    use[-half:] = False
    if use.sum() < 20:
        raise RunDataError(
            f"column 'phi_deg': expected motion faster than {cfg.stick_rate_deg_s:g} deg/s on at "
            f"least 20 samples for the inertial friction estimate, found {int(use.sum())}"
        )
    xu, yu = x[use], y[use]
    if cfg.robust:
        coef, resid, w = huber_fit(xu, yu)
    else:
        coef, resid, w = np.linalg.lstsq(xu, yu, rcond=None)[0], None, np.ones(use.sum())
        resid = yu - xu @ coef
    bw = acf_bandwidth(resid)
    cov = hac_covariance(xu, resid, bw, w)
    se = np.sqrt(np.diag(cov))
    corr_est = cov[0, 1] / (se[0] * se[1]) if se[0] > 0 and se[1] > 0 else float("nan")
    corr_reg = float(np.corrcoef(xu[:, 0], xu[:, 1])[0, 1])
    return {
        "coulomb": float(coef[0]),
        "coulomb_se": float(se[0]),
        "viscous": float(coef[1]),
        "viscous_se": float(se[1]),
        "offset_nm": float(coef[2]),
        "offset_se": float(se[2]),
        "corr_estimates": float(corr_est),
        "corr_regressors": corr_reg,
        "r2": r2_score(yu, xu @ coef),
        "n_used": int(use.sum()),
        "stick_fraction": float(np.mean(np.abs(p) < np.deg2rad(cfg.stick_rate_deg_s))),
        "hac_bandwidth": int(bw),
        "per_newton": load is not None,
        "p_filtered": p,
    }


def run(
    frame: pd.DataFrame,
    meta: dict[str, Any],
    cfg: FrictionConfig,
    upstream: Upstream | None = None,
) -> StageResult:
    """Friction torque, ``cl_friction = T_f/(qbar S b)`` and ``cl_corr`` (see module doc)."""
    upstream = upstream or Upstream()
    load, load_source = _radial_load(frame, meta)
    cutoff = _cutoff_hz(frame, upstream, cfg)
    has_bearing = meta.get("bearing_mu") is not None and meta.get("bearing_radius_m") is not None
    method = cfg.method if cfg.method != "auto" else ("paper" if has_bearing else "inertial")
    if method == "paper" and not has_bearing:
        raise RunDataError(
            "key 'bearing_mu': required with bearing_radius_m for friction method 'paper', missing"
        )
    if method == "paper" and load is None:
        raise RunDataError(
            "key 'weight_n': the paper's friction method needs the radial load "
            "(normal_force_n column or weight_n/counterweight_n), missing"
        )
    notes: list[str] = [f"radial load from {load_source}"]
    scale = frame["qbar_pa"].to_numpy() * float(meta["area_m2"]) * float(meta["span_m"])
    p = frame["p_rad_s"].to_numpy()
    scalars: dict[str, Any] = {"friction_method": method, "radial_load_source": load_source}
    est = None
    try:
        est = inertial_estimate(frame, meta, load, cutoff, cfg)
    except RunDataError as exc:
        if method == "inertial":
            raise
        notes.append(f"inertial estimate not computed: {exc}")
    if est is not None:
        unit = "m" if est["per_newton"] else "nm"
        scalars.update(
            {
                f"inertial_coulomb_{unit}": est["coulomb"],
                f"inertial_coulomb_{unit}_se": est["coulomb_se"],
                "inertial_viscous_nms": est["viscous"],
                "inertial_viscous_nms_se": est["viscous_se"],
                "inertial_offset_nm": est["offset_nm"],
                "inertial_offset_nm_se": est["offset_se"],
                "inertial_corr_coulomb_viscous": est["corr_estimates"],
                "inertial_corr_regressors": est["corr_regressors"],
                "inertial_r2": est["r2"],
                "inertial_n_used": est["n_used"],
                "friction_stick_fraction": est["stick_fraction"],
                "inertial_hac_bandwidth": est["hac_bandwidth"],
                "friction_filter_cutoff_hz": cutoff,
            }
        )
    if est is None:
        # the time at rest is still known, and the filter-error fits downstream gate on it
        # (a bearing stuck most of the run: not_identifiable)
        scalars["friction_stick_fraction"] = float(
            np.mean(np.abs(p) < np.deg2rad(cfg.stick_rate_deg_s))
        )
    if method == "paper":
        coulomb_m = float(meta["bearing_mu"]) * float(meta["bearing_radius_m"])
        torque = equivalent_harmonic_friction(
            p, load, coulomb_m, frame["freq_local_hz"], frame["amp_local_rad"]
        )
        scalars.update(
            {
                "friction_coulomb_m": coulomb_m,
                "friction_coulomb_m_se": None,
                "friction_viscous_nms": None,
                "friction_significant": coulomb_m > 0,
            }
        )
    else:
        c_c, c_v = est["coulomb"], est["viscous"]
        z = cfg.significance_z
        sig_c = bool(c_c > z * est["coulomb_se"])
        sig_v = bool(c_v > z * est["viscous_se"])
        key = "friction_coulomb_m" if est["per_newton"] else "friction_coulomb_nm"
        scalars.update(
            {
                key: c_c,
                f"{key}_se": est["coulomb_se"],
                "friction_viscous_nms": c_v,
                "friction_viscous_nms_se": est["viscous_se"],
                "friction_corr_coulomb_viscous": est["corr_estimates"],
                "friction_coulomb_significant": sig_c,
                "friction_viscous_significant": sig_v,
                "friction_significant": sig_c or sig_v,
            }
        )
        if est["stick_fraction"] > 0.2:
            notes.append(
                f"stick-slip: the model is stuck {est['stick_fraction']:.0%} of the time; the "
                "smoothed sign(p) acts like a viscous term and the Coulomb/viscous split is "
                "biased (on a simulated stick-slip run the Coulomb part came out at 1/3 of "
                "the truth): trust the significance, not the magnitude"
            )
        if c_c < 0 or c_v < 0:
            notes.append(
                f"negative friction estimate (coulomb {c_c:.3g}, viscous {c_v:.3g}) "
                "clipped to 0 in the torque columns"
            )
        n = np.ones(len(frame)) if load is None else load
        torque = coulomb_viscous_torque(p, n, max(c_c, 0.0), max(c_v, 0.0))
        # a stuck model: static friction balances the aerodynamic moment (up to its limit)
        stuck = np.abs(p) < np.deg2rad(cfg.stick_rate_deg_s)
        hold = np.clip(
            scale * frame["cl_balance"].to_numpy(), -max(c_c, 0.0) * n, max(c_c, 0.0) * n
        )
        torque = np.where(stuck, hold, torque)
    out = frame.copy()
    out["radial_load_n"] = np.nan if load is None else load
    out["friction_torque_nm"] = torque
    out["cl_friction"] = torque / scale
    out["cl_corr"] = out["cl_balance"] - out["cl_friction"]
    scalars["cl_friction_rms"] = float(np.sqrt(np.mean(out["cl_friction"] ** 2)))
    return StageResult(out, scalars, notes)


SPEC = StageSpec(
    name="friction",
    run=run,
    config_cls=FrictionConfig,
    test_types=("free_to_roll",),
    columns={"free_to_roll": COLUMNS},
    doc="bearing friction torque (paper's or inertial method), cl_friction, cl_corr",
    requires=Contract(
        columns=("time_s", "phi_rad", "p_rad_s", "theta_rad", "qbar_pa", "cl_balance")
    ),
    provides=Contract(scalars=("friction_coulomb_m", "friction_viscous_nms")),
    verdict=("friction_coulomb_m", "friction_viscous_nms"),
    handoff=BearingTorque,
)
