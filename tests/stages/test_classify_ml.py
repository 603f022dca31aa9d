"""Classify's maximum-likelihood damping (rollpipe.stages._stationary_ml) in the chain.

Ingest and friction run first, so the bearing the estimator takes out is the friction
stage's (the paper's mu r from the metadata times the measured radial load), as in
`rollpipe run`. The recovery grid over many runs is docs/VALIDATION.md.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from rollpipe.io.runfile import read_run
from rollpipe.stages import _stationary_ml, classify, friction, ingest
from rollpipe.stages._stationary_ml import evidence, stationary_ml
from rollpipe.stages.handoffs import BearingTorque
from tests.stages._chain_runs import after

SAMPLES = Path(__file__).resolve().parents[2] / "sample_runs"
CFG = classify.ClassifyConfig()


def _chain(run_id: str, cfg: classify.ClassifyConfig = CFG):
    run = read_run(str(SAMPLES / f"{run_id}.csv"))
    ing = ingest.run(run.frame, run.meta, ingest.IngestConfig())
    fr = friction.run(ing.frame, run.meta, friction.FrictionConfig(), after(ingest=ing))
    res = classify.run(fr.frame, run.meta, cfg, after(ingest=ing, friction=fr))
    truth = yaml.safe_load((SAMPLES / f"{run_id}.truth.yaml").read_text())
    return res.scalars, truth


def test_the_stable_sample_run_gets_its_aerodynamic_damping():
    """The issue's headline: least squares +0.047 on this run, truth -0.2455. The ML with
    the friction stage's bearing within 2.5 of its SEs of the truth, the total (bearing
    in) more negative, and the evidence names the method and the bearing."""
    s, truth = _chain("ftr_stable_a6")
    d_true = truth["totals"]["damping_total_median"]
    assert s["ml_status"] == "ok" and s["ml_method"] == "filter"
    assert abs(s["damping_ml"] - d_true) < 2.5 * s["damping_ml_se"], s
    assert s["damping_ml_total"] < s["damping_ml"]
    assert s["ml_bearing_nm"] > 0
    k_true = -truth["totals"]["dcl_dphi_total_median"]
    assert abs(s["stiffness_ml"] - k_true) < 2.5 * s["stiffness_ml_se"]
    assert "bearing" in s["verdict_evidence"] and "filter-error" in s["verdict_evidence"]


def test_a_misfit_withholds_the_estimates_and_keeps_the_diagnostics(monkeypatch):
    """Innovations whose whiteness p is below ``ml_misfit_p``: the run's estimates are
    withheld, the status says misfit with the p-value, and the diagnostics (fit p, order)
    stay. The filter's fit is the real one; only its whiteness p is set below the bound
    (a record the model misses, such as a forcing outside it, takes a grid run to make)."""
    real = _stationary_ml.CoulombFilterML

    class Misfit(real):
        def fit(self, *args, **kwargs):
            out = super().fit(*args, **kwargs)
            out.whiteness_p_ = 2e-4
            return out

    monkeypatch.setattr(_stationary_ml, "CoulombFilterML", Misfit)
    s, _ = _chain("ftr_stable_a6")
    assert s["ml_status"].startswith("misfit: the filter's innovations are not white"), s
    assert "p 0.0002 < 0.001" in s["ml_status"]
    assert math.isnan(s["damping_ml"]) and math.isnan(s["stiffness_ml_se"])
    assert s["ml_fit_p"] == 2e-4 and s["forcing_order"] in (1, 2)
    assert "maximum likelihood misfit" in s["verdict_evidence"]


def test_a_stiffness_known_only_broadly_is_not_identifiable():
    """The stiffness gate (``ml_max_stiffness_se``) reaches the estimator through the
    config: at a bound of 0.05 the stable sample run's K (log SE ~0.07) is withheld as
    not_identifiable, with its 95 % set in the status bracketing the fitted K, while the
    filter's diagnostics stay; at the default 0.30 the same run is fitted (the first test)."""
    s, _ = _chain("ftr_stable_a6", classify.ClassifyConfig(ml_max_stiffness_se=0.05))
    assert s["ml_status"].startswith("not_identifiable: the stiffness is known only"), s
    assert "log SE" in s["ml_status"] and "> 0.05" in s["ml_status"]
    assert math.isnan(s["stiffness_ml"]) and math.isnan(s["damping_ml"])
    assert math.isnan(s["damping_ml_total"])
    assert s["forcing_order"] in (1, 2) and s["ml_fit_p"] > 1e-3


def test_a_stuck_bearing_is_not_identifiable():
    """ftr_friction_a6: stick-slip, the friction stage finds the rig stuck ~68 % of the
    time; the motion then says little about the aerodynamics."""
    s, _ = _chain("ftr_friction_a6")
    assert s["verdict"] == "stable"
    assert s["ml_status"].startswith("not_identifiable: the bearing is stuck")
    assert math.isnan(s["damping_ml"])


def test_not_computed_says_why():
    t = np.arange(0, 30, 0.005)
    frame = pd.DataFrame({"time_s": t, "phi_rad": 0.01 * np.sin(t), "cl_balance": 0 * t})
    meta = {"ixx_kgm2": 1.0, "qbar_pa": 1e4, "area_m2": 0.5, "span_m": 1.0}
    out = stationary_ml(frame, meta, 0.0, None, 0.5, 10.0)
    assert out["ml_status"] == "not computed: metadata key 'velocity_mps' missing"
    meta["velocity_mps"] = 100.0
    out = stationary_ml(frame, meta, 25.0, None, 0.5, 10.0)
    assert out["ml_status"].startswith("not computed: stationary stretch 5.0 s < 10 s")
    stuck = BearingTorque("paper", 1e-3, None, None, 0.0, 0.9)
    out = stationary_ml(frame, meta, None, stuck, 0.5, 10.0)
    assert out["ml_status"].startswith("not_identifiable")
    out = stationary_ml(frame, meta, None, None, 0.5, 10.0)
    assert out["ml_status"].startswith("not computed: not stationary")


def test_evidence_says_a_misfit():
    ml = {
        "ml_status": "ok",
        "ml_method": "filter",
        "ml_bearing_nm": 0.97,
        "ml_fit_p": 0.001,
        "ml_duration_s": 40.0,
        "forcing_order": 2,
        "damping_ml": -0.25,
        "damping_ml_se": 0.04,
        "stiffness_ml": 0.0125,
        "stiffness_ml_se": 0.001,
    }
    text = evidence(ml)
    assert "MISFIT (fit p 0.001)" in text and "0.97 N m" in text
    assert (
        evidence({"ml_status": "not_identifiable: x"}) == "; maximum likelihood not_identifiable: x"
    )
