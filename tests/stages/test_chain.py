"""Identification chain end to end, and the campaign-level fit over runs at several theta."""

from __future__ import annotations

import numpy as np
import pytest

from rollpipe.columns import PAPER_INPUTS
from rollpipe.models.campaign import fit_campaign
from rollpipe.stages import REGISTRY, fuzzy_fit
from rollpipe.stages.handoffs import FittedFuzzy
from tests.stages._chain_runs import (
    CAMPAIGN_AERO,
    CAMPAIGN_THETAS,
    LOW_NOISE,
    WING_ROCK,
    after,
    chain,
    simulate,
)


def _campaign(prefix: str, aero: dict):
    """Five runs of one configuration at CAMPAIGN_THETAS, released from 25 deg."""
    out = []
    for i, theta in enumerate(CAMPAIGN_THETAS):
        frame, meta, _ = simulate(
            f"{prefix}{i}",
            aero,
            LOW_NOISE,
            100 + i,
            duration_s=20.0,
            rig={"theta_deg": theta},
            initial={"phi_deg": 25.0},
        )
        out.append((frame, meta))
    return out


@pytest.fixture(scope="module")
def campaign_runs():
    return _campaign("camp", CAMPAIGN_AERO)


def _true_clbeta(fit):
    alpha = np.concatenate([f["theta_rad"] for f in fit.derivatives])  # ~alpha on each run
    return -0.10 - 1.0 * (alpha - np.deg2rad(6.0))


def test_campaign_separates_clbeta_and_its_alpha_derivative(campaign_runs):
    fit = fit_campaign([f for f, _ in campaign_runs], [m for _, m in campaign_runs])
    med = fit.scalars["campaign_median"]
    est = np.concatenate([f["clbeta"] for f in fit.derivatives])
    assert abs(np.median(est) / np.median(_true_clbeta(fit)) - 1) < 0.2
    assert abs(med["clbeta_alpha"] / -1.0 - 1) < 0.2, med["clbeta_alpha"]
    assert med["clbeta_ident"] > 0.75 and med["clbeta_alpha_ident"] > 0.75, med
    assert fit.scalars["campaign_heldout"] == "leave one run out"


def test_single_run_marks_the_alpha_derivative_undetermined(campaign_runs):
    # a decaying run spends most of its points near wings level, where clbeta is
    # determined (stiffness = Clbeta sin theta); the sustained runs below test clbeta
    frame, meta = campaign_runs[2]
    fit = fit_campaign([frame], [meta])
    med = fit.scalars["campaign_median"]
    assert med["clbeta_alpha_ident"] < 0.1 and med["clalpha_ident"] < 0.1, med


@pytest.fixture(scope="module")
def sustained_runs():
    """The campaign configuration with little damping: the runs roll +-25 deg throughout."""
    return _campaign("sust", dict(CAMPAIGN_AERO, cl_p=-0.01))


def test_sustained_campaign_separates_clbeta_and_its_alpha_derivative(sustained_runs):
    fit = fit_campaign([f for f, _ in sustained_runs], [m for _, m in sustained_runs])
    med = fit.scalars["campaign_median"]
    alpha = np.concatenate([f["alpha_rad"].to_numpy() for f, _ in sustained_runs])
    truth = -0.10 - 1.0 * (alpha - np.deg2rad(6.0))
    est = np.concatenate([f["clbeta"] for f in fit.derivatives])
    assert abs(np.median(est) / np.median(truth) - 1) < 0.2
    assert np.sqrt(np.mean((est - truth) ** 2)) < 0.1 * np.sqrt(np.mean(truth**2))
    assert abs(med["clbeta_alpha"] / -1.0 - 1) < 0.2, med["clbeta_alpha"]
    # alpha and beta^2 fall together on every run (partly collinear): 1/VIF above 0.4
    assert med["clbeta_ident"] > 0.75 and med["clbeta_alpha_ident"] > 0.4, med


def test_sustained_single_runs_leave_clbeta_and_its_alpha_derivative_undetermined(
    sustained_runs,
):
    for frame, meta in sustained_runs:
        fit = fit_campaign([frame], [meta])
        med = fit.scalars["campaign_median"]
        assert med["clbeta_ident"] < 0.1, (meta["theta_deg"], med)
        assert med["clbeta_alpha_ident"] < 0.1 and med["clalpha_ident"] < 0.1, med
    # ... but at wings level the run's roll stiffness is Clbeta sin(theta): determined
    frame, meta = sustained_runs[2]
    d = fit_campaign([frame], [meta]).derivatives[0]
    beta = np.abs(frame["beta_rad"].to_numpy())
    level, flank = beta < 0.1 * beta.max(), beta > 0.6 * beta.max()
    assert np.median(d["clbeta_ident"][level]) > 0.2
    assert np.median(d["clbeta_ident"][flank]) < 0.1
    truth = -0.10 - 1.0 * (frame["alpha_rad"].to_numpy() - np.deg2rad(6.0))
    assert np.median(np.abs(d["clbeta"][level] / truth[level] - 1)) < 0.1


def test_chain_is_registered_and_fuzzy_model_travels_as_a_model():
    for name in ("filter", "fuzzy_fit", "derivatives"):
        assert name in REGISTRY
    frame, meta, _ = simulate("chain", WING_ROCK, LOW_NOISE, 21, duration_s=20.0)
    r1, r2, r3 = chain(frame, meta)
    model = r2.models["model"]
    np.testing.assert_allclose(model.predict(frame[model.feature_names_]), r2.frame["cl_model"])
    assert not any(k.startswith("_") for k in r2.scalars)  # scalars are JSON-able values
    handed = after(fuzzy_fit=r2).get(FittedFuzzy)
    assert handed.model is model and handed.inputs == tuple(r2.scalars["fuzzy_inputs"])
    assert {"fit_r2", "fit_r2_filtered", "fit_r2_heldout", "fit_rms"} <= set(r2.scalars)
    assert r2.scalars["fit_r2_filtered"] > 0.95
    assert "mach" not in r2.scalars["fuzzy_inputs"]  # rollpipe's default: state and rates
    # the paper's eight inputs: the constant Mach number drops out
    paper = fuzzy_fit.run(
        r1.frame,
        meta,
        fuzzy_fit.FuzzyFitConfig(
            inputs=PAPER_INPUTS, nodes=dict.fromkeys(PAPER_INPUTS, 1), estimator="lstsq"
        ),
        after(filter=r1),
    )
    assert "mach" in paper.scalars["fuzzy_dropped"]
