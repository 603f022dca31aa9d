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
   within ``stop_margin_deg``) after swings that grew, or, the stop not reached or not
   given, the swing envelope grows by more than ``growth_factor`` over the run's second
   half at more than 3 standard errors, or the record ends while the swings still grow
   (recording stopped, safety cut: the last quarter's swings growing at > 3 SE, the
   last the largest, after growth by more than ``growth_factor`` over the run);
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
   2: turbulence-driven, not a decay), the aerodynamic damping and stiffness by maximum
   likelihood with the friction stage's bearing taken out (scalars ``*_ml``,
   :mod:`rollpipe.stages._stationary_ml`; ``not_identifiable`` where the bearing is stuck
   more than ``ml_max_stuck``), quoted in the evidence beside the model's medians: on
   turbulence-driven runs the equation-error model's damping is biased, often in sign
   (docs/IDENTIFICATION.md). The model-free resonance of the roll angle's spectrum
   (:mod:`rollpipe.physics.spectral`, scalars ``spectral_*``) is kept beside it; it
   assumes white forcing and reads low.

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
from rollpipe.physics.verdict import THRESHOLD_NAMES, Diagnosis, diagnose
from rollpipe.stages._stationary_ml import evidence as ml_evidence
from rollpipe.stages._stationary_ml import stationary_ml
from rollpipe.stages.base import Contract, StageResult, StageSpec
from rollpipe.stages.handoffs import BearingTorque, ClassifyOutcome

COLUMNS = ("wing_drop_event",)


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
    barrier_max_dip: float = option(
        0.5,
        lo=0.0,
        lo_open=True,
        hi=1.0,
        doc="a barrier's density at most this fraction of the lower of its two wells' peaks",
    )
    settle_s: float = option(
        1.0,
        lo=0.0,
        doc="a departure counts once the averaged roll stays this long in the new well [s]",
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
    ml: bool = option(
        True, doc="stationary stable runs: maximum-likelihood damping and stiffness (*_ml)"
    )
    ml_max_stuck: float = option(
        0.5, lo=0.0, hi=1.0, doc="bearing stuck more than this fraction: not_identifiable"
    )
    ml_min_duration_s: float = option(
        10.0, lo=1.0, doc="shortest stationary stretch for the maximum likelihood [s]"
    )
    ml_misfit_p: float = option(
        1e-3, lo=0.0, hi=1.0, doc="innovations whiteness p below this: estimates withheld"
    )
    ml_max_stiffness_se: float = option(
        0.30, lo=0.0, doc="stiffness SE (log scale) above this: not_identifiable, withheld"
    )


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
    k = _column(frame, "stiffness_k")
    if k is None and "dcl_dphi_total" in frame.columns:
        k = -frame["dcl_dphi_total"].to_numpy(dtype=float)
    have_partials = all(c in frame.columns for c in ("c_phi", "dcl_alphaphi", "dcl_phi"))
    partials = (
        tuple(frame[c].to_numpy(dtype=float) for c in ("c_phi", "dcl_alphaphi", "dcl_phi"))
        if have_partials
        else None
    )
    if "qbar_pa" in frame.columns:  # the column wins over the metadata (docs/RUN_FORMAT.md)
        meta = {**meta, "qbar_pa": float(np.median(frame["qbar_pa"].to_numpy(dtype=float)))}
    d = diagnose(
        frame["time_s"].to_numpy(dtype=float),
        frame["phi_rad"].to_numpy(dtype=float),
        meta,
        cfg,
        stiffness_k=k,
        stiffness_k_se=_column(frame, "dcl_dphi_total_se"),
        partials=partials,
        damping_total=_column(frame, "damping_total"),
    )
    ml: dict[str, Any] = {}
    if cfg.ml and d.verdict == "stable":
        ml = stationary_ml(
            frame,
            meta,
            d.stationary_from_s,
            upstream.get(BearingTorque) if upstream is not None else None,
            cfg.ml_max_stuck,
            cfg.ml_min_duration_s,
            cfg.ml_misfit_p,
            cfg.ml_max_stiffness_se,
        )
    out = frame.copy()
    out["wing_drop_event"] = d.event
    out["wing_drop_event_paper"] = d.paper
    scalars = {**d.scalars(), **ml, "verdict_evidence": evidence_text(d, ml)}
    # the rules' settings, for a later stage that applies them to a simulated run
    scalars["verdict_thresholds"] = {k: getattr(cfg, k) for k in THRESHOLD_NAMES}
    return StageResult(out, scalars, [])


def evidence_text(d: Diagnosis, ml: Mapping[str, Any] | None = None) -> str:
    """The verdict's evidence, one line for the verdict table."""
    if d.verdict == "divergent":
        if d.reached_stop:
            where = f"reached the roll stop {d.roll_stop_deg:g} deg"
        elif d.ended_growing:
            where = "the record ends while the swings still grow" + (
                f" (roll stop {d.roll_stop_deg:g} deg not reached)"
                if d.roll_stop_deg is not None
                else " (no roll stop given)"
            )
        elif d.roll_stop_deg is not None:
            where = f"roll stop {d.roll_stop_deg:g} deg not reached"
        else:
            where = "no roll stop given"
        if d.grown_amplitudes_deg:
            first, last = d.grown_amplitudes_deg[0], d.grown_amplitudes_deg[-1]
            rise = (
                f"swings grew from {first:.1f} to {last:.1f} deg "
                f"over {len(d.grown_amplitudes_deg)} half-cycles"
            )
        else:
            rise = "no swing before the stop"
        g, g_se = d.envelope_growth_1_s, d.envelope_growth_se_1_s
        rate = f" (envelope {g:+.2f} +- {g_se:.2f} 1/s)" if math.isfinite(g) else ""
        return f"{rise}{rate}; {where} (max |phi| {d.max_abs_roll_deg:.1f} deg)"
    if d.verdict == "wing_drop":
        deps = d.departures
        moves = ", ".join(
            f"{x.t_s:.2f} s ({x.from_level:+.1f} -> {x.to_level:+.1f} deg)" for x in deps[:6]
        )
        more = f" and {len(deps) - 6} more" if len(deps) > 6 else ""
        if not d.k_computed:
            kline = "stiffness not computed (no derivatives stage)"
        else:
            with_k = sum(1 for n in d.k_against_at_departures if n > 0)
            kline = f"K against the run within {with_k} of {len(deps)} departures"
        return (
            f"{len(deps)} departure(s) between roll wells at "
            + ", ".join(f"{v:+.1f}" for v in d.well_levels_deg)
            + f" deg: {moves}{more}; {kline}; paper's criterion at "
            f"{len(d.wing_drop_times_paper_s)} instant(s)"
        )
    amp2 = d.swing_amplitude_second_half_deg
    if d.verdict == "wing_rock":
        text = (
            f"limit cycle: amplitude {amp2:.1f} deg (CV {d.amplitude_cv:.2f}) at "
            f"{d.swing_frequency_hz:.2f} Hz (half-period CV {d.half_period_cv:.2f}) over "
            f"{d.swing_count_second_half} swings of the second half"
        )
        if d.damping_near_level is not None:
            small, large = d.damping_near_level, d.damping_at_extremes
            word = (
                "destabilising near level and damped at the extremes"
                if small > 0 > large
                else "pattern not found"
            )
            text += (
                f"; damping_total {small:+.3f} near level, {large:+.3f} at the extremes ({word})"
            )
        return text
    if d.verdict == "roll_off":
        return (
            f"sustained one-sided roll: mean {d.mean_roll_second_half_deg:+.1f} deg over the "
            f"second half, swings {amp2:.2f} deg"
        )
    text = (
        f"no sustained motion: second-half swings {amp2:.2f} deg (median), mean "
        f"{d.mean_roll_second_half_deg:+.2f} deg, std {d.std_roll_second_half_deg:.2f} deg"
    )
    spec = d.spectral
    if ml and ml.get("ml_status") == "ok":
        text += ml_evidence(ml)
    elif spec:
        text += (
            f"; spectrum: resonance {spec['spectral_frequency_hz']:.2f} Hz, zeta "
            f"{spec['spectral_zeta']:.2f}, damping_total "
            f"{spec['spectral_damping_total']:+.3f}, K {spec['spectral_stiffness_k']:.4f}"
        )
        if ml:
            text += ml_evidence(ml)
    if d.model_medians is not None:
        k_med, damp_med = d.model_medians
        text += f"; model: median K {k_med:+.4f}, damping_total {damp_med:+.4f}"
    return text


SPEC = StageSpec(
    name="classify",
    run=run,
    config_cls=ClassifyConfig,
    test_types=("free_to_roll",),
    columns={"free_to_roll": COLUMNS},
    doc="the run's verdict (wing rock, wing drop, roll-off, stable, divergent) and events",
    requires=Contract(columns=("time_s", "phi_rad")),
    provides=Contract(scalars=("verdict", "verdict_evidence")),
    verdict=(
        "verdict",
        "verdict_evidence",
        "wing_drop_times_s",
        "wing_drop_times_paper_s",
        "lco_amplitude_deg",
        "lco_frequency_hz",
        "damping_ml",
        "damping_ml_se",
        "stiffness_ml",
        "stiffness_ml_se",
        "ml_status",
    ),
    handoff=ClassifyOutcome,
)
