"""Derivatives stage on low-noise simulated runs: the path totals against the truth."""

from __future__ import annotations

import numpy as np
import pytest

from rollpipe.stages import derivatives
from rollpipe.stages.handoffs import FittedFuzzy, Upstream
from tests.stages._chain_runs import LOW_NOISE, WING_ROCK, chain, sample_run, simulate, truth_series

STIFF = {"model": "derivative", "cl_beta": [-0.12], "cl_p": -0.10, "cl_betadot": 0.5}


@pytest.fixture(scope="module", params=["wing_rock", "decay"])
def low_noise(request):
    if request.param == "wing_rock":
        frame, meta, truth = simulate("lowwr", WING_ROCK, LOW_NOISE, 5)
    else:  # a stable model released from 25 deg: a free decay
        frame, meta, truth = simulate(
            "lowdecay", STIFF, LOW_NOISE, 9, duration_s=20.0, initial={"phi_deg": 25.0}
        )
    return frame, meta, truth, chain(frame, meta)


def test_median_stiffness_within_10_percent(low_noise):
    frame, _, truth, (_, _, res) = low_noise
    rows, true = truth_series(frame, truth, "dcl_dphi_total")
    est = res.frame["dcl_dphi_total"].to_numpy()[rows]
    ok = np.isfinite(est)
    assert abs(np.median(est[ok]) / np.median(true[ok]) - 1) < 0.10


def test_damping_total_rms_error_within_25_percent(low_noise):
    frame, _, truth, (_, _, res) = low_noise
    rows, true = truth_series(frame, truth, "damping_total")
    est = res.frame["damping_total"].to_numpy()[rows]
    ok = np.isfinite(est)
    err = np.sqrt(np.mean((est[ok] - true[ok]) ** 2))
    assert err <= 0.25 * np.sqrt(np.mean(true[ok] ** 2)), err


def test_columns_nan_off_kept_and_ident_in_range(low_noise):
    _, _, _, (_, _, res) = low_noise
    out = res.frame
    kept = out["kept"].to_numpy()
    for col in derivatives.COLUMNS:
        assert col in out.columns
        assert np.isfinite(out[col].to_numpy()[kept]).all(), col
        assert np.isnan(out[col].to_numpy()[~kept]).all(), col
    for name in derivatives.IDENT:
        v = out[f"{name}_ident"].to_numpy()[kept]
        assert ((v >= 0) & (v <= 1)).all(), name
    # one run: the totals along the motion are determined (a near-periodic cycle
    # separates stiffness from damping only through its scatter), the partials not
    med = res.scalars["ident_median"]
    assert med["damping_total"] > 0.3 and med["dcl_dphi_total"] > 0.3, med
    for name in ("clbeta", "clphi", "clp", "clbetadot", "cl_alpha_phi"):
        assert med[name] < 0.1, (name, med)


def test_paper_combinations_follow_their_definitions(low_noise):
    _, meta, _, (_, _, res) = low_noise
    out = res.frame[res.frame["kept"]]
    a, phi = out["alpha_rad"], out["phi_rad"]
    np.testing.assert_allclose(out["clp_osc"], out["clp"] + out["clbetadot"] * np.sin(a))
    np.testing.assert_allclose(out["c_phi"], out["clphi"] + out["cl_alpha_phi"] * a)
    np.testing.assert_allclose(out["dcl_alphaphi"], out["cl_alpha_phi"] * a * phi)
    np.testing.assert_allclose(out["stiffness_k"], -out["dcl_dphi_total"])


def test_wing_rock_sample_run_damping_sign_by_amplitude():
    frame, meta, truth = sample_run("ftr_wingrock_a4p85")
    _, _, res = chain(frame, meta)
    out = res.frame[res.frame["kept"]]
    phi = np.degrees(np.abs(out["phi_rad"].to_numpy()))
    damp = out["damping_total"].to_numpy()
    amp = truth["motion"]["phi_amplitude_deg"]
    # destabilising (positive) near level, damped (negative) near the cycle's extremes
    assert np.median(damp[phi < 0.3 * amp]) > 0
    assert np.median(damp[phi > 0.8 * amp]) < 0


def test_refits_the_model_when_it_is_not_in_memory(low_noise):
    frame, meta, _, (r1, r2, res) = low_noise
    without_model = FittedFuzzy.from_outputs(r2.scalars, {})  # as if not saved
    with pytest.warns(RuntimeWarning, match="refitting"):
        again = derivatives.run(
            r2.frame, meta, derivatives.DerivativesConfig(), Upstream.of(without_model)
        )
    np.testing.assert_allclose(
        again.frame["dcl_dphi_total"], res.frame["dcl_dphi_total"], rtol=1e-6, atol=1e-9
    )


def test_bootstrap_standard_errors_of_the_totals(low_noise):
    _, _, _, (_, _, res) = low_noise
    out, s = res.frame, res.scalars
    kept = out["kept"].to_numpy()
    for col in ("dcl_dphi_total", "damping_total"):
        se = out[f"{col}_se"].to_numpy()
        assert np.isfinite(se[kept]).all() and (se[kept] >= 0).all()
        assert np.isnan(se[~kept]).all()
        assert s[f"{col}_median_se"] > 0
    assert s["bootstrap_replicates"] == derivatives.DerivativesConfig().bootstrap
    assert s["bootstrap_block_rows"] >= 20  # blocks span the coloured residual's memory


def test_spread_across_equally_good_structures(low_noise):
    _, _, _, (_, r2, res) = low_noise
    s = res.scalars
    model = r2.models["model"]
    structures = s["structures_compared"]
    assert structures[0] == {k: v for k, v in model.structure_.items() if v >= 1}
    assert len(structures) == len({tuple(sorted(d.items())) for d in structures})  # distinct
    for col in ("dcl_dphi_total", "damping_total"):
        lo, hi = s[f"{col}_median_structure_range"]
        med, tol = s[f"{col}_median"], 1e-9 * abs(s[f"{col}_median"])  # refit rounding
        assert lo - tol <= med <= hi + tol  # the fitted structure is one of them
        sd = res.frame[f"{col}_structure_sd"].to_numpy()[res.frame["kept"].to_numpy()]
        assert np.isfinite(sd).all() and (sd >= 0).all()
