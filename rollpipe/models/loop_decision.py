"""The discrepancy loop's diagnosis of one run: replay, candidates, decision (no text).

:func:`diagnose_run` runs the loop (:class:`~rollpipe.models.loop.ReplayLoop`) the way
the ``discrepancy`` stage configures it and returns a :class:`LoopDiagnosis`; the stage
words its evidence (``stages.discrepancy.evidence_text``). Angles of the replays in
radians, window errors in degrees, gains in percent of the baseline's held-out replay
error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rollpipe.models import loop as replay_loop
from rollpipe.models import loop_check
from rollpipe.models.blocks import block_spread, critical_t
from rollpipe.models.loop_amplitude import AmplitudeScore
from rollpipe.models.loop_innovations import InnovationLoop
from rollpipe.models.replay import replay_run
from rollpipe.physics.identity import IdentityFit
from rollpipe.physics.motion import second_half_summary


@dataclass
class LoopDiagnosis:
    """What the loop found on one run."""

    cause: str  #: a candidate's name, ``confounded`` or ``none``
    parameter: str | None  #: the named cause's parameter (e.g. ``friction_coulomb_m``)
    value: float | None  #: its value (the identity's estimate)
    stderr: float | None  #: its standard error
    gain_pct: float | None  #: held-out replay error cut by the accepted extension [%]
    scored: list[dict[str, Any]]  #: every candidate's held-out score, best first
    accepted: list[dict[str, Any]]  #: those that passed the gain and SE thresholds
    identity: IdentityFit | None  #: balance-vs-inertia identity (None: not computable)
    identity_error: str  #: why the identity could not be computed
    #: the estimators' disagreement where least squares made the model: the IV refit's
    #: held-out score with ``iv_damping`` and ``ls_damping`` (damping_total medians) and
    #: ``passed`` (its gain passes the acceptance thresholds); evidence, never a cause
    #: (issue 12: an estimator's property, not a physical one)
    estimators: dict[str, Any] | None
    spectral: dict[str, Any]  #: the spectral check ({} where not applicable)
    rest_fraction: float  #: fraction of the run with the bearing at rest (|p| < 0.5 deg/s)
    score: str  #: how candidates were scored: ``replay`` or ``innovations``
    #: the accepted model's adequacy: ``model`` (its causes, or ``baseline``), ``p``
    #: (innovation whiteness, both channels), ``encoder_p``, ``balance_p``; or ``error``
    adequacy: dict[str, Any]
    window_error_deg: list[float]  #: baseline window replay RMS errors [deg]
    measured: dict[str, float]  #: second-half swing summary of the measured roll
    baseline: dict[str, float]  #: ... of the baseline's whole-run replay
    extended: dict[str, float] | None  #: ... of the accepted extension's replay
    n_windows: int  #: replay windows
    window_s: float  #: replay window length [s]
    phi_replay_rad: NDArray[np.float64] = field(repr=False)  #: baseline whole-run replay
    phi_window_rad: NDArray[np.float64] = field(repr=False)  #: window replays (NaN between)
    window_error_col_deg: NDArray[np.float64] = field(repr=False)  #: each sample's window error
    phi_extended_rad: NDArray[np.float64] | None = field(default=None, repr=False)
    #: the accepted extension's held-out window replays (what its gain was computed
    #: on; each block's extension fitted without the block), NaN outside the windows
    phi_heldout_ext_rad: NDArray[np.float64] | None = field(default=None, repr=False)
    #: ... the baseline's replays of the same windows
    phi_heldout_base_rad: NDArray[np.float64] | None = field(default=None, repr=False)


def diagnose_run(
    loop: replay_loop.ReplayLoop,
    model: Any,
    estimator: str,
    reference: loop_check.DampingReference | None,
    cfg: Any,
) -> LoopDiagnosis:
    """Show, name, extend and score (docs/LOOP.md) on one prepared loop.

    Parameters
    ----------
    loop : ReplayLoop
        The run's loop around the identified ``model``.
    model : FuzzyModel
        The fuzzy_fit model of ``cl_balance``.
    estimator : str
        How ``model`` was fitted (``lstsq``: the IV refit is scored too, for the evidence:
        the estimators' disagreement is an estimator's property, not a physical cause).
    reference : DampingReference or None
        Classify's damping of a stationary stable run (its maximum likelihood's, and the
        spectrum's), for the damping check.
    cfg : DiscrepancyConfig
        ``t_min``, ``score``, ``min_gain_pct``, ``min_gain_nats``, ``gain_alpha``.
    """
    # 1. show: baseline windows and the whole run
    err = np.full(loop.t.size, np.nan)
    phi_win = np.full(loop.t.size, np.nan)
    win_err = []
    for w in loop.base_windows:
        e = math.degrees(w.rms_error(loop.phi))
        err[w.start : w.stop] = e
        phi_win[w.start : w.stop] = w.phi_sim
        win_err.append(e)
    phi_run = replay_run(loop.base_aero, loop.base_rig, loop.t, loop.phi[0], loop.p[0])
    measured = second_half_summary(loop.t, np.rad2deg(loop.phi))
    simulated = second_half_summary(loop.t, np.rad2deg(phi_run))

    # 2. name: rig candidates on the identity
    why = ""
    try:
        fit = loop.identity()
    except ValueError as exc:  # e.g. a bearing stuck most of the run
        fit = None
        why = str(exc)
    causes = replay_loop.CAUSES
    # every cause is a candidate of every fold whose training blocks make it one: the
    # identity's t (t_min), for the bearing the filter's training likelihood; the gate
    # never sees the block it scores (issue 13)
    candidates = list(causes) if fit is not None else []
    # 3.-4. extend and score each candidate on held-out blocks: the filter's
    # innovations wherever its baseline fits, the replay where it does not (auto; a
    # limit cycle too since session 18: the 1e-4 m bearing on wing rock, whose replay
    # gains of 3-10 % +- 2-6 % named it on 1 of 5 fresh seeds, docs/LOOP.md)
    kind = "innovations" if cfg.score == "auto" else cfg.score
    try:  # the filter's baseline: the innovations score and the adequacy test
        inn: InnovationLoop | None = InnovationLoop(loop)
        inn_error = ""
    except (ValueError, np.linalg.LinAlgError, FloatingPointError) as exc:
        inn, inn_error = None, str(exc)
    if inn is None and kind == "innovations":
        kind = "replay"  # the filter could not be fitted: the replay's score stands in
    replays: dict[str, Any] = {}
    amp: AmplitudeScore | None = None
    if kind == "innovations":
        scored = [inn.gain(c) for c in candidates]
    else:
        results = [replay_loop.heldout_rig_gain(loop, c) for c in candidates]
        replays = {score["cause"]: replay for score, replay in results}
        scored = [{**score, "score": "replay"} for score, _ in results]
        # the limit cycle's amplitude beside the windows' path (loop_amplitude's doc)
        amp = AmplitudeScore(loop)
        for s in scored:
            s["amplitude"] = amp.gain(s["cause"])
    # a cause no fold's identity made a candidate was not tried
    scored = [s for s in scored if s["folds_open"] > 0]
    scored.sort(key=lambda s: s["gain_pct"], reverse=True)

    def passes(s: dict[str, Any]) -> bool:
        # the replay's two scores (window error, amplitude) each at half the level
        # (Bonferroni): a candidate passes on either
        if "amplitude" in s:
            half = cfg.gain_alpha / 2.0
            return passes_at(s, half) or passes_at(s["amplitude"], half)
        return passes_at(s, cfg.gain_alpha)

    def passes_at(s: dict[str, Any], alpha: float) -> bool:
        # a mean over the blocks: Student's t with their number less one (issue 13)
        crit = critical_t(len(s["block_gains_pct"]), alpha)
        if s["gain_pct"] <= crit * s["gain_se_pct"]:
            return False
        if s.get("score") == "innovations":
            return s["gain_nats"] > cfg.min_gain_nats
        return s["gain_pct"] > cfg.min_gain_pct

    accepted = [s for s in scored if passes(s)]
    # rivals of the best: candidates that did not pass alone but whose held-out gain
    # the best's does not beat (paired over the blocks); the best is named only if it
    # adds to them too (session 18: a 0.3-0.5 ms skew on the limit cycle, a torque in
    # phase with the rate like a bearing's, was named a bearing where the skew's own
    # gain, as large, was too noisy to pass)
    rivals = [s for s in scored if accepted and s not in accepted and _rival(accepted[0], s, cfg)]
    # drop-one: what each accepted candidate (and rival) adds to the others, fitted
    # jointly; an extension that gains only because another effect is there adds
    # nothing to it
    needed = accepted
    group = accepted + rivals
    if len(group) >= 2:
        names = [s["cause"] for s in group]
        for s in group:
            others = [n for n in names if n != s["cause"]]
            if kind == "innovations":
                added = inn.gain(s["cause"], others)
            else:
                added, _ = replay_loop.heldout_added_gain(loop, s["cause"], others)
                added["score"] = "replay"
                added["amplitude"] = amp.gain(s["cause"], others)
                s["added_amplitude_gain_pct"] = added["amplitude"]["gain_pct"]
            s["added_gain_pct"] = added["gain_pct"]
            s["added_gain_se_pct"] = added["gain_se_pct"]
            if "gain_nats" in added:
                s["added_gain_nats"] = added["gain_nats"]
            s["added_passes"] = passes(added)
        for s in rivals:
            s["rival"] = True
        needed = [s for s in accepted if s["added_passes"]]
    estimators = None
    if estimator == "lstsq":
        score, _ = replay_loop.heldout_turbulence_gain(loop)
        estimators = {
            **score,
            "passed": passes(score),
            "iv_damping": loop.damping_median(loop.iv_model),
            "ls_damping": loop.damping_median(model),
        }
    cause, param, value, stderr, gain = "none", None, None, None, None
    if accepted:
        # the best of those the others cannot stand in for; where each stands in for
        # the other (none adds to the rest), confounded
        best = needed[0] if needed else accepted[0]
        accepted = [best] + [s for s in accepted if s is not best]
        if not needed:
            accepted += rivals  # confounded with a rival: both in the evidence
        cause = best["cause"] if needed else "confounded"
        gain = best["gain_pct"]
        _, param, term = causes[best["cause"]]
        value, stderr = fit.value[term], fit.se[term]
        if inn is not None and best["cause"] == "bearing_friction":
            # the bearing's size by the filter's likelihood, whichever score accepted it
            # (the identity splits a stick-slip bearing; on a limit cycle its SE was 4x
            # the likelihood's: 37 % against 9 % on wing rock at 1e-4 m, session 16)
            try:
                # the viscous term fitted where the identity makes it a candidate
                viscous = fit.value["viscous"] >= cfg.t_min * fit.se["viscous"]
                ml = inn.bearing_ml(fit.value, cfg.adequacy_lags, viscous=bool(viscous))
            except (ValueError, np.linalg.LinAlgError, FloatingPointError):
                ml = None  # the filter could not be fitted with it: the identity's value
            if ml is not None:
                best["bearing_ml"] = ml
                if ml["usable"]:
                    value, stderr = ml["coulomb"], ml["coulomb_se"]
        if cause != "confounded":
            rel = relative_se(best, fit)
            best["relative_se"] = rel
            if not rel <= cfg.max_value_se:
                cause = "not_identifiable"
    # 5. adequacy: the accepted model (the baseline where nothing is accepted) against
    # its own innovations; a model that still misses is unexplained, never a wrong name
    final = (
        tuple(s["cause"] for s in accepted)
        if cause == "confounded"
        else (accepted[0]["cause"],)
        if accepted and cause != "none"
        else ()
    )
    ml = accepted[0].get("bearing_ml") if accepted else None
    if final == ("bearing_friction",) and ml is not None and ml["usable"]:
        adequacy = dict(ml["adequacy"])  # the extension as the likelihood sized it
    else:
        adequacy = _adequacy(loop, inn, final, fit, cfg)
    fails = adequacy.get("p") is not None and adequacy["p"] < cfg.adequacy_alpha
    if fails and final:
        # an extension that fails too stands where it explains most of what the
        # baseline missed (its excess whiteness statistic): a test of this power on 1e4
        # samples rejects any estimated extension of a strong signal (docs/LOOP.md)
        base = _adequacy(loop, inn, (), fit, cfg)
        adequacy["baseline_p"] = base.get("p")
        adequacy["baseline_excess"] = base.get("excess")
        explained = (
            1.0 - max(adequacy["excess"], 0.0) / base["excess"]
            if base.get("excess", 0.0) > 0
            else 0.0
        )
        adequacy["explained"] = explained
        if explained < cfg.adequacy_explained:
            cause = "unexplained"
    elif fails:
        cause = "unexplained"
    check = loop_check.spectral_check(loop, model, reference)
    d = LoopDiagnosis(
        cause=cause,
        parameter=param,
        value=value,
        stderr=stderr,
        gain_pct=gain,
        scored=scored,
        accepted=accepted,
        identity=fit,
        identity_error=why,
        estimators=estimators,
        spectral=check,
        rest_fraction=float(np.mean(np.abs(loop.p) < np.deg2rad(0.5))),
        score=kind,
        adequacy=adequacy if inn is not None else {"error": inn_error},
        window_error_deg=win_err,
        measured=measured,
        baseline=simulated,
        extended=None,
        n_windows=len(loop.starts),
        window_s=loop.length * loop.dt,
        phi_replay_rad=phi_run,
        phi_window_rad=phi_win,
        window_error_col_deg=err,
    )
    if accepted:
        aero, rig = loop.extension(accepted[0]["cause"], fit.value)
        d.phi_extended_rad = replay_run(aero, rig, loop.t, loop.phi[0], loop.p[0])
        d.extended = second_half_summary(loop.t, np.rad2deg(d.phi_extended_rad))
        held = replays.get(accepted[0]["cause"])
        if held is not None:  # the replay score's windows (plot data)
            d.phi_heldout_base_rad = _column(loop.t.size, held.base)
            d.phi_heldout_ext_rad = _column(loop.t.size, held.ext)
    return d


def _rival(best: dict[str, Any], other: dict[str, Any], cfg: Any) -> bool:
    """``other`` gains held out (> 0) and the best's per-block gains do not beat its
    own by the t test over the blocks (the same level as the gains')."""
    if not other["gain_pct"] > 0:
        return False
    d = np.asarray(best["block_gains_pct"], float) - np.asarray(other["block_gains_pct"], float)
    if d.size < 2:
        return False
    se, _ = block_spread(d, ())
    return not float(np.mean(d)) > critical_t(d.size, cfg.gain_alpha) * se


def relative_se(best: dict[str, Any], fit: IdentityFit) -> float:
    """A named cause's parameter's relative standard error: the larger of the identity's
    and the jackknife's over the held-out blocks (``value_se``), over the value; for the
    bearing the better identified of its two terms (Coulomb, viscous; the viscous one by
    the identity's SE alone), and where the filter sized it (``bearing_ml``) its
    Cramer-Rao SEs."""
    ml = best.get("bearing_ml")
    if ml is not None and ml["usable"]:
        rels = [ml["coulomb_se"] / ml["coulomb"]]
        if ml["viscous"] > 0:
            rels.append(ml["viscous_se"] / ml["viscous"])
        return float(min(rels))
    _, _, term = replay_loop.CAUSES[best["cause"]]
    jack = best.get("value_se")
    jack = float(jack) if jack is not None and math.isfinite(jack) else 0.0
    v = abs(fit.value[term])
    rel = max(fit.se[term], jack) / v if v > 0 else math.inf
    if best["cause"] == "bearing_friction" and fit.value["viscous"] > 0:
        rel = min(rel, fit.se["viscous"] / fit.value["viscous"])
    return float(rel)


def _adequacy(
    loop: replay_loop.ReplayLoop,
    inn: InnovationLoop | None,
    causes: tuple[str, ...],
    fit: IdentityFit | None,
    cfg: Any,
) -> dict[str, Any]:
    """The filter's whiteness test of the model extended by ``causes`` (the identity's
    all-data estimates) on the whole record (:meth:`InnovationLoop.adequacy`)."""
    if inn is None:
        return {}
    try:
        return inn.adequacy(causes, fit.value if fit is not None else {}, cfg.adequacy_lags)
    except (ValueError, np.linalg.LinAlgError, FloatingPointError) as exc:
        return {"error": str(exc)}


def _column(n: int, windows: list) -> NDArray[np.float64]:
    """Window replays as one per-sample column, NaN outside the windows."""
    out = np.full(n, np.nan)
    for w in windows:
        out[w.start : w.stop] = w.phi_sim
    return out
