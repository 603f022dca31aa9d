"""Stage ``classify``: the verdict of a free-to-roll run, with evidence and event times.

DOMAIN.md stage 6. The verdict rests on what the run *did* (the roll angle, which the
encoder measures directly) and on the totals one run determines (the path stiffness
``K = -dcl_dphi_total`` and ``damping_total`` of the derivatives stage, when it ran);
the paper's partial-derivative criterion for wing drop is computed beside it.

Motion (:mod:`rollpipe.physics.motion`), in degrees:

- swings: half-cycles between extrema with hysteresis ``swing_delta_deg``;
- wells: modes of the density (kernel ``well_bandwidth_deg``) of the roll angle
  averaged over two swing periods (at least ``window_s``), each with at least
  ``dwell_s`` spent near it and at least ``drop_min_deg`` from the next; a
  *departure* is a committed move from one well to another (the averaged roll angle
  within half the barrier-to-well distance of the new well), timed at the last
  barrier crossing of the roll angle: the simulator's definition of its truth events.

Verdicts, first that holds (DOMAIN.md precedence):

1. ``divergent``: the roll reaches the roll stop (``roll_stop_deg`` of the metadata,
   within ``stop_margin_deg``) after swings that grew, or, without a stop, the swing
   envelope grows by more than ``growth_factor`` over the run's second half at more
   than 3 standard errors;
2. ``wing_drop``: one or more departures. Evidence: the number of points with ``K``
   against the run (:func:`rollpipe.physics.wingdrop.stiffness_against_run`) within
   each departure, and the paper's instants;
3. ``wing_rock``: at least ``min_cycles`` swings in the second half with median
   amplitude at least ``wing_rock_min_amp_deg``, amplitude and half-period
   coefficients of variation at most ``wing_rock_max_cv``, envelope not growing by
   more than ``growth_factor``. Evidence: the total damping near level and near the
   extremes (a limit cycle needs it destabilising at small amplitude, damped at large);
4. ``roll_off``: mean roll over the second half at least ``roll_off_min_deg`` from
   level and larger than the swing amplitude there;
5. ``stable``. Where the record is stationary (the two halves' spreads within a factor
   2: turbulence-driven, not a decay), evidence adds the model-free resonance of the roll
   angle's spectrum
   (:mod:`rollpipe.physics.spectral`: frequency, damping ratio, and the path totals
   ``damping_total`` and ``K`` they imply, scalars ``spectral_*``) beside the model's
   medians: on turbulence-driven runs the equation-error model's damping is biased
   (docs/IDENTIFICATION.md), the spectrum's is not.

Columns: ``wing_drop_event`` (True from the barrier crossing to the commitment, for
each departure) and ``wing_drop_event_paper`` (the paper's criterion per
point). Scalars fill the verdict table: ``verdict``, ``verdict_evidence``,
``wing_drop_times_s``, ``wing_drop_times_paper_s``, ``lco_amplitude_deg``,
``lco_frequency_hz`` (wing rock only), and the metrics behind them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from rollpipe.errors import RunDataError
from rollpipe.options import option
from rollpipe.physics import motion, spectral, wingdrop
from rollpipe.stages.base import StageResult, StageSpec

COLUMNS = ("wing_drop_event",)
VERDICTS = ("divergent", "wing_drop", "wing_rock", "roll_off", "stable")


@dataclass(frozen=True)
class ClassifyConfig:
    """Thresholds of the verdicts (module doc)."""

    swing_delta_deg: float = option(
        0.5, lo=0.0, lo_open=True, hi=20.0, doc="hysteresis of a swing reversal [deg]"
    )
    window_s: float = option(
        1.0, lo=0.0, lo_open=True, doc="shortest averaging window of the dwell levels [s]"
    )
    dwell_s: float = option(
        1.0, lo=0.0, lo_open=True, doc="least time spent near a level for it to be a well [s]"
    )
    well_bandwidth_deg: float = option(
        1.0, lo=0.0, lo_open=True, doc="kernel width of the roll-angle density of the wells [deg]"
    )
    drop_min_deg: float = option(
        5.0, lo=0.0, lo_open=True, doc="least distance between two wells of a wing drop [deg]"
    )
    wing_rock_min_amp_deg: float = option(
        2.0, lo=0.0, lo_open=True, doc="smallest limit-cycle amplitude [deg]"
    )
    wing_rock_max_cv: float = option(
        0.35, lo=0.0, lo_open=True, doc="largest spread (CV) of swing amplitudes and periods"
    )
    min_cycles: int = option(5, lo=2, doc="fewest swings in the second half for a limit cycle")
    growth_factor: float = option(
        2.0, lo=1.0, lo_open=True, doc="envelope growth over the second half that is not sustained"
    )
    roll_off_min_deg: float = option(
        3.0, lo=0.0, lo_open=True, doc="mean roll of the second half that is a roll-off [deg]"
    )
    stop_margin_deg: float = option(
        2.0, lo=0.0, doc="within this of the roll stop counts as reaching it [deg]"
    )
    k_n_se: float = option(
        2.0, lo=0.0, doc="K against the run must exceed this many of its standard errors"
    )
    small_cl: float = option(
        0.005, lo=0.0, lo_open=True, doc="paper's criterion: a 'small' Cl contribution [-]"
    )
    merge_s: float = option(
        0.25, lo=0.0, doc="flagged points closer than this form one instant [s]"
    )


def _cv(x: np.ndarray) -> float:
    m = float(np.mean(x)) if x.size else 0.0
    return float(np.std(x) / m) if m > 0 else math.inf


def _column(frame: pd.DataFrame, name: str) -> np.ndarray | None:
    return frame[name].to_numpy(dtype=float) if name in frame.columns else None


def run(
    frame: pd.DataFrame,
    meta: dict[str, Any],
    cfg: ClassifyConfig,
    upstream: Mapping[str, dict] | None = None,
) -> StageResult:
    """Verdict, evidence, event times and the event columns of one run."""
    for name in ("time_s", "phi_rad"):
        if name not in frame.columns:
            raise RunDataError(f"stages.classify: expected column '{name}' (from ingest), missing")
    t = frame["time_s"].to_numpy(dtype=float)
    phi = np.rad2deg(frame["phi_rad"].to_numpy(dtype=float))
    duration = float(t[-1] - t[0])
    t_mid = float(t[0] + 0.5 * duration)
    second = t >= t_mid

    sw_all = motion.swings(t, phi, cfg.swing_delta_deg)
    sw = sw_all.select(sw_all.t >= t_mid)
    growth, growth_se = motion.envelope_growth(sw)
    growth_all, growth_all_se = motion.envelope_growth(sw_all)
    amp2 = sw.amplitude_median
    period = sw_all.period_s
    window = max(cfg.window_s, 2.0 * period) if math.isfinite(period) else cfg.window_s
    window = min(window, max(cfg.window_s, 0.25 * duration))
    dt = float(np.median(np.diff(t)))
    phi_avg = motion.moving_average(phi, max(1, int(round(window / dt))))
    wells = motion.find_wells(phi_avg, dt, cfg.well_bandwidth_deg, cfg.dwell_s, cfg.drop_min_deg)
    deps = motion.well_events(t, phi, wells.levels, wells.barriers, x_commit=phi_avg)
    mean2 = float(np.mean(phi[second]))
    max_abs = float(np.max(np.abs(phi)))

    # what the identified model says (derivatives stage), where it ran
    k = _column(frame, "stiffness_k")
    if k is None and "dcl_dphi_total" in frame.columns:
        k = -frame["dcl_dphi_total"].to_numpy(dtype=float)
    k_flags = np.zeros(t.size, dtype=bool)
    k_sign = math.nan
    if k is not None:
        k_flags, k_sign = wingdrop.stiffness_against_run(
            k, _column(frame, "dcl_dphi_total_se"), cfg.k_n_se
        )
    paper = np.zeros(t.size, dtype=bool)
    have_partials = all(c in frame.columns for c in ("c_phi", "dcl_alphaphi", "dcl_phi"))
    if have_partials:
        paper = wingdrop.paper_criterion(
            frame["c_phi"].to_numpy(dtype=float),
            frame["dcl_alphaphi"].to_numpy(dtype=float),
            frame["dcl_phi"].to_numpy(dtype=float),
            cfg.small_cl,
        )
    paper_times = [a for a, _ in wingdrop.instants(t, paper, cfg.merge_s)]

    event = np.zeros(t.size, dtype=bool)
    k_at_event = []
    for d in deps:
        event[d.leave : d.arrive + 1] = True
        k_at_event.append(int(k_flags[d.leave : d.arrive + 1].sum()))

    stop = meta.get("roll_stop_deg")
    stop = float(stop) if stop is not None else None
    reached_stop = stop is not None and max_abs >= stop - cfg.stop_margin_deg
    grown = sw_all
    if reached_stop:
        # the growth that took it there: swings before the first contact with the stop
        t_stop = float(t[np.argmax(np.abs(phi) >= stop - cfg.stop_margin_deg)])
        grown = sw_all.select(sw_all.t < t_stop)
        growth_all, growth_all_se = motion.envelope_growth(grown)
    grew = math.isfinite(growth_all) and growth_all > 3.0 * growth_all_se and growth_all > 0
    half = 0.5 * duration
    grows_fast = (
        math.isfinite(growth)
        and growth > 3.0 * growth_se
        and math.exp(growth * half) > cfg.growth_factor
    )
    sustained = (
        sw.n >= cfg.min_cycles
        and amp2 >= cfg.wing_rock_min_amp_deg
        and _cv(sw.amplitude) <= cfg.wing_rock_max_cv
        and _cv(sw.half_period) <= cfg.wing_rock_max_cv
        and not (math.isfinite(growth) and math.exp(abs(growth) * half) > cfg.growth_factor)
    )
    freq = sw.frequency_hz

    if (reached_stop and (grew or not deps)) or (stop is None and grows_fast):
        verdict = "divergent"
        where = f"reached the roll stop {stop:g} deg" if reached_stop else "no roll stop given"
        if grown.n:
            rise = (
                f"swings grew from {grown.amplitude[0]:.1f} to {grown.amplitude[-1]:.1f} deg "
                f"over {grown.n} half-cycles"
            )
        else:
            rise = "no swing before the stop"
        rate = (
            f" (envelope {growth_all:+.2f} +- {growth_all_se:.2f} 1/s)"
            if math.isfinite(growth_all)
            else ""
        )
        evidence = f"{rise}{rate}; {where} (max |phi| {max_abs:.1f} deg)"
    elif deps:
        verdict = "wing_drop"
        moves = ", ".join(
            f"{d.t_s:.2f} s ({d.from_level:+.1f} -> {d.to_level:+.1f} deg)" for d in deps[:6]
        )
        more = f" and {len(deps) - 6} more" if len(deps) > 6 else ""
        if k is None:
            kline = "stiffness not computed (no derivatives stage)"
        else:
            with_k = sum(1 for n in k_at_event if n > 0)
            kline = f"K against the run within {with_k} of {len(deps)} departures"
        evidence = (
            f"{len(deps)} departure(s) between roll wells at "
            + ", ".join(f"{v:+.1f}" for v in wells.levels)
            + f" deg: {moves}{more}; {kline}; paper's criterion at {len(paper_times)} instant(s)"
        )
    elif sustained:
        verdict = "wing_rock"
        evidence = (
            f"limit cycle: amplitude {amp2:.1f} deg (CV {_cv(sw.amplitude):.2f}) at "
            f"{freq:.2f} Hz (half-period CV {_cv(sw.half_period):.2f}) over {sw.n} swings of "
            f"the second half"
        ) + _damping_line(frame, phi, amp2)
    elif abs(mean2) >= cfg.roll_off_min_deg and abs(mean2) > amp2:
        verdict = "roll_off"
        evidence = (
            f"sustained one-sided roll: mean {mean2:+.1f} deg over the second half, swings "
            f"{amp2:.2f} deg"
        )
    else:
        verdict = "stable"
        evidence = (
            f"no sustained motion: second-half swings {amp2:.2f} deg (median), mean "
            f"{mean2:+.2f} deg, std {float(np.std(phi[second])):.2f} deg"
        )
        # the spectrum's resonance needs a stationary, turbulence-driven record (no decay)
        s1, s2 = float(np.std(phi[~second])), float(np.std(phi[second]))
        stationary = s1 > 0 and 0.5 < s2 / s1 < 2.0
        if "qbar_pa" in frame.columns:  # the column wins over the metadata (RUN_FORMAT)
            meta = {**meta, "qbar_pa": float(np.median(frame["qbar_pa"].to_numpy(dtype=float)))}
        spec = _spectral(t, frame["phi_rad"].to_numpy(dtype=float), meta) if stationary else {}
        if spec:
            evidence += (
                f"; spectrum: resonance {spec['spectral_frequency_hz']:.2f} Hz, zeta "
                f"{spec['spectral_zeta']:.2f}, damping_total "
                f"{spec['spectral_damping_total']:+.3f}, K {spec['spectral_stiffness_k']:.4f}"
            )
        if "damping_total" in frame.columns and k is not None:
            evidence += (
                f"; model: median K {float(np.nanmedian(k)):+.4f}, damping_total "
                f"{float(np.nanmedian(frame['damping_total'])):+.4f}"
            )

    if verdict != "stable":
        spec = {}
    out = frame.copy()
    out["wing_drop_event"] = event
    out["wing_drop_event_paper"] = paper
    scalars: dict[str, Any] = {
        "verdict": verdict,
        "verdict_evidence": evidence,
        "wing_drop_times_s": [round(d.t_s, 4) for d in deps] if verdict == "wing_drop" else [],
        "wing_drop_times_paper_s": [round(x, 4) for x in paper_times],
        "wing_drop_levels_deg": [[round(d.from_level, 3), round(d.to_level, 3)] for d in deps],
        "wing_drop_peaks_deg": [round(d.peak, 3) for d in deps],
        "lco_amplitude_deg": amp2 if verdict == "wing_rock" else None,
        "lco_frequency_hz": freq if verdict == "wing_rock" else None,
        "swing_amplitude_second_half_deg": amp2,
        "swing_count_second_half": sw.n,
        "envelope_growth_1_s": growth_all,
        "envelope_growth_se_1_s": growth_all_se,
        "mean_roll_second_half_deg": mean2,
        "max_abs_roll_deg": max_abs,
        "well_levels_deg": [round(float(v), 3) for v in wells.levels],
        "well_barriers_deg": [round(float(v), 3) for v in wells.barriers],
        "k_sign_of_run": k_sign,
        "k_against_fraction": float(np.mean(k_flags[np.isfinite(k)])) if k is not None else None,
        "k_against_at_departures": k_at_event,
        **spec,
    }
    return StageResult(out, scalars, [])


def _spectral(t: np.ndarray, phi: np.ndarray, meta: dict[str, Any]) -> dict[str, float]:
    """Model-free resonance of a turbulence-driven run (:mod:`rollpipe.physics.spectral`)."""
    keys = ("ixx_kgm2", "qbar_pa", "area_m2", "span_m", "velocity_mps")
    if any(meta.get(k) is None for k in keys):
        return {}
    res = spectral.resonance_fit(t, phi)
    if res is None:
        return {}
    totals = spectral.rig_totals(res, meta)
    return {
        "spectral_frequency_hz": res.frequency_hz,
        "spectral_zeta": res.zeta,
        "spectral_damping_total": totals["damping_total"],
        "spectral_damping_total_se": totals["damping_total_se"],
        "spectral_stiffness_k": totals["stiffness_k"],
        "spectral_log_amplitude": res.log_amplitude,
    }


def _damping_line(frame: pd.DataFrame, phi: np.ndarray, amp: float) -> str:
    """The total damping near level and near the extremes, for the evidence line."""
    if "damping_total" not in frame.columns:
        return ""
    damp = frame["damping_total"].to_numpy(dtype=float)
    ok = np.isfinite(damp)
    dev = np.abs(phi - np.median(phi))
    near, far = ok & (dev < 0.3 * amp), ok & (dev > 0.7 * amp)
    if near.sum() < 10 or far.sum() < 10:
        return ""
    small, large = float(np.median(damp[near])), float(np.median(damp[far]))
    pattern = small > 0 > large
    word = "destabilising near level and damped at the extremes" if pattern else "pattern not found"
    return f"; damping_total {small:+.3f} near level, {large:+.3f} at the extremes ({word})"


SPEC = StageSpec(
    name="classify",
    run=run,
    config_cls=ClassifyConfig,
    test_types=("free_to_roll",),
    columns={"free_to_roll": COLUMNS},
    doc="the run's verdict (wing rock, wing drop, roll-off, stable, divergent) and events",
)
