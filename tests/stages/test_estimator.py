"""fuzzy_fit's estimator: instrumental variables against the turbulence bias of least
squares on the damping (sample runs with the simulator's truth)."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
import pytest
import yaml

from rollpipe.io.runfile import read_run
from rollpipe.stages import derivatives, fuzzy_fit
from rollpipe.stages.handoffs import FittedFuzzy, Upstream
from tests.stages._chain_runs import after, through_filter

SAMPLES = Path(__file__).resolve().parents[2] / "sample_runs"
FAST = derivatives.DerivativesConfig(bootstrap=0, max_structures=0)


@cache
def _filtered(run_id: str):
    run = read_run(SAMPLES / f"{run_id}.csv")
    filtered, _ = through_filter(run.frame, run.meta)
    truth = yaml.safe_load((SAMPLES / f"{run_id}.truth.yaml").read_text())["totals"]
    return filtered, run.meta, truth


def _damping(run_id: str, estimator: str):
    frame, meta, truth = _filtered(run_id)
    fz = fuzzy_fit.run(frame, meta, fuzzy_fit.FuzzyFitConfig(estimator=estimator), Upstream())
    d = derivatives.run(fz.frame, meta, FAST, after(fuzzy_fit=fz))
    return d.scalars["damping_total_median"], truth["damping_total_median"], fz.scalars


def test_least_squares_damping_has_the_wrong_sign_on_a_turbulence_driven_run():
    ls, truth, _ = _damping("ftr_stable_a6", "lstsq")
    assert truth < 0 < ls  # the bias documented in docs/IDENTIFICATION.md


def test_iv_recovers_the_damping_of_a_turbulence_driven_run():
    iv, truth, scalars = _damping("ftr_stable_a6", "iv_auto")
    assert scalars["fuzzy_estimator"] == "iv"
    assert iv < 0 and abs(iv / truth - 1) < 0.3, (iv, truth)


def test_iv_leaves_a_motion_dominated_run_alone():
    ls, truth, _ = _damping("ftr_wingrock_a4p85", "lstsq")
    iv, _, _ = _damping("ftr_wingrock_a4p85", "iv")
    assert abs(iv / ls - 1) < 0.1 and abs(iv / truth - 1) < 0.1, (ls, iv, truth)


def test_iv_auto_keeps_least_squares_where_the_instruments_are_weak():
    """Instruments 1 s old (four roll periods, far beyond the turbulence's correlation
    time and the motion's) are weak: the IV fit's residual more than 3x least squares'.
    (Until ingest sized its window from the swings, the single-drop sample run with the
    default 0.15 s delay was such a case; with the in-well rates right its instruments
    are strong: test below.)"""
    frame, meta, _ = _filtered("ftr_wingdrop_a7p85")
    cfg = fuzzy_fit.FuzzyFitConfig(estimator="iv_auto", iv_delay_s=1.0)
    scalars = fuzzy_fit.run(frame, meta, cfg, Upstream()).scalars
    assert scalars["fuzzy_estimator"] == "lstsq"
    assert scalars["fuzzy_iv_mse_increase"] > cfg.iv_max_mse_increase


def test_iv_auto_takes_iv_on_the_single_drop_run_now_its_rates_are_right():
    iv, truth, scalars = _damping("ftr_wingdrop_a7p85", "iv_auto")
    assert scalars["fuzzy_estimator"] == "iv"
    assert scalars["fuzzy_iv_mse_increase"] < 0.1
    assert iv < 0 and truth < 0


@pytest.mark.parametrize("estimator", ["iv", "iv_auto"])
def test_rebuilt_model_repeats_the_iv_fit(estimator):
    frame, meta, _ = _filtered("ftr_stable_a6")
    fz = fuzzy_fit.run(frame, meta, fuzzy_fit.FuzzyFitConfig(estimator=estimator), Upstream())
    model = fz.models["model"]
    rebuilt = FittedFuzzy.from_outputs(fz.scalars, {}).model_for(fz.frame)
    x = fz.frame[model.feature_names_]
    np.testing.assert_allclose(rebuilt.predict(x), model.predict(x), rtol=1e-9, atol=1e-12)


def test_ml_corrects_the_damping_of_the_turbulence_driven_run_and_rebuilds_it():
    """Issue 12's filter-error correction through the stage, with the friction stage's
    bearing: least squares has +0.047 on this run (truth -0.246, the test above); the
    corrected model's median damping_total comes within 15 % of the truth, its stiffness
    within 10 %, and the model rebuilt from the scalars (no saved model) is the corrected
    one."""
    run = read_run(SAMPLES / "ftr_stable_a6.csv")
    frame, res = through_filter(run.frame, run.meta)
    truth = yaml.safe_load((SAMPLES / "ftr_stable_a6.truth.yaml").read_text())["totals"]
    cfg = fuzzy_fit.FuzzyFitConfig(estimator="ml")
    fz = fuzzy_fit.run(frame, run.meta, cfg, after(**res))
    assert fz.scalars["fuzzy_estimator"] == "ml", fz.scalars["fuzzy_ml_status"]
    d = derivatives.run(fz.frame, run.meta, FAST, after(fuzzy_fit=fz))
    damping, stiffness = d.scalars["damping_total_median"], -d.scalars["dcl_dphi_total_median"]
    assert abs(damping / truth["damping_total_median"] - 1) < 0.15, damping
    assert abs(stiffness / -truth["dcl_dphi_total_median"] - 1) < 0.10, stiffness
    model = fz.models["model"]
    rebuilt = FittedFuzzy.from_outputs(fz.scalars, {}).model_for(fz.frame)
    x = fz.frame[model.feature_names_]
    np.testing.assert_allclose(rebuilt.predict(x), model.predict(x), rtol=1e-9, atol=1e-12)


@pytest.mark.slow
def test_the_local_correction_through_the_stage_on_the_single_drop_run():
    """``ml_correction: local`` on the single-drop sample run: knots at least squares'
    equilibria (the level well, the barrier near 11.5 deg, the banked well near 25 deg)
    and the data's ends; the derivatives stage reads the corrected model (its in-well
    damping negative where least squares' is positive, docs/IDENTIFICATION.md), and the
    model rebuilt from the scalars is the corrected one."""
    run = read_run(SAMPLES / "ftr_wingdrop_a7p85.csv")
    frame, res = through_filter(run.frame, run.meta)
    cfg = fuzzy_fit.FuzzyFitConfig(estimator="ml", ml_correction="local")
    fz = fuzzy_fit.run(frame, run.meta, cfg, after(**res))
    s = fz.scalars
    assert s["fuzzy_estimator"] == "ml", s["fuzzy_ml_status"]
    assert s["fuzzy_ml_correction"] == "local"
    knots = np.degrees(s["fuzzy_ml_knots_rad"])
    assert len(knots) == len(s["fuzzy_ml_local"]) >= 3
    assert np.min(np.abs(knots - 11.5)) < 3.0, knots  # a knot at the barrier
    assert all(k["dD_se"] > 0 for k in s["fuzzy_ml_local"])
    d = derivatives.run(fz.frame, run.meta, FAST, after(fuzzy_fit=fz))
    assert d.scalars["damping_total_median"] < 0
    model = fz.models["model"]
    rebuilt = FittedFuzzy.from_outputs(s, {}).model_for(fz.frame)
    x = fz.frame[model.feature_names_]
    np.testing.assert_allclose(rebuilt.predict(x), model.predict(x), rtol=1e-9, atol=1e-12)


def test_the_default_gets_the_damping_of_the_turbulence_driven_run_right():
    """fuzzy_fit's default (estimator auto, local correction; docs/IDENTIFICATION.md
    "Session 12") through the stage with the friction stage's bearing, on the run where
    least squares has the wrong sign (the first test): auto takes ml (its Wald test
    rejects "no correction"), and the median damping_total has the truth's sign and lies
    within 3 of the correction's standard errors of it."""
    run = read_run(SAMPLES / "ftr_stable_a6.csv")
    frame, res = through_filter(run.frame, run.meta)
    truth = yaml.safe_load((SAMPLES / "ftr_stable_a6.truth.yaml").read_text())["totals"]
    fz = fuzzy_fit.run(frame, run.meta, fuzzy_fit.FuzzyFitConfig(), after(**res))
    s = fz.scalars
    assert s["fuzzy_estimator"] == "ml" and s["fuzzy_ml_correction"] == "local", s
    assert s["fuzzy_ml_wald_p"] < 0.01
    # driven: the roll angle's envelope is as random as a Gaussian process's
    assert not s["fuzzy_motion_deterministic"] and s["fuzzy_motion_envelope_cv"] > 0.3, s
    assert s["fuzzy_auto_reason"].startswith("ml: driven"), s["fuzzy_auto_reason"]
    d = derivatives.run(fz.frame, run.meta, FAST, after(fuzzy_fit=fz))
    damping, target = d.scalars["damping_total_median"], truth["damping_total_median"]
    assert damping < 0
    assert abs(damping - target) < 3 * s["fuzzy_ml_dD_se"], (damping, target, s["fuzzy_ml_dD_se"])


def test_the_default_keeps_least_squares_on_the_limit_cycle():
    """On the wing-rock sample run the motion, not the turbulence, drives the rate, and
    least squares is right (-0.0159 against -0.0172): the envelope test calls the motion
    deterministic (session 14), so the default keeps least squares (its estimate,
    unchanged); the correction is still computed, and its Wald test agrees (no rejection
    at 1 %)."""
    run = read_run(SAMPLES / "ftr_wingrock_a4p85.csv")
    frame, res = through_filter(run.frame, run.meta)
    fz = fuzzy_fit.run(frame, run.meta, fuzzy_fit.FuzzyFitConfig(), after(**res))
    s = fz.scalars
    assert s["fuzzy_ml_status"] == "ok" and s["fuzzy_ml_wald_p"] > 0.01, s
    assert s["fuzzy_motion_deterministic"] and s["fuzzy_motion_envelope_cv"] < 0.2, s
    assert s["fuzzy_auto_reason"].startswith("lstsq: deterministic"), s["fuzzy_auto_reason"]
    assert s["fuzzy_estimator"] == "lstsq"
    ls = fuzzy_fit.run(frame, run.meta, fuzzy_fit.FuzzyFitConfig(estimator="lstsq"), after(**res))
    np.testing.assert_array_equal(fz.frame["cl_model"], ls.frame["cl_model"])
