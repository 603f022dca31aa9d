"""One synthetic free-to-roll run: integrate the rig, add the effects, assemble truth."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from rollpipe.physics.aero_states import GomanKhrabrovModel, LagModel
from rollpipe.physics.kinematics import ftr_alpha_beta, ftr_rates
from rollpipe.physics.rig import RigParams, rig_loads, roll_acceleration
from rollpipe.physics.rig_integrator import (
    MAX_STEP_S,
    FtrResult,
    choose_substeps,
    half_step_grid,
    simulate_ftr,
)
from rollpipe.sim import effects as fx
from rollpipe.sim.aero import model_from_spec
from rollpipe.sim.spec import spec_to_dict
from rollpipe.sim.truth import (
    decimate_series,
    equilibria,
    motion_summary,
    path_totals,
    sig,
    well_events,
)

TRUTH_SERIES_HZ = 10.0

TOTALS_DEFINITION = (
    "dcl_dphi_total = dCl_aero/dphi along the rig path (alpha, beta follow phi at fixed "
    "theta; p, alphadot, betadot and internal lag states held fixed), K = -dcl_dphi_total; "
    "damping_total = dCl_aero/dp_hat along the path (alphadot = dalpha/dphi p, betadot = "
    "dbeta/dphi p; phi and lag states fixed), p_hat = p b/2V; Cl_aero excludes "
    "turbulence and measurement noise"
)


def rig_from_spec(run: Any) -> RigParams:
    """True rig constants of a validated free-to-roll run spec."""
    r = run.rig
    return RigParams(
        theta_rad=math.radians(r.theta_deg),
        ixx_kgm2=r.ixx_kgm2,
        qbar_pa=run.flow.qbar_pa,
        area_m2=run.geometry.area_m2,
        span_m=run.geometry.span_m,
        velocity_mps=run.flow.velocity_mps,
        weight_n=r.weight_n,
        counterweight_n=r.counterweight_n,
        bearing_radius_m=r.bearing_radius_m,
        bearing_mu=r.bearing_mu,
        viscous_nms=r.viscous_nms,
        static_friction_factor=r.static_friction_factor,
        cn0=run.normal_force.cn0,
        cn_alpha=run.normal_force.cn_alpha,
        roll_stop_rad=math.radians(r.roll_stop_deg) if r.roll_stop_deg is not None else None,
        restitution=r.restitution,
    )


def _max_step(run: Any, model: Any, rig: RigParams) -> float:
    step = 1.0 / run.internal_rate_hz if run.internal_rate_hz else MAX_STEP_S
    if isinstance(model, LagModel):
        step = min(step, 0.5 * model.t_lag * rig.b_over_2v)
    if isinstance(model, GomanKhrabrovModel):
        step = min(step, 0.5 * model.tau1 * rig.b_over_2v)
    return step


def output_times(duration_s: float, rate_hz: float) -> np.ndarray:
    n = int(round(duration_s * rate_hz)) + 1
    return np.arange(n) / rate_hz


def aero_cl(model: Any, rig: RigParams, t: np.ndarray, phi: np.ndarray, p: np.ndarray, x):  # noqa: ANN001
    """Vectorised ``Cl_aero`` of a motion (no turbulence)."""
    alpha, beta = ftr_alpha_beta(phi, rig.theta_rad)
    alphadot, betadot = ftr_rates(phi, rig.theta_rad, p)
    xs = tuple(np.asarray(x)[:, i] for i in range(model.n_states))
    cl, _ = model(phi, p, alpha, beta, alphadot, betadot, t, xs)
    return np.asarray(cl, dtype=float) * np.ones_like(phi)


@dataclass(frozen=True)
class TrueMotion:
    """The true motion of a free-to-roll run spec, before any measurement effect.

    Attributes
    ----------
    rig : RigParams
        True rig constants.
    model : object
        The aerodynamic model (:mod:`rollpipe.physics.aero_states`).
    res : FtrResult
        The integrated motion, on the output grid and the fine internal grid.
    turbulence_fine, cl_aero_fine : ndarray
        Turbulence and aerodynamic ``Cl`` at the fine grid's nodes [-].
    loads_fine : dict of ndarray
        :func:`rollpipe.physics.rig.rig_loads` at the fine nodes (``friction_nm``:
        ``T_f``, 0 while stuck).
    pdot_fine : ndarray
        Roll acceleration ``phi''`` at the fine nodes [rad/s^2], from the rig equation
        (:func:`rollpipe.physics.rig.roll_acceleration`), 0 while stuck.
    """

    rig: RigParams
    model: Any
    res: FtrResult
    turbulence_fine: np.ndarray
    cl_aero_fine: np.ndarray
    loads_fine: dict[str, np.ndarray]
    pdot_fine: np.ndarray


def true_motion(run: Any, rng: np.random.Generator | None = None) -> TrueMotion:
    """Integrate a validated free-to-roll run spec (turbulence from ``rng``).

    ``rng`` defaults to the run's own turbulence stream (:func:`effects.streams`), so
    ``true_motion(run)`` is the motion :func:`simulate_ftr_run` measures.
    """
    rig = rig_from_spec(run)
    model = model_from_spec(run.aero, rig.span_m, rig.velocity_mps, run.rig.theta_deg)
    t = output_times(run.duration_s, run.sample_rate_hz)
    dt = 1.0 / run.sample_rate_hz
    sub = choose_substeps(dt, _max_step(run, model, rig))
    if rng is None:
        rng = fx.streams(run.seed)["turbulence"]
    grid_half = half_step_grid(t, sub)
    turb = fx.turbulence(
        rng, grid_half.size, float(grid_half[1] - grid_half[0]), run.effects.turbulence
    )
    res: FtrResult = simulate_ftr(
        model,
        t,
        math.radians(run.initial.phi_deg),
        math.radians(run.initial.p_deg_s),
        rig,
        forcing=(grid_half, turb),
        substeps=sub,
    )
    turb_fine = turb[::2]
    cl_fine = aero_cl(model, rig, res.t_fine, res.phi_fine, res.p_fine, res.x_fine)
    loads_fine = rig_loads(res.phi_fine, res.p_fine, res.stuck_fine, rig)
    pdot_fine = roll_acceleration(
        cl_fine + turb_fine, loads_fine["friction_nm"], res.stuck_fine, rig
    )
    return TrueMotion(rig, model, res, turb_fine, cl_fine, loads_fine, pdot_fine)


def simulate_ftr_run(run: Any) -> tuple[pd.DataFrame, dict[str, Any], dict[str, Any]]:
    """Frame (RUN_FORMAT columns), metadata and truth of one free-to-roll run spec."""
    rngs = fx.streams(run.seed)
    eff = run.effects
    mo = true_motion(run, rngs["turbulence"])
    rig, res = mo.rig, mo.res
    cl_fine, turb_fine, loads_fine = mo.cl_aero_fine, mo.turbulence_fine, mo.loads_fine
    t = res.t_s
    dt = 1.0 / run.sample_rate_hz
    delay = eff.time_skew.balance_delay_s
    n = t.size
    cl_balance_true = fx.delayed(t, res.t_fine, cl_fine + turb_fine, delay)
    vib = fx.structural_vibration(
        rngs["vibration"],
        n,
        dt,
        eff.vibration.rms_cl,
        eff.vibration.frequency_hz,
        eff.vibration.damping_ratio,
    )
    spikes, spike_idx = fx.spike_train(
        rngs["spikes"], n, dt, eff.spikes.rate_per_s, eff.spikes.amplitude_cl
    )
    cl_meas = (
        cl_balance_true
        + fx.white(rngs["balance_noise"], n, eff.balance_noise.rms_cl)
        + vib
        + spikes
    )
    fn_meas = fx.delayed(t, res.t_fine, loads_fine["normal_force_n"], delay) + fx.white(
        rngs["normal_force"], n, eff.normal_force_noise.rms_n
    )
    phi_deg_true = np.degrees(res.phi_rad)
    phi_meas = fx.encoder_reading(
        rngs["encoder"], phi_deg_true, eff.encoder.noise_deg, eff.encoder.resolution_deg
    )
    frame = pd.DataFrame(
        {"time_s": t, "phi_deg": phi_meas, "cl": cl_meas, "normal_force_n": fn_meas}
    )

    ixx_meta = rig.ixx_kgm2 * (1.0 + eff.inertia_error.fraction)
    meta = ftr_metadata(run, ixx_meta)
    truth = ftr_truth(run, mo, spike_idx, ixx_meta)
    return frame, meta, truth


def ftr_metadata(run: Any, ixx_meta: float) -> dict[str, Any]:
    r = run.rig
    meta: dict[str, Any] = {"run_id": run.run_id, "test_type": "free_to_roll"}
    meta.update(run.meta or {})
    meta.update({"run_id": run.run_id, "test_type": "free_to_roll"})
    meta.update(
        {
            "mach": run.flow.mach,
            "qbar_pa": run.flow.qbar_pa,
            "velocity_mps": run.flow.velocity_mps,
            "span_m": run.geometry.span_m,
            "area_m2": run.geometry.area_m2,
            "ixx_kgm2": sig(ixx_meta, 8),
            "theta_deg": r.theta_deg,
            "weight_n": r.weight_n,
            "counterweight_n": r.counterweight_n,
            "bearing_radius_m": r.bearing_radius_m,
            "bearing_mu": r.bearing_mu,
            "sample_rate_hz": run.sample_rate_hz,
        }
    )
    if r.roll_stop_deg is not None:
        meta["roll_stop_deg"] = r.roll_stop_deg
    if run.flow.reynolds is not None:
        meta["reynolds"] = run.flow.reynolds
    return meta


def ftr_truth(run: Any, mo: TrueMotion, spike_idx: np.ndarray, ixx_meta: float) -> dict[str, Any]:
    rig, model, res = mo.rig, mo.model, mo.res
    cl_fine, turb_fine, loads_fine = mo.cl_aero_fine, mo.turbulence_fine, mo.loads_fine
    sub = res.substeps
    t = res.t_s
    phi, p, x = res.phi_rad, res.p_rad_s, res.x
    totals = path_totals(model, rig.theta_rad, rig.b_over_2v, phi, p, x)
    limit = rig.roll_stop_rad if rig.roll_stop_rad is not None else math.radians(85.0)
    eq = equilibria(model, rig.theta_rad, limit)
    wells = [math.radians(e["phi_deg"]) for e in eq if e["stable"]]
    bars = [math.radians(e["phi_deg"]) for e in eq if not e["stable"]]
    events = (
        well_events(res.t_fine, res.phi_fine, wells, _barriers_between(wells, bars))
        if len(wells) >= 2
        else []
    )
    idx = decimate_series(t, TRUTH_SERIES_HZ)
    stuck = res.stuck
    cl_out = cl_fine[::sub]
    tf = loads_fine["friction_nm"][::sub]
    coulomb_nm = rig.bearing_mu * rig.bearing_radius_m * loads_fine["radial_load_n"][::sub]
    k = -totals["dcl_dphi_total"]
    sign_k = np.sign(np.median(k))
    truth: dict[str, Any] = {
        "truth_version": 1,
        "run_id": run.run_id,
        "test_type": "free_to_roll",
        "verdict": run.verdict,
        "description": run.description,
        "seed": run.seed,
        "spec": spec_to_dict(run),
        "true_parameters": {
            "ixx_kgm2": rig.ixx_kgm2,
            "ixx_kgm2_metadata": sig(ixx_meta, 8),
            "inertia_error_fraction": run.effects.inertia_error.fraction,
            "balance_delay_s": run.effects.time_skew.balance_delay_s,
            "moment_scale_nm": sig(rig.moment_scale_nm),
            "b_over_2v_s": sig(rig.b_over_2v),
            "bearing_mu": rig.bearing_mu,
            "bearing_radius_m": rig.bearing_radius_m,
            "viscous_nms": rig.viscous_nms,
            "static_friction_factor": rig.static_friction_factor,
            "cn0": rig.cn0,
            "cn_alpha": rig.cn_alpha,
        },
        "integration": {
            "method": "rk4, fixed step, Coulomb stick-slip by regula falsi",
            "internal_step_s": sig(res.step_s),
            "substeps": sub,
            "initial_state": [sig(v) for v in res.x_fine[0].tolist()],
        },
        "equilibria": [sig(e) for e in eq],
        "events": events,
        "n_events": len(events),
        "motion": sig(motion_summary(t, phi)),
        "friction": sig(
            {
                "coulomb_torque_nm_median": float(np.median(coulomb_nm)),
                "coulomb_cl_median": float(np.median(coulomb_nm) / rig.moment_scale_nm),
                "friction_rms_nm": float(np.sqrt(np.mean(tf**2))),
                "stuck_fraction": float(stuck.mean()),
                "radial_load_n_median": float(np.median(loads_fine["radial_load_n"])),
            }
        ),
        "turbulence_cl_rms_realised": sig(float(turb_fine.std())),
        "spike_times_s": sig(t[spike_idx].tolist()),
        "stop_impacts_s": sig([ti for ti, _ in res.stop_impacts][:200]),
        "totals": {
            "definition": TOTALS_DEFINITION,
            "dcl_dphi_total_median": sig(float(np.median(totals["dcl_dphi_total"]))),
            "damping_total_median": sig(float(np.median(totals["damping_total"]))),
            "stiffness_k_median": sig(float(np.median(k))),
            "fraction_k_against_run": sig(float(np.mean(np.sign(k) == -sign_k))),
            "series_rate_hz": TRUTH_SERIES_HZ,
            "series": {
                "time_s": sig(t[idx].tolist()),
                "phi_deg": sig(np.degrees(phi[idx]).tolist()),
                "p_hat": sig((p[idx] * rig.b_over_2v).tolist()),
                "cl_aero": sig(cl_out[idx].tolist()),
                "pdot_rad_s2": sig(mo.pdot_fine[::sub][idx].tolist()),
                "dcl_dphi_total": sig(totals["dcl_dphi_total"][idx].tolist()),
                "damping_total": sig(totals["damping_total"][idx].tolist()),
            },
        },
    }
    if "dcl_dphi_quasi_steady" in totals:
        truth["totals"]["dcl_dphi_quasi_steady_median"] = sig(
            float(np.median(totals["dcl_dphi_quasi_steady"]))
        )
        truth["totals"]["series"]["dcl_dphi_quasi_steady"] = sig(
            totals["dcl_dphi_quasi_steady"][idx].tolist()
        )
    return truth


def _barriers_between(wells: list[float], bars: list[float]) -> list[float]:
    """One barrier between each pair of adjacent wells (the unstable root between)."""
    out = []
    for a, b in zip(wells[:-1], wells[1:], strict=True):
        inside = [u for u in bars if a < u < b]
        out.append(inside[0] if inside else 0.5 * (a + b))
    return out
