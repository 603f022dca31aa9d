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
   identity on the other blocks, and the baseline and the extension are replayed
   over the block's windows. ``gain_pct = 100 (1 - SSE_ext / SSE_base)`` over all
   held-out windows, its standard error from the spread over blocks. The cause is the
   candidate with the largest gain, accepted only if the gain exceeds ``min_gain_pct``
   and ``n_se`` standard errors; otherwise ``none``. Two accepted candidates whose
   identity estimates correlate beyond ``confounded_corr`` give ``confounded``.

The machinery (the replayed baseline, the candidate rigs, the held-out scoring, the
spectral check) is :mod:`rollpipe.models.loop`; this stage checks its inputs, runs it
and words the verdict (``cause``, ``cause_evidence``).

Aerodynamic candidates (lag, cross-stiffness, missing variable, hysteresis) are not
tested yet: the identity is blind to them by design, and the stage says so in
``cause_evidence`` when the baseline's windows miss by more than the rig candidates
explain.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from rollpipe.errors import RunDataError
from rollpipe.models import loop as replay_loop
from rollpipe.models.fuzzy_fitting import fitted_model, kept_mask, rebuild_model
from rollpipe.models.replay import replay_run
from rollpipe.options import option
from rollpipe.physics.identity import TERMS
from rollpipe.physics.motion import second_half_summary
from rollpipe.stages.base import Contract, StageResult, StageSpec

COLUMNS = ("phi_replay_rad", "phi_window_rad", "window_error_deg")


@dataclass(frozen=True)
class DiscrepancyConfig:
    """Settings of the discrepancy loop (module doc)."""

    window_periods: float = option(
        4.0, lo=0.5, hi=100.0, doc="replay window length in dominant periods"
    )
    min_window_s: float = option(1.0, lo=0.05, doc="shortest replay window [s]")
    n_blocks: int = option(5, lo=2, hi=50, doc="held-out time blocks for the gain")
    cutoff_factor: float = option(
        3.0, lo=1.0, hi=50.0, doc="identity low-pass corner in dominant frequencies"
    )
    t_min: float = option(4.0, lo=0.0, doc="identity t-statistic for a rig term to be a candidate")
    min_gain_pct: float = option(
        5.0, lo=0.0, hi=100.0, doc="smallest held-out gain that accepts an extension [%]"
    )
    n_se: float = option(2.0, lo=0.0, doc="gain must exceed this many of its standard errors")
    confounded_corr: float = option(
        0.9, lo=0.0, hi=1.0, doc="estimate correlation above which two causes are confounded"
    )
    iv_delay_s: float = option(
        0.15, lo=0.0, lo_open=True, doc="turbulence_bias: instrument delay of the IV refit [s]"
    )


def run(
    frame: pd.DataFrame,
    meta: dict[str, Any],
    cfg: DiscrepancyConfig,
    upstream: Mapping[str, dict] | None = None,
) -> StageResult:
    """Replay, diagnose, extend and score one run (module doc)."""
    upstream = upstream or {}
    fz = upstream.get("fuzzy_fit")
    if fz is None:
        raise RunDataError(
            "stages.discrepancy: expected the fuzzy_fit stage's result upstream, found none "
            "(put fuzzy_fit before discrepancy)"
        )
    if fz.get("fuzzy_target") != "cl_balance":
        raise RunDataError(
            "stages.discrepancy: expected fuzzy_fit target 'cl_balance' (the baseline is the "
            f"model of the balance in an ideal rig), found '{fz.get('fuzzy_target')}'"
        )
    for name in ("time_s", "phi_rad", "p_rad_s", "cl_balance", "qbar_pa"):
        if name not in frame.columns:
            raise RunDataError(f"stages.discrepancy: expected column '{name}', missing")
    model = fitted_model(fz) or rebuild_model(frame, fz)
    f_dom = float(upstream.get("ingest", {}).get("f_dominant_hz") or 0.0)
    kept = kept_mask(frame, bool(fz.get("fuzzy_used_filter", True)))
    nodes = fz.get("fuzzy_nodes") or {}
    loop = replay_loop.ReplayLoop(frame, meta, cfg, model, kept, nodes, f_dom)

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
    try:
        fit = loop.identity()
    except ValueError as exc:  # e.g. a bearing stuck most of the run
        fit = None
        why = str(exc)
    causes = replay_loop.CAUSES
    candidates = [
        c for c in causes if fit is not None and replay_loop.significant(fit, c, cfg.t_min)
    ]
    # 3.-4. extend and score each candidate on held-out blocks
    scored = [replay_loop.heldout_rig_gain(loop, c) for c in candidates]
    if fz.get("fuzzy_estimator", "lstsq") == "lstsq":
        scored.append(replay_loop.heldout_turbulence_gain(loop))
    scored.sort(key=lambda s: s["gain_pct"], reverse=True)
    accepted = [
        s
        for s in scored
        if s["gain_pct"] > cfg.min_gain_pct and s["gain_pct"] > cfg.n_se * s["gain_se_pct"]
    ]
    cause, param, value, stderr, gain = "none", None, None, None, None
    ident_line = (
        "identity t: " + ", ".join(f"{k} {v:.1f}" for k, v in fit.t_stat.items())
        if fit is not None
        else f"identity not computed ({why})"
    )
    if accepted:
        best = accepted[0]
        cause = best["cause"]
        gain = best["gain_pct"]
        if cause == "turbulence_bias":
            param = "damping_total"
            value, stderr = loop.damping_median(loop.iv_model), best["value_se"]
            ls_damping = loop.damping_median(model)
        else:
            _, param, term = causes[cause]
            value, stderr = fit.value[term], fit.se[term]
            mine = [TERMS.index(k) for k in causes[cause][0]]
            for other in accepted[1:]:
                if other["cause"] not in causes:
                    continue
                theirs = [TERMS.index(k) for k in causes[other["cause"]][0]]
                if max(abs(fit.corr[a, b]) for a in mine for b in theirs) > cfg.confounded_corr:
                    cause = "confounded"
        evidence = (
            f"{best['cause']}: {param} = {value:.4g} +- {stderr:.2g}; held-out replay error "
            f"{-gain:+.1f} % (+- {best['gain_se_pct']:.1f}) over {len(loop.starts)} windows"
        )
        if best["cause"] == "turbulence_bias":
            evidence += (
                f" (least squares gives {ls_damping:+.4f}: turbulence in the balance drove "
                "the rate; instrumental variables refit, fuzzy_fit estimator iv)"
            )
        if len(scored) > 1:
            evidence += "; also tried " + ", ".join(
                f"{o['cause']} {-o['gain_pct']:+.1f} %" for o in scored if o is not best
            )
        if cause == "confounded":
            evidence = "confounded with " + accepted[1]["cause"] + "; " + evidence
    elif scored:
        s = scored[0]
        evidence = (
            f"none: best candidate {s['cause']} gains {s['gain_pct']:.1f} +- "
            f"{s['gain_se_pct']:.1f} % on held-out windows (needs > {cfg.min_gain_pct:g} % "
            f"and {cfg.n_se:g} SE)"
        )
    elif fit is None:
        evidence = "none: the rig candidates could not be tested"
    else:
        evidence = "none: no rig term significant on the balance-vs-inertia identity"
    check = replay_loop.spectral_check(loop, model, upstream.get("classify") or {})
    if check:
        evidence += "; " + check["text"]
    slow = float(np.mean(np.abs(loop.p) < np.deg2rad(0.5)))
    if fit is None and slow > 0.3:
        evidence += (
            f"; the bearing is at rest {100 * slow:.0f} % of the run (stick-slip: friction "
            "dominates, see the friction stage)"
        )
    evidence += (
        f"; {ident_line}; baseline window error median {np.median(win_err):.2f} deg; "
        f"whole-run swing {simulated['amplitude_deg']:.1f} deg against {measured['amplitude_deg']:.1f}"
    )

    out = frame.copy()
    out["phi_replay_rad"] = phi_run
    out["phi_window_rad"] = phi_win
    out["window_error_deg"] = err
    scalars: dict[str, Any] = {
        "cause": cause,
        "cause_parameter": param if cause != "none" else None,
        "cause_value": value,
        "cause_stderr": stderr,
        "gain_pct": gain,
        "cause_evidence": evidence,
        "candidates": scored,
        "identity_value": fit.value if fit else None,
        "identity_se": fit.se if fit else None,
        "identity_t": fit.t_stat if fit else None,
        "identity_r2": fit.r2 if fit else None,
        "replay_window_s": loop.length * loop.dt,
        "replay_window_error_deg": win_err,
        "replay_measured": measured,
        "replay_baseline": simulated,
        "spectral_check": {k: v for k, v in check.items() if k != "text"} or None,
    }
    if accepted:
        if accepted[0]["cause"] == "turbulence_bias":
            aero, rig = loop.tabulate(loop.iv_model), loop.base_rig
        else:
            aero, rig = loop.extension(accepted[0]["cause"], fit.value)
        ext_run = replay_run(aero, rig, loop.t, loop.phi[0], loop.p[0])
        out["phi_replay_ext_rad"] = ext_run
        scalars["replay_extended"] = second_half_summary(loop.t, np.rad2deg(ext_run))
        scalars["cause_evidence"] += (
            f" ({scalars['replay_extended']['amplitude_deg']:.1f} extended)"
        )
    return StageResult(out, scalars, [])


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
