"""The bearing by indirect inference (rollpipe.models.bearing_ml) against known truth.

The records with a bearing come from rollpipe's own simulator (RK4 rig, Coulomb
stick-slip with static friction 1.2x, the sample effects): a different integrator from
the estimator's Euler loop, so agreement is not the estimator reproducing itself. The
whole grid (13 cells x 10 seeds) is `make validate` (docs/VALIDATION.md); this is its
centre cell on four seeds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rollpipe.errors import NotFittedError
from rollpipe.models.bearing_ml import Bearing, BearingML, simulate_record
from rollpipe.models.linear_ml import LinearRollML, RigConstants
from tools import validate_ml

RIG = RigConstants(alpha=30000 * 0.12 * 0.6 / 0.05, beta=0.6 / (2 * 265.0))
#: K, D, log a (8 Hz), log s (rms 3e-4 at 200 Hz), log n1, log n2
THETA = np.array(
    [
        0.0125,
        -0.246,
        math.log(2 * math.pi * 8),
        math.log(2 * 9e-8 * 2 * math.pi * 8 / 0.005),
        math.log(math.radians(0.01) ** 2),
        math.log(1e-4**2),
    ]
)


def test_simulator_units_match_the_likelihood():
    """Without a bearing the estimator's simulator is the linear model the likelihood
    assumes, in its normalisation: fitting its records gives back (K, D) and the
    turbulence level (median of 6 seeds; each has ~10 % SE, the median ~5 %)."""
    fits = []
    for seed in range(6):
        phi, cl, stuck = simulate_record(
            9001, 0.005, RIG, THETA, 1, Bearing(), np.random.default_rng(seed)
        )
        assert stuck == 0.0
        m = LinearRollML(orders=(1,)).fit(np.arange(9001) * 0.005, phi, cl, RIG)
        fits.append(m.chosen_.theta)
    med = np.median(fits, axis=0)
    assert abs(med[0] / THETA[0] - 1) < 0.15
    assert abs(med[1] / THETA[1] - 1) < 0.15
    # the level: s / a^2 is the flat part of the spectrum, well determined
    assert abs((med[3] - 2 * med[2]) - (THETA[3] - 2 * THETA[2])) < 0.3


def test_no_bearing_is_the_linear_likelihood():
    t = np.arange(6001) * 0.005
    phi, cl, _ = simulate_record(6001, 0.005, RIG, THETA, 1, Bearing(), np.random.default_rng(3))
    ml = BearingML().fit(t, phi, cl, RIG, Bearing())
    lin = LinearRollML().fit(t, phi, cl, RIG)
    assert ml.method_ == "whittle"
    assert ml.damping_ == lin.damping_ and ml.stiffness_se_ == lin.stiffness_se_
    assert ml.summary()["ml_method"] == "whittle"


def test_a_stuck_rig_sticks():
    """A Coulomb torque far above the aerodynamic moment holds the simulated rig."""
    _, _, stuck = simulate_record(
        4001,
        0.005,
        RIG,
        THETA,
        1,
        Bearing(coulomb_rad_s2=500.0, static_factor=1.2),
        np.random.default_rng(0),
    )
    assert stuck > 0.9


def test_not_fitted():
    with pytest.raises(NotFittedError):
        BearingML().summary()


@pytest.fixture(scope="module")
def centre_runs():
    return [validate_ml.one((validate_ml.CENTRE, seed)) for seed in range(4)]


def test_damping_with_the_sample_bearing(centre_runs):
    """The sample bearing (mu r N ~ 1 N m, its equivalent damping ~ -0.08 beside D -0.25):
    every seed within 3 of its standard errors of the truth (each fails with probability
    0.3 % if the SE is right), the bearing taken out of the total, and least squares on
    the same records wrong in sign (the issue's proof that the check can fail)."""
    for r in centre_runs:
        assert r["status"] == "ok"
        assert abs(r["D"] - r["D_true"]) < 3 * r["D_se"], r
        assert abs(r["K"] - r["K_true"]) < 3 * r["K_se"], r
        assert r["D_total"] < r["D"]  # the bearing damps: the total is more negative
        assert r["D_ls"] > 0.0  # equation error: the wrong sign
    d = np.array([r["D"] for r in centre_runs])
    assert np.all(d < 0)
