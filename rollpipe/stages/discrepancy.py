"""Stage ``discrepancy``: simulate the identified model, name what it lacks, measure the gain.

DOMAIN.md, "Simulation, discrepancy and extension". Needs ``fuzzy_fit`` (target
``cl_balance``) upstream.

1. **Show.** The baseline is the fuzzy model of ``cl_balance`` in an ideal rig (the
   stated inertia, no friction, balance and encoder in step). It is simulated
   (:mod:`rollpipe.models.replay`) over consecutive windows of ``window_periods``
   dominant periods (at least ``min_window_s``), each restarted from the measured
   ``(phi, p)``, and over the whole run: roll-angle RMS error per window, and the
   whole run's swing amplitude, frequency and mean roll against the measurement.
2. **Name the cause.** The rig candidates (bearing friction, inertia error, time skew
   between balance and encoder) are tested on the balance-vs-inertia identity
   (:mod:`rollpipe.physics.identity`), which the aerodynamic model does not enter:
   a candidate is considered when its term is significant (``t_min``).
3. **Extend** the baseline with the candidate (friction torque in the rig, the
   corrected inertia, or the model refitted on the balance shifted by the skew).
4. **Measure the gain** on data the fit did not see: the run is cut into ``n_blocks``
   contiguous time blocks; for each block the candidate's parameter comes from the
   identity on the other blocks, the aerodynamic model is refitted on their points, and
   the baseline and the extension are scored on the block. The score (``score``, auto:
   since session 18 the innovations wherever the filter's baseline fits): the extended
   Kalman filter's innovations log-likelihood of the block, the filter fitted on the
   other blocks (:mod:`rollpipe.models.loop_innovations`; the bearing's Coulomb term
   fitted by it in each fold, gated by its training likelihood), ``gain_nats`` and
   ``gain_pct = 100 (1 - exp(-gain_nats / n))``; where the filter cannot be fitted (or
   ``score: replay``), window replays, ``gain_pct = 100 (1 - SSE_ext / SSE_base)`` over
   all held-out windows. A candidate is accepted if the gain exceeds the
   one-sided critical value of Student's t (the blocks less one degrees of freedom,
   level ``gain_alpha``) times its standard error over the blocks, and
   ``min_gain_pct`` (replay) or ``min_gain_nats`` (innovations). Where two or more are
   accepted, each is also scored by what it adds to the others (the joint extension
   against the one without it: a drop-one gain, same test; a rival, a candidate that
   did not pass but whose block gains the best's do not beat, joins it); the cause is the accepted
   candidate with the largest gain among those that add, ``confounded`` where none adds
   to the others, ``none`` where nothing is accepted.
5. **Label what it cannot name.** A named cause whose parameter's relative standard
   error exceeds ``max_value_se`` is ``not_identifiable``. The accepted model (the
   baseline where nothing is accepted) is tested for adequacy, the whiteness of its
   filter innovations over the whole record at size ``adequacy_alpha``: a baseline that
   fails is ``unexplained``, and so is an accepted extension that fails unless it
   removes ``adequacy_explained`` of the baseline's misfit.

The machinery (the replayed baseline, the candidate rigs, the held-out scoring, the
spectral check) is :mod:`rollpipe.models.loop`; this stage checks its inputs, runs it
and words the verdict (``cause``, ``cause_evidence``).

Aerodynamic candidates (lag, cross-stiffness, missing variable, hysteresis) are not
tested yet: the identity is blind to them by design, and the stage says so in
``cause_evidence`` when the baseline's windows miss by more than the rig candidates
explain.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import pandas as pd

from rollpipe.errors import RunDataError
from rollpipe.models import loop as replay_loop
from rollpipe.models import loop_check
from rollpipe.models.loop_decision import LoopDiagnosis, diagnose_run
from rollpipe.options import option
from rollpipe.physics.verdict import SavedThresholds, diagnose
from rollpipe.stages.base import Contract, StageResult, StageSpec
from rollpipe.stages.handoffs import ClassifyOutcome, FittedFuzzy, IngestSummary, Upstream

COLUMNS = ("phi_replay_rad", "phi_window_rad", "window_error_deg")


@dataclass(frozen=True)
class DiscrepancyConfig:
    """Settings of the discrepancy loop (module doc)."""

    #: keys of earlier versions, and what replaced them (the config error says so)
    RENAMED: ClassVar[dict[str, str]] = {
        "n_se": "gain_alpha (since session 14 the gain's test is Student's t over the "
        "blocks at this one-sided level, e.g. 0.025)",
        "confounded_corr": "nothing (since session 14 confounded is decided by drop-one "
        "gains of jointly fitted candidates)",
    }

    window_periods: float = option(
        4.0, lo=0.5, hi=100.0, doc="replay window length in dominant periods"
    )
    min_window_s: float = option(1.0, lo=0.05, doc="shortest replay window [s]")
    n_blocks: int = option(5, lo=2, hi=50, doc="held-out time blocks for the gain")
    cutoff_factor: float = option(
        3.0, lo=1.0, hi=50.0, doc="identity low-pass corner in dominant frequencies"
    )
    t_min: float = option(2.0, lo=0.0, doc="identity t-statistic for a rig term to be a candidate")
    score: str = option(
        "auto",
        choices=("auto", "replay", "innovations"),
        doc="held-out score of the candidates: window replays, the filter's innovations "
        "likelihood, or auto (the innovations wherever the filter's baseline can be "
        "fitted, the replay where it cannot)",
    )
    min_gain_pct: float = option(
        5.0,
        lo=0.0,
        hi=100.0,
        doc="smallest held-out replay gain that accepts an extension [%] (replay score)",
    )
    min_gain_nats: float = option(
        10.0,
        lo=0.0,
        doc="smallest held-out log-likelihood gain that accepts an extension [nats] "
        "(innovations score)",
    )
    gain_alpha: float = option(
        0.025,
        lo=0.0,
        lo_open=True,
        hi=0.5,
        doc="one-sided level of the held-out gain's t test over the blocks",
    )
    max_value_se: float = option(
        0.3,
        lo=0.0,
        lo_open=True,
        doc="a named cause whose parameter's relative standard error exceeds this is "
        "not_identifiable",
    )
    adequacy_alpha: float = option(
        0.01,
        lo=0.0,
        hi=0.5,
        doc="size of the adequacy test (the accepted model's innovation whiteness); a "
        "model that fails it is unexplained (0: never)",
    )
    adequacy_lags: int = option(20, lo=1, hi=500, doc="Ljung-Box lags of the adequacy test")
    adequacy_explained: float = option(
        0.9,
        lo=0.0,
        hi=1.0,
        doc="an accepted extension that fails the adequacy test is still named where it "
        "removes at least this fraction of the baseline's excess Ljung-Box statistic",
    )
    iv_delay_s: float = option(
        0.15,
        lo=0.0,
        lo_open=True,
        doc="the estimators' check: instrument delay of the IV refit [s]",
    )


def run(
    frame: pd.DataFrame,
    meta: dict[str, Any],
    cfg: DiscrepancyConfig,
    upstream: Upstream | None = None,
) -> StageResult:
    """Replay, diagnose, extend and score one run (module doc)."""
    upstream = upstream or Upstream()
    fz = upstream.require(FittedFuzzy, "discrepancy", "fuzzy_fit")
    if fz.target != "cl_balance":
        raise RunDataError(
            "stages.discrepancy: expected fuzzy_fit target 'cl_balance' (the baseline is the "
            f"model of the balance in an ideal rig), found '{fz.target}'"
        )
    for name in ("time_s", "phi_rad", "p_rad_s", "cl_balance", "qbar_pa"):
        if name not in frame.columns:
            raise RunDataError(f"stages.discrepancy: expected column '{name}', missing")
    model = fz.model_for(frame)
    ingest = upstream.get(IngestSummary)
    f_dom = float((ingest.f_dominant_hz if ingest else None) or 0.0)
    kept = fz.kept(frame)
    nodes = fz.nodes
    loop = replay_loop.ReplayLoop(frame, meta, cfg, model, kept, nodes, f_dom)
    verdict = upstream.get(ClassifyOutcome)
    ref = (
        loop_check.DampingReference(
            verdict.spectral_damping_total, verdict.damping_ml, verdict.damping_ml_se
        )
        if verdict
        else None
    )
    d = diagnose_run(loop, model, fz.estimator, ref, cfg)
    out = frame.copy()
    out["phi_replay_rad"] = d.phi_replay_rad
    out["phi_window_rad"] = d.phi_window_rad
    out["window_error_deg"] = d.window_error_col_deg
    fit = d.identity
    scalars: dict[str, Any] = {
        "cause": d.cause,
        "cause_parameter": d.parameter if d.cause not in ("none", "unexplained") else None,
        "cause_value": d.value if d.cause != "unexplained" else None,
        "cause_stderr": d.stderr if d.cause != "unexplained" else None,
        "gain_pct": d.gain_pct,
        "cause_evidence": evidence_text(d, cfg),
        "candidates": d.scored,
        "estimator_disagreement": d.estimators,
        "identity_value": fit.value if fit else None,
        "identity_se": fit.se if fit else None,
        "identity_t": fit.t_stat if fit else None,
        "identity_r2": fit.r2 if fit else None,
        "loop_score": d.score,
        "loop_adequacy": d.adequacy or None,
        "replay_window_s": d.window_s,
        "replay_window_error_deg": d.window_error_deg,
        "replay_measured": d.measured,
        "replay_baseline": d.baseline,
        "spectral_check": {k: v for k, v in d.spectral.items() if k != "text"} or None,
    }
    if d.phi_extended_rad is not None:
        out["phi_replay_ext_rad"] = d.phi_extended_rad
        # plot data: the held-out window replays the gain was computed on
        if d.phi_heldout_ext_rad is not None:
            out["phi_heldout_base_rad"] = d.phi_heldout_base_rad
            out["phi_heldout_ext_rad"] = d.phi_heldout_ext_rad
        scalars["replay_extended"] = d.extended
    fb = scalars["fed_back"] = fed_back(d, loop, model, meta, verdict)
    if fb is not None:
        scalars["cause_evidence"] += (
            f"; fed back ({fb['extension']}): replayed verdict {fb['verdict_replay_baseline']}"
            f" -> {fb['verdict_replay_extended']} (measured {fb['verdict_measured']}), "
            f"damping_total {fb['damping_total_baseline']:+.4f} -> "
            f"{fb['damping_total_extended']:+.4f}, K {fb['stiffness_baseline']:.4g} -> "
            f"{fb['stiffness_extended']:.4g}"
            + ("" if fb["aero_model_refitted"] else " (a rig cause: the aerodynamic model stands)")
        )
    return StageResult(out, scalars, [])


def evidence_text(d: LoopDiagnosis, cfg: DiscrepancyConfig) -> str:
    """The loop's evidence, one line for the verdict table (``cause_evidence``)."""
    fit = d.identity
    ident_line = (
        "identity t: " + ", ".join(f"{k} {v:.1f}" for k, v in fit.t_stat.items())
        if fit is not None
        else f"identity not computed ({d.identity_error})"
    )
    if d.accepted:
        best = d.accepted[0]
        evidence = f"{best['cause']}: {d.parameter} = {d.value:.4g} +- {d.stderr:.2g}; " + (
            _gain_words(best)
            if d.score == "innovations"
            else f"held-out replay error {-d.gain_pct:+.1f} % (+- {best['gain_se_pct']:.1f}) "
            f"over {d.n_windows} windows" + _amplitude_words(best.get("amplitude"))
        )
        ml = best.get("bearing_ml")
        if ml is not None:
            evidence += (
                f"; the bearing sized by the filter's likelihood: mu r {ml['coulomb']:.3g} +- "
                f"{ml['coulomb_se']:.2g} m, viscous {ml['viscous']:.3g} +- "
                f"{ml['viscous_se']:.2g} N m s/rad (viscous term's 2 dnll "
                f"{ml['viscous_lr']:.1f})"
                + ("" if ml["usable"] else " (below the identity's likelihood: its value kept)")
                + f" (the identity's {fit.value['coulomb']:.3g} m, {fit.value['viscous']:.3g})"
            )
        if len(d.scored) > 1:
            evidence += "; also tried " + ", ".join(
                f"{o['cause']} "
                + (
                    f"{o['gain_nats']:+.1f} nats"
                    if d.score == "innovations"
                    else f"{-o['gain_pct']:+.1f} %"
                )
                for o in d.scored
                if o is not best
            )
        added = [o for o in d.accepted if "added_gain_pct" in o]
        if added:
            evidence += "; drop-one (what each adds to the others) " + ", ".join(
                f"{o['cause']} {o['added_gain_pct']:+.1f} +- {o['added_gain_se_pct']:.1f} %"
                + (f" ({o['added_gain_nats']:+.1f} nats)" if "added_gain_nats" in o else "")
                for o in added
            )
        if d.cause == "confounded":
            evidence = (
                "confounded with "
                + d.accepted[1]["cause"]
                + " (neither adds to the other); "
                + evidence
            )
    elif d.scored:
        s = d.scored[0]
        evidence = (
            (
                f"none: best candidate {s['cause']}: {_gain_words(s)} (needs > "
                f"{cfg.min_gain_nats:g} nats"
            )
            if d.score == "innovations"
            else (
                f"none: best candidate {s['cause']} gains {s['gain_pct']:.1f} +- "
                f"{s['gain_se_pct']:.1f} % on held-out windows (needs > {cfg.min_gain_pct:g} %"
            )
        ) + f" and a one-sided t test over the blocks at {cfg.gain_alpha:g})"
    elif fit is None:
        evidence = "none: the rig candidates could not be tested"
    else:
        evidence = "none: no rig term significant on the balance-vs-inertia identity"
    if d.cause == "not_identifiable":
        b = d.accepted[0]
        evidence = (
            f"not_identifiable: {b['cause']} gains held out but its parameter's relative "
            f"standard error is {b['relative_se']:.0%} (identity or across blocks; more than "
            f"{cfg.max_value_se:.0%}); " + evidence
        )
    a = d.adequacy or {}
    if d.cause == "unexplained":
        evidence = (
            f"unexplained: the {a['model']} model's innovations are not white (Ljung-Box "
            f"p {a['p']:.2g} < {cfg.adequacy_alpha:g}; encoder p {a['encoder_p']:.2g}, balance "
            f"p {a['balance_p']:.2g}): something none of the candidates holds; " + evidence
        )
    elif a.get("p") is not None and a["p"] < cfg.adequacy_alpha:
        evidence += (
            f"; adequacy: the {a['model']} model's innovations are not white (p {a['p']:.2g}) "
            f"but it removes {a['explained']:.0%} of the baseline's misfit (p "
            f"{a['baseline_p']:.2g}); something smaller may still miss"
        )
    elif a.get("p") is not None:
        evidence += f"; adequacy: the {a['model']} model's innovations white (p {a['p']:.2g})"
    if d.cause in ("none", "unexplained") and fit is not None:
        evidence += "; what the run cannot confirm (identity, 2 SE): " + ", ".join(
            f"{c} {fit.value[term]:.3g} +- {2 * fit.se[term]:.2g}"
            for c, (_, _, term) in replay_loop.CAUSES.items()
            if c not in {x["cause"] for x in d.accepted}
        )
    if d.estimators is not None and d.estimators["passed"]:
        e = d.estimators
        evidence += (
            f"; the estimators disagree (not a cause): the instrumental-variables refit "
            f"replays {e['gain_pct']:.1f} +- {e['gain_se_pct']:.1f} % better held out, damping "
            f"{e['iv_damping']:+.4f} against least squares' {e['ls_damping']:+.4f} (turbulence "
            "in the balance drove the rate: fuzzy_fit estimator ml or auto)"
        )
    if d.spectral:
        evidence += "; " + d.spectral["text"]
    if fit is None and d.rest_fraction > 0.3:
        evidence += (
            f"; the bearing is at rest {100 * d.rest_fraction:.0f} % of the run (stick-slip: "
            "friction dominates, see the friction stage)"
        )
    evidence += (
        f"; {ident_line}; baseline window error median {np.median(d.window_error_deg):.2f} deg; "
        f"whole-run swing {d.baseline['amplitude_deg']:.1f} deg against "
        f"{d.measured['amplitude_deg']:.1f}"
    )
    if d.extended is not None:
        evidence += f" ({d.extended['amplitude_deg']:.1f} extended)"
    return evidence


def fed_back(
    d: LoopDiagnosis,
    loop: replay_loop.ReplayLoop,
    model: Any,
    meta: dict[str, Any],
    measured: ClassifyOutcome | None,
) -> dict[str, Any] | None:
    """The accepted extension fed back (issue 13): the verdict and the derivatives the
    extended model gives, beside the baseline's (None where nothing is accepted).

    The verdicts are classify's rules (the settings it used; no verdicts without
    classify upstream) on the two whole-run replays, the baseline's in the stated ideal
    rig and the extension's in the rig it identified, beside classify's verdict of the
    measurement; the derivatives are the
    path stiffness ``K`` [1/rad] and ``damping_total`` [-] medians over the kept points
    of the aerodynamic model: a skew refits it on the moved balance, a rig cause (the
    bearing, the inertia) leaves it as it is (the balance measures the aerodynamic
    moment; the cause is in the rig, and only the replay's verdict moves)."""
    if d.phi_extended_rad is None or not d.accepted:
        return None
    v_base = v_ext = None
    if measured is not None and measured.thresholds:
        cfg = SavedThresholds(measured.thresholds)
        rig_meta = {**meta, "qbar_pa": loop.meta["qbar_pa"]}
        v_base = diagnose(loop.t, d.phi_replay_rad, rig_meta, cfg).verdict
        v_ext = diagnose(loop.t, d.phi_extended_rad, rig_meta, cfg).verdict
    cause = d.accepted[0]["cause"]
    ext_model = loop.skew_model(d.identity.value["skew"]) if cause == "time_skew" else model
    k0, d0 = loop.slopes_median(model)
    k1, d1 = loop.slopes_median(ext_model)
    return {
        "extension": cause,
        "verdict_measured": measured.verdict if measured else None,
        "verdict_replay_baseline": v_base,
        "verdict_replay_extended": v_ext,
        "stiffness_baseline": k0,
        "stiffness_extended": k1,
        "damping_total_baseline": d0,
        "damping_total_extended": d1,
        "aero_model_refitted": cause == "time_skew",
    }


def _amplitude_words(a: dict[str, Any] | None) -> str:
    """The replay's amplitude score in words (models.loop_amplitude)."""
    if a is None:
        return ""
    return (
        f", held-out limit-cycle amplitude error {-a['gain_pct']:+.1f} % "
        f"(+- {a['gain_se_pct']:.1f}; {a['gain_deg']:+.2f} deg per block)"
    )


def _gain_words(s: dict[str, Any]) -> str:
    """An innovations score in words: the held-out log-likelihood gained and the cut in
    the innovations' generalised standard deviation (models.innovation_gain)."""
    return (
        f"held-out innovations log-likelihood {s['gain_nats']:+.1f} nats (generalised "
        f"innovation sd {-s['gain_pct']:+.2f} % +- {s['gain_se_pct']:.2f})"
    )


SPEC = StageSpec(
    name="discrepancy",
    run=run,
    config_cls=DiscrepancyConfig,
    test_types=("free_to_roll",),
    columns={"free_to_roll": COLUMNS},
    doc="replay the identified model, name the rig effect it lacks, score the extension",
    requires=Contract(
        columns=("time_s", "phi_rad", "p_rad_s", "cl_balance", "qbar_pa", "theta_rad"),
        models=("fuzzy_model:cl_balance",),
    ),
    provides=Contract(scalars=("cause", "gain_pct")),
    verdict=(
        "cause",
        "cause_parameter",
        "cause_value",
        "cause_stderr",
        "gain_pct",
        "cause_evidence",
    ),
)
