"""Stage ``fuzzy_fit``: the Takagi-Sugeno fuzzy model of the rolling moment.

DOMAIN.md stage 4. Target ``cl_balance`` by default (the aerodynamics; the bearing
lives in the equation of motion), ``target: cl_corr`` for the paper's choice. Inputs
default to ``(alpha, beta, phi, p_hat, alphadot_hat, betadot_hat)`` (``inputs:`` sets
the paper's eight); an input constant in the run drops out (``fuzzy_dropped``). Fitted on the filter's kept points (all points when the
filter has not run); the node counts per input are chosen on held-out time blocks
unless ``nodes`` fixes them.

Output: ``cl_model`` on every point. Scalars: ``fit_r2`` (all points), ``fit_r2_filtered``
(kept points), ``fit_r2_heldout`` (time blocks, kept points), ``fit_rms``,
``fuzzy_structure``, ``fuzzy_nodes`` (node positions: enough to rebuild the model
deterministically from the frame), ``fuzzy_n_coef`` and ``fuzzy_n_rules``.

Estimator (``estimator``): ``auto`` (default, below), least squares on the equation error
(``lstsq``), instrumental variables for the consequents (structure from least squares),
or the filter-error correction (``ml``, ``auto``; issue 12). Where turbulence drives the motion, the
turbulent moment is in ``cl_balance`` and has pushed the rate the same way, so least
squares biases the damping towards destabilising; instruments ``iv_delay_s`` earlier
(beyond the turbulence's correlation time) remove that. ``iv_auto`` (until session 8
called ``auto``) keeps the IV fit unless its mean square residual is more than
``iv_max_mse_increase`` above least squares' (weak instruments). Measured on the
sample runs (median ``damping_total``, truth in brackets): stable run LS +0.047, IV
-0.184 (-0.246); six-drop run LS +0.044, IV -0.061 (-0.058); wing rock LS -0.0159, IV
-0.0170 (-0.0172). IV costs stiffness accuracy on the six-drop run (K 0.0013 against LS
0.0022, truth 0.0022).

``ml`` (:mod:`rollpipe.stages._fuzzy_ml`): the least-squares model tabulated on the rig
and corrected (``ml_correction``: ``local``, the default, a stiffness, damping and moment
per knot at the model's equilibria within the data and its ends, with knots added where
two are more than ``ml_knot_gap_deg`` apart and the model's shape in phi first projected
onto them; ``uniform``, one ``c0 - dK phi + dD p_hat``), fitted by maximum likelihood on the innovations of an extended
Kalman filter over the whole run with the friction stage's bearing in the equation of
motion (:mod:`rollpipe.models.fuzzy_filter`); the corrected model is again a fuzzy model.
``auto`` keeps least squares where the motion is deterministic (a limit cycle: the roll
angle's envelope steadier than Gaussian surrogates', :mod:`rollpipe.models.determinism`,
scalars ``fuzzy_motion_*``; session 14), and elsewhere takes ml where the joint Wald test
that the correction is at most a constant moment has p below ``auto_alpha`` (least
squares and ml disagree), else least squares;
where the correction cannot be computed (bearing stuck, misfit, metadata missing) it keeps
least squares and says why in ``fuzzy_ml_status``. Chosen by the rule in
docs/IDENTIFICATION.md ("Session 11") from the grid over releases, wing drops, roll-off,
wing rock and free decay (docs/VALIDATION.md).

The fitted :class:`~rollpipe.models.fuzzy.FuzzyModel` travels in the result's
``models["model"]`` (the pipeline saves it with ``FuzzyModel.save`` as
``NN_fuzzy_fit.model.npz``; its contract name is ``fuzzy_model``); later stages read
the typed hand-off
:class:`~rollpipe.stages.handoffs.FittedFuzzy` (the model, its inputs, target, nodes,
estimator), rebuilt from the artifact when the stage was up to date.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import pandas as pd

from rollpipe.columns import STATE_INPUTS
from rollpipe.models.determinism import Determinism, envelope_test
from rollpipe.models.fuzzy import FuzzyModel
from rollpipe.models.fuzzy_fitting import (
    check_nodes,
    fixed_structure,
    iv_refit,
    iv_rows,
    kept_mask,
    model_inputs,
    target_values,
)
from rollpipe.options import option
from rollpipe.physics.stats import r2_score
from rollpipe.stages._fuzzy_ml import ml_correction, significant
from rollpipe.stages.base import Contract, StageResult, StageSpec
from rollpipe.stages.handoffs import BearingTorque, FittedFuzzy

COLUMNS = ("cl_model",)


@dataclass(frozen=True)
class FuzzyFitConfig:
    """Settings of the fuzzy_fit stage."""

    #: keys of earlier versions, and what replaced them (the config error says so)
    RENAMED: ClassVar[dict[str, str]] = {
        "auto_n_se": "auto_alpha (since session 12 auto's test is one joint Wald test, "
        "and auto_alpha its size, e.g. 0.01)"
    }

    target: str = option(
        "cl_balance", choices=("cl_balance", "cl_corr"), doc="modelled coefficient"
    )
    inputs: tuple[str, ...] = option(
        STATE_INPUTS,
        doc="model inputs (constant ones drop out); the paper's eight add k_local, mach",
    )
    nodes: dict | None = option(None, doc="fixed structure {input: nodes}; default: searched")
    mode: str = option("lstsq", choices=("lstsq", "lms"), doc="lms: the paper's iterative update")
    cv_blocks: int = option(5, lo=2, hi=50, doc="time blocks for the search and held-out scores")
    max_rules: int = option(64, lo=1, hi=4096, doc="rule budget of the structure search")
    max_nodes: int = option(8, lo=1, hi=32, doc="most nodes per input in the search")
    min_gain: float = option(0.01, lo=0.0, hi=0.5, doc="search stops below this held-out gain")
    ridge: float = option(1e-6, lo=0.0, lo_open=True, doc="damping of rule deviations")
    use_filter: bool = option(True, doc="fit on the filter's kept points when it has run")
    estimator: str = option(
        "auto",
        choices=("lstsq", "iv", "iv_auto", "ml", "auto"),
        doc="least squares, instrumental variables, iv_auto (iv unless it fits much worse), "
        "ml (filter-error correction), or auto: least squares on a limit cycle, elsewhere "
        "ml where its correction is significant",
    )
    iv_delay_s: float = option(
        0.15, lo=0.0, lo_open=True, doc="iv: instruments are the inputs this much earlier [s]"
    )
    iv_max_mse_increase: float = option(
        0.25,
        lo=0.0,
        doc="iv_auto: iv kept only where its mean square residual is at most this much higher",
    )
    auto_alpha: float = option(
        0.01,
        lo=0.0,
        hi=1.0,
        doc="auto: ml where the Wald test that its correction is at most a constant has p "
        "below this (the test's size)",
    )
    auto_deterministic_alpha: float = option(
        0.01,
        lo=0.0,
        hi=1.0,
        doc="auto: least squares kept where the roll angle's envelope is steadier than all but "
        "this fraction of Gaussian surrogates (a limit cycle; rollpipe.models.determinism)",
    )
    auto_deterministic_max_cv: float = option(
        0.25,
        lo=0.0,
        hi=1.0,
        doc="auto: and its coefficient of variation at most this (Gaussian: 0.52)",
    )
    ml_max_stuck: float = option(
        0.5, lo=0.0, hi=1.0, doc="ml: bearing stuck more than this fraction: not_identifiable"
    )
    ml_misfit_p: float = option(
        1e-3, lo=0.0, hi=1.0, doc="ml: innovations whiteness p below this: not used (misfit)"
    )
    ml_correction: str = option(
        "local",
        choices=("uniform", "local"),
        doc="ml: one stiffness and damping correction, or one per knot (the model's "
        "equilibria within the data and its ends)",
    )
    ml_knot_gap_deg: float = option(
        8.0,
        lo=0.5,
        hi=180.0,
        doc="ml, local: knots added evenly into any wider gap between them [deg]",
    )


def run(
    frame: pd.DataFrame,
    meta: dict[str, Any],
    cfg: FuzzyFitConfig,
    upstream: Mapping[str, dict] | None = None,
) -> StageResult:
    """Fit the fuzzy model on the kept points; ``cl_model`` on all points."""
    where = "stages.fuzzy_fit"
    names = model_inputs(frame, cfg.inputs, f"{where}.inputs")
    y = target_values(frame, cfg.target, f"{where}.target")
    x = frame[names].to_numpy(dtype=float)
    kept = kept_mask(frame, cfg.use_filter)
    if kept.sum() < 20:
        from rollpipe.errors import RunDataError

        raise RunDataError(f"{where}: expected at least 20 kept points, found {int(kept.sum())}")
    model = FuzzyModel(
        nodes=check_nodes(cfg.nodes, names, f"{where}.nodes"),
        ridge=cfg.ridge,
        mode=cfg.mode,
        cv_blocks=cfg.cv_blocks,
        max_rules=cfg.max_rules,
        max_nodes=cfg.max_nodes,
        min_gain=cfg.min_gain,
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model.fit(x[kept], y[kept], names)
    for w in caught:
        warnings.warn(f"fuzzy_fit: {w.message}", w.category, stacklevel=2)
    estimator, extra = "lstsq", {}
    if cfg.estimator in ("iv", "iv_auto") and cfg.mode == "lstsq":
        model, estimator, extra = _instrumental(model, frame, x, y, kept, cfg)
    if cfg.estimator in ("ml", "auto") and cfg.target == "cl_balance":
        bearing = upstream.get(BearingTorque) if upstream is not None else None
        corrected, extra = ml_correction(
            model,
            frame,
            meta,
            bearing,
            cfg.ml_max_stuck,
            cfg.ml_misfit_p,
            cfg.ml_correction,
            cfg.ml_knot_gap_deg,
        )
        motion = motion_test(frame, cfg)
        extra.update(motion.scalars())
        if cfg.estimator == "ml":
            take = corrected is not None
        else:
            take = auto_takes_ml(corrected is not None, motion, extra, cfg.auto_alpha)
            extra["fuzzy_auto_reason"] = _reason(corrected, motion, take, extra)
        if take:
            # the fit scores of the model now in use (the held-out ones stay the
            # equation-error structure's: the correction is not refitted per block)
            fit = corrected.predict(x[kept])
            corrected.r2_ = r2_score(y[kept], fit)
            corrected.rms_ = float(np.sqrt(np.mean((y[kept] - fit) ** 2)))
            model, estimator = corrected, "ml"
    pred = model.predict(x)
    out = frame.copy()
    out["cl_model"] = pred
    scalars: dict[str, Any] = {
        "fit_r2": r2_score(y, pred),
        "fit_r2_filtered": float(model.r2_),
        "fit_r2_heldout": float(model.cv_r2_),
        "fit_rms": float(model.rms_),
        "fit_rms_all": float(np.sqrt(np.mean((y - pred) ** 2))),
        "fit_rms_heldout": float(model.cv_rms_),
        "fuzzy_target": cfg.target,
        "fuzzy_inputs": names,
        "fuzzy_dropped": list(model.dropped_features_),
        "fuzzy_structure": dict(model.structure_),
        "fuzzy_nodes": fixed_structure(model),
        "fuzzy_n_rules": int(model.n_rules_),
        "fuzzy_n_coef": int(model.n_coef_),
        "fuzzy_condition": float(model.condition_),
        "fuzzy_mode": cfg.mode,
        "fuzzy_used_filter": bool(cfg.use_filter and "kept" in frame.columns),
        "fuzzy_n_fit": int(kept.sum()),
        "fuzzy_estimator": estimator,
        **extra,
    }
    if cfg.mode == "lms":
        scalars["fuzzy_n_iter"] = int(model.n_iter_)
    notes = [
        f"fuzzy model: {model.n_rules_} rules, structure {model.structure_}, "
        f"R^2 {model.r2_:.4f} kept / {scalars['fit_r2']:.4f} all / {model.cv_r2_:.4f} held out"
    ]
    return StageResult(out, scalars, notes, models={"model": model})


def motion_test(frame: pd.DataFrame, cfg: FuzzyFitConfig):  # noqa: ANN202
    """The envelope test of the run's roll angle (``auto``'s determinism gate)."""
    if not {"time_s", "phi_rad"} <= set(frame.columns):
        return envelope_test([], [])
    return envelope_test(
        frame["time_s"].to_numpy(dtype=float),
        frame["phi_rad"].to_numpy(dtype=float),
        alpha=cfg.auto_deterministic_alpha,
        max_cv=cfg.auto_deterministic_max_cv,
    )


def auto_takes_ml(
    computed: bool, motion: Determinism, scalars: Mapping[str, Any], alpha: float
) -> bool:
    """``auto``'s rule: ml where the correction was computed and used (``computed``), the
    motion is not deterministic (``motion``: :func:`motion_test`), and the Wald test of
    the correction in ``scalars`` rejects at ``alpha``; least squares elsewhere."""
    return computed and not motion.deterministic and significant(scalars, alpha)


def _reason(corrected, motion, take: bool, extra: Mapping[str, Any]) -> str:  # noqa: ANN001
    """Why ``auto`` chose what it chose, in one line (``fuzzy_auto_reason``)."""
    if corrected is None:
        return "lstsq: the correction was not computed or not used (fuzzy_ml_status)"
    if motion.deterministic:
        return (
            f"lstsq: deterministic motion (envelope cv {motion.cv:.3f}, surrogate p "
            f"{motion.p:.3f}): equation error kept; ml's Wald p "
            f"{float(extra.get('fuzzy_ml_wald_p', math.nan)):.3g}"
        )
    p = float(extra.get("fuzzy_ml_wald_p", math.nan))
    if take:
        return f"ml: driven or mixed motion, the correction significant (Wald p {p:.3g})"
    return f"lstsq: driven or mixed motion, ml agrees (Wald p {p:.3g})"


def _instrumental(model, frame, x, y, kept, cfg):  # noqa: ANN001, ANN202
    """IV consequents, and whether they are kept (``auto``: unless they fit much worse)."""
    names = list(model.feature_names_)
    rows, _ = iv_rows(frame, kept, cfg.iv_delay_s)
    iv = iv_refit(model, frame, names, y, kept, cfg.iv_delay_s)
    mse_ls = float(np.mean((y[rows] - model.predict(x[rows])) ** 2))
    mse_iv = float(np.mean((y[rows] - iv.predict(x[rows])) ** 2))
    increase = mse_iv / mse_ls - 1.0 if mse_ls > 0 else 0.0
    info = {"fuzzy_iv_delay_s": cfg.iv_delay_s, "fuzzy_iv_mse_increase": increase}
    if cfg.estimator == "iv" or increase <= cfg.iv_max_mse_increase:
        return iv, "iv", info
    return model, "lstsq", info


SPEC = StageSpec(
    name="fuzzy_fit",
    run=run,
    config_cls=FuzzyFitConfig,
    test_types=("free_to_roll",),
    columns={"free_to_roll": COLUMNS},
    doc="Takagi-Sugeno fuzzy model of cl_balance (or cl_corr) on the kept points",
    requires=lambda cfg, test_type: Contract(columns=(*cfg.inputs, cfg.target)),
    provides=lambda cfg, test_type: Contract(
        scalars=("fuzzy_inputs", "fuzzy_target", "fuzzy_nodes", "fit_r2"),
        models=("fuzzy_model", f"fuzzy_model:{cfg.target}"),
    ),
    verdict=("fit_r2", "fit_r2_filtered"),
    handoff=FittedFuzzy,
)
