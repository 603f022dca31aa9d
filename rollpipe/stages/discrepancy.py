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

Aerodynamic candidates (lag, cross-stiffness, missing variable, hysteresis) are not
tested yet: the identity is blind to them by design, and the stage says so in
``cause_evidence`` when the baseline's windows miss by more than the rig candidates
explain.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Any

import numpy as np
import pandas as pd

from rollpipe.errors import RunDataError
from rollpipe.models import model_derivatives as pd_
from rollpipe.models.blocks import block_labels
from rollpipe.models.fuzzy_fitting import (
    fit_fixed,
    fitted_model,
    iv_refit,
    kept_mask,
    rebuild_model,
)
from rollpipe.models.replay import TabulatedAero, replay_run, replay_windows, window_starts
from rollpipe.options import option
from rollpipe.physics import motion
from rollpipe.physics.identity import TERMS, identity_regression
from rollpipe.sim.rig import RigParams, rig_from_metadata
from rollpipe.stages.base import StageResult, StageSpec

COLUMNS = ("phi_replay_rad", "phi_window_rad", "window_error_deg")
#: cause -> (identity terms it needs significant, parameter name, identity term of it)
CAUSES = {
    "bearing_friction": (("coulomb", "viscous"), "friction_coulomb_m", "coulomb"),
    "inertia_error": (("inertia",), "ixx_ratio", "inertia"),
    "time_skew": (("skew",), "skew_s", "skew"),
}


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


def _scale(frame: pd.DataFrame, meta: Mapping[str, Any]) -> np.ndarray:
    return frame["qbar_pa"].to_numpy(dtype=float) * float(meta["area_m2"]) * float(meta["span_m"])


def _normal_force_fit(frame: pd.DataFrame, meta: Mapping[str, Any]) -> tuple[float, float]:
    """``(cn0, cn_alpha)`` of the balance normal force, for the friction rig (0, 0 without it)."""
    if "normal_force_n" not in frame.columns:
        return 0.0, 0.0
    fn = frame["normal_force_n"].to_numpy(dtype=float)
    qs = frame["qbar_pa"].to_numpy(dtype=float) * float(meta["area_m2"])
    a = frame["alpha_rad"].to_numpy(dtype=float)
    ok = np.isfinite(fn) & (qs > 0)
    design = np.column_stack([np.ones(ok.sum()), a[ok]])
    coef, *_ = np.linalg.lstsq(design, fn[ok] / qs[ok], rcond=None)
    return float(coef[0]), float(coef[1])


def _rig(meta: Mapping[str, Any], cause: str | None, value: dict, cn: tuple[float, float]):
    """The ideal rig of the metadata, extended by one rig cause."""
    base = rig_from_metadata(dict(meta))
    if cause == "inertia_error":
        return replace(base, ixx_kgm2=base.ixx_kgm2 * value["inertia"])
    if cause == "bearing_friction":
        return replace(
            base,
            bearing_radius_m=1.0,
            bearing_mu=max(value["coulomb"], 0.0),
            viscous_nms=max(value["viscous"], 0.0),
            cn0=cn[0],
            cn_alpha=cn[1],
        )
    return base


class _Loop:
    """The run's data and the baseline model, shared by every candidate."""

    def __init__(self, frame, meta, cfg, model, fz) -> None:  # noqa: ANN001
        # the column wins over the metadata (RUN_FORMAT): the rig gets the run's median
        qbar = float(np.median(frame["qbar_pa"].to_numpy(dtype=float)))
        meta = {**meta, "qbar_pa": qbar}
        self.frame, self.meta, self.cfg, self.model = frame, meta, cfg, model
        self.names = list(model.feature_names_)
        self.kept = kept_mask(frame, bool(fz.get("fuzzy_used_filter", True)))
        self.nodes = dict(fz.get("fuzzy_nodes") or {})
        self.t = frame["time_s"].to_numpy(dtype=float)
        self.phi = frame["phi_rad"].to_numpy(dtype=float)
        self.p = frame["p_rad_s"].to_numpy(dtype=float)
        self.x = frame[self.names].to_numpy(dtype=float)
        self.y = frame["cl_balance"].to_numpy(dtype=float)
        self.dt = float(np.median(np.diff(self.t)))
        # the motion's own frequency (swings), not the spectrum's peak: a run that drops
        # between wells has its peak at the drift, its swings at the oscillation
        sw = motion.swings(self.t, np.rad2deg(self.phi), 0.5)
        f_dom = float(fz.get("_f_dominant_hz") or 0.0)
        if sw.n >= 4:
            f_dom = max(f_dom, sw.frequency_hz)
        self.f_dom = f_dom if f_dom > 0 else 1.0
        window = max(cfg.min_window_s, cfg.window_periods / self.f_dom)
        window = min(window, 0.5 * (self.t[-1] - self.t[0]) / cfg.n_blocks)
        self.length = max(4, int(round(window / self.dt)))
        self.starts = window_starts(self.t.size, self.dt, self.length * self.dt)
        labels = block_labels(self.t.size, cfg.n_blocks)
        self.block_of_window = [int(labels[s]) for s in self.starts]
        self.labels = labels
        self.scale = _scale(frame, meta)
        self.load = (
            frame["radial_load_n"].to_numpy(dtype=float)
            if "radial_load_n" in frame.columns
            else None
        )
        self.cn = _normal_force_fit(frame, meta)
        self.base_aero = self.tabulate(model)
        self.base_rig = rig_from_metadata(dict(meta))
        #: the baseline's replay of every window (the gains of the rig candidates reuse it)
        self.base_windows = self.windows(self.base_aero, self.base_rig, range(len(self.starts)))

    def tabulate(self, model) -> TabulatedAero:  # noqa: ANN001
        return TabulatedAero.from_model(
            lambda f: model.predict(f[self.names]), self.names, self.frame, self.meta
        )

    def identity(self, use: np.ndarray | None = None):  # noqa: ANN201
        return identity_regression(
            self.t,
            self.phi,
            self.y,
            self.scale,
            float(self.meta["ixx_kgm2"]),
            self.load,
            self.cfg.cutoff_factor * self.f_dom,
            use=use,
        )

    def windows(self, aero: TabulatedAero, rig: RigParams, which):  # noqa: ANN001, ANN201
        starts = [self.starts[i] for i in which]
        return replay_windows(aero, rig, self.t, self.phi, self.p, starts, self.length)

    def skew_aero(self, tau: float) -> TabulatedAero:
        """The model refitted (same nodes) on the balance moved back by ``tau``."""
        shifted = np.interp(self.t + tau, self.t, self.y)
        refit = fit_fixed(self.x[self.kept], shifted[self.kept], self.names, self.nodes)
        return self.tabulate(refit)

    def fold_models(self, b: int):  # noqa: ANN201
        """Least-squares and IV models (same nodes) fitted without block ``b``."""
        train = self.kept & (self.labels != b) if b >= 0 else self.kept
        ls = fit_fixed(self.x[train], self.y[train], self.names, self.nodes)
        iv = iv_refit(ls, self.frame, self.names, self.y, train, self.cfg.iv_delay_s)
        return ls, iv

    @cached_property
    def iv_model(self):  # noqa: ANN201
        """The IV refit on every kept point (spectral check, turbulence_bias)."""
        return self.fold_models(-1)[1]

    def damping_median(self, model) -> float:  # noqa: ANN001
        """Median ``damping_total`` of a model over the kept points."""
        x = self.x[self.kept]
        phi = self.phi[self.kept]
        theta = (
            self.frame["theta_rad"].to_numpy(dtype=float)[self.kept]
            if "theta_rad" in self.frame.columns
            else np.full(phi.size, math.radians(float(self.meta["theta_deg"])))
        )
        _, damp_dir = pd_.path_directions(self.names, phi, theta)
        widths = pd_.local_widths(model, x)
        return float(np.median(pd_.directional_derivative(model, x, damp_dir, widths)))

    def extension(self, cause: str, value: dict) -> tuple[TabulatedAero, RigParams]:
        if cause == "time_skew":
            return self.skew_aero(value["skew"]), self.base_rig
        return self.base_aero, _rig(self.meta, cause, value, self.cn)


def _significant(fit, cause: str, t_min: float) -> bool:  # noqa: ANN001
    """A candidate's identity term is significant, with a physical sign where it has one."""
    if cause == "bearing_friction":  # friction takes energy out: both terms >= 0
        return any(fit.value[k] >= t_min * fit.se[k] for k in ("coulomb", "viscous"))
    return max(fit.t_stat[k] for k in CAUSES[cause][0]) >= t_min


def _window_sse(window, phi: np.ndarray) -> float:  # noqa: ANN001
    return float(np.sum((window.phi_sim - phi[window.start : window.stop]) ** 2))


def _sse(windows, phi: np.ndarray) -> float:  # noqa: ANN001
    return sum(_window_sse(w, phi) for w in windows)


def _score(loop: _Loop, cause: str, fold) -> dict[str, Any]:  # noqa: ANN001
    """Held-out gain of one candidate (module doc).

    ``fold(b, which)`` fits without block ``b`` and returns the candidate's parameter and
    the baseline's and the extension's replay SSE over the block's windows ``which``.
    """
    base_sse, ext_sse, per_block, values = [], [], [], []
    for b in range(loop.cfg.n_blocks):
        which = [i for i, bw in enumerate(loop.block_of_window) if bw == b]
        if not which:
            continue
        value, sb, se = fold(b, which)
        values.append(value)
        base_sse.append(sb)
        ext_sse.append(se)
        per_block.append(1.0 - se / sb if sb > 0 else 0.0)
    gain = 1.0 - sum(ext_sse) / sum(base_sse) if sum(base_sse) > 0 else 0.0
    g = np.asarray(per_block)
    se = float(np.std(g, ddof=1) / math.sqrt(g.size)) if g.size > 1 else math.inf
    v = np.asarray(values)
    jack = (
        float(np.sqrt((v.size - 1) / v.size * np.sum((v - v.mean()) ** 2)))
        if v.size > 1
        else math.nan
    )
    return {
        "cause": cause,
        "gain_pct": 100.0 * gain,
        "gain_se_pct": 100.0 * se,
        "block_gains_pct": [round(100.0 * x, 2) for x in per_block],
        "block_values": [float(x) for x in values],
        "value_se": jack,
    }


def _heldout_gain(loop: _Loop, cause: str) -> dict[str, Any]:
    """A rig candidate: parameter from the identity on the other blocks, same baseline."""

    def fold(b: int, which: list[int]) -> tuple[float, float, float]:
        fit = loop.identity(use=loop.labels != b)
        aero, rig = loop.extension(cause, fit.value)
        sb = sum(_window_sse(loop.base_windows[i], loop.phi) for i in which)
        se = _sse(loop.windows(aero, rig, which), loop.phi)
        return fit.value[CAUSES[cause][2]], sb, se

    return _score(loop, cause, fold)


def _heldout_turbulence_gain(loop: _Loop) -> dict[str, Any]:
    """IV consequents against least squares, both fitted without the held-out block."""

    def fold(b: int, which: list[int]) -> tuple[float, float, float]:
        ls, iv = loop.fold_models(b)
        sb = _sse(loop.windows(loop.tabulate(ls), loop.base_rig, which), loop.phi)
        se = _sse(loop.windows(loop.tabulate(iv), loop.base_rig, which), loop.phi)
        return loop.damping_median(iv), sb, se

    return _score(loop, "turbulence_bias", fold)


def _spectral_check(loop: _Loop, model, cls: Mapping[str, Any]) -> dict[str, Any]:  # noqa: ANN001
    """The model's damping against the spectrum's (classify, stationary stable runs).

    A deterministic replay cannot arbitrate the damping of a turbulence-driven run (it
    cannot reproduce the forcing and favours an under-damped model, docs/LOOP.md); the
    roll angle's spectrum can.
    """
    spec = cls.get("spectral_damping_total")
    if spec is None:
        return {}
    mine = loop.damping_median(model)
    iv_d = loop.damping_median(loop.iv_model)
    agree = mine < 0 and 0.5 < mine / spec < 2.0
    text = (
        f"spectral check: model damping_total {mine:+.3f} "
        + ("agrees with" if agree else "disagrees with")
        + f" the spectrum's {spec:+.3f} (which includes the bearing's damping)"
    )
    if not agree:
        text += (
            f" (equation-error turbulence bias; instrumental variables give {iv_d:+.3f}: "
            "fuzzy_fit estimator iv)"
        )
    return {"model": mine, "spectrum": float(spec), "iv": iv_d, "agree": agree, "text": text}


def _motion_summary(t: np.ndarray, phi_deg: np.ndarray) -> dict[str, float]:
    half = t >= t[0] + 0.5 * (t[-1] - t[0])
    sw = motion.swings(t[half], phi_deg[half], 0.5)
    return {
        "amplitude_deg": sw.amplitude_median,
        "frequency_hz": sw.frequency_hz,
        "mean_roll_deg": float(np.mean(phi_deg[half])),
    }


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
    loop = _Loop(frame, meta, cfg, model, {**fz, "_f_dominant_hz": f_dom})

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
    measured = _motion_summary(loop.t, np.rad2deg(loop.phi))
    simulated = _motion_summary(loop.t, np.rad2deg(phi_run))

    # 2. name: rig candidates on the identity
    try:
        fit = loop.identity()
    except ValueError as exc:  # e.g. a bearing stuck most of the run
        fit = None
        why = str(exc)
    candidates = [c for c in CAUSES if fit is not None and _significant(fit, c, cfg.t_min)]
    # 3.-4. extend and score each candidate on held-out blocks
    scored = [_heldout_gain(loop, c) for c in candidates]
    if fz.get("fuzzy_estimator", "lstsq") == "lstsq":
        scored.append(_heldout_turbulence_gain(loop))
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
            _, param, term = CAUSES[cause]
            value, stderr = fit.value[term], fit.se[term]
            mine = [TERMS.index(k) for k in CAUSES[cause][0]]
            for other in accepted[1:]:
                if other["cause"] not in CAUSES:
                    continue
                theirs = [TERMS.index(k) for k in CAUSES[other["cause"]][0]]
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
    check = _spectral_check(loop, model, upstream.get("classify") or {})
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
        scalars["replay_extended"] = _motion_summary(loop.t, np.rad2deg(ext_run))
        scalars["cause_evidence"] += (
            f" ({scalars['replay_extended']['amplitude_deg']:.1f} extended)"
        )
    return StageResult(out, scalars, [])


def plot(frame: pd.DataFrame, scalars: dict[str, Any], meta: dict[str, Any]) -> dict[str, Any]:
    """The report figure of this stage (:mod:`rollpipe.plots.discrepancy`)."""
    from rollpipe.plots.discrepancy import discrepancy_figure

    return discrepancy_figure(frame, scalars, meta)


SPEC = StageSpec(
    name="discrepancy",
    run=run,
    config_cls=DiscrepancyConfig,
    test_types=("free_to_roll",),
    columns={"free_to_roll": COLUMNS},
    doc="replay the identified model, name the rig effect it lacks, score the extension",
    plot=plot,
)
