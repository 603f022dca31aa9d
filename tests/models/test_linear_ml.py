"""Maximum likelihood of the linear roll model (rollpipe.models.linear_ml) on simulated
turbulence-driven records with known stiffness and damping.

The records come from the exact discretisation of the linear rig driven by first-order
(Ornstein-Uhlenbeck) turbulence, encoder and balance noise added: the model the
estimator assumes, so these tests check consistency, the Cramer-Rao standard errors and
the goodness-of-fit test, and that least squares fails on the same records (proof that
the test can fail). What the estimator does NOT handle yet is written in its module doc
and in docs/IDENTIFICATION.md: the Coulomb bearing (a feedback, not an open-loop input).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from rollpipe.errors import NotFittedError
from rollpipe.models.linear_ml import LinearRollML, RigConstants

#: the sample rig (tests/conftest FTR_META): qbar 30 kPa, S 0.12 m^2, b 0.6 m, I 0.05
RIG = RigConstants(alpha=30000 * 0.12 * 0.6 / 0.05, beta=0.6 / (2 * 265.0))
K_TRUE, D_TRUE = 0.0125, -0.246  # the stable sample run's totals (3.7 Hz, zeta 0.26)


def linear_run(seed: int, duration_s: float = 30.0, fs: float = 200.0, u_rms: float = 0.0):
    """(t, phi_meas, cl_meas, u) of the linear rig; u an exogenous torque if u_rms > 0."""
    rng = np.random.default_rng(seed)
    a, w_rms = 2 * math.pi * 8.0, 3e-4  # turbulence corner 8 Hz, rms 3e-4 in Cl
    A = np.array(
        [[0, 1, 0], [-RIG.alpha * K_TRUE, RIG.alpha * D_TRUE * RIG.beta, RIG.alpha], [0, 0, -a]]
    )
    Q = np.zeros((3, 3))
    Q[2, 2] = 2 * a * w_rms**2
    dt = 1.0 / fs
    M = np.zeros((6, 6))
    M[:3, :3], M[:3, 3:], M[3:, 3:] = -A, Q, A.T
    E = expm(M * dt)  # Van Loan: the exact transition and its noise covariance
    Ad = E[3:, 3:].T
    L = np.linalg.cholesky(Ad @ E[:3, 3:] + 1e-30 * np.eye(3))
    Bd = np.linalg.solve(A, (Ad - np.eye(3)))[:, 1]  # zero-order-hold input on p'
    n, burn = int(duration_s * fs) + 1, int(10 * fs)
    # an exogenous torque (a shaker), band-limited (2 Hz first order): held over a
    # sample it then differs from the continuous input by a negligible phase
    c = math.exp(-2 * math.pi * 2.0 * dt)
    white = rng.standard_normal(n + burn) * u_rms * math.sqrt(1 - c * c)
    u = np.empty(n + burn)
    level = 0.0
    for i in range(n + burn):
        level = c * level + white[i]
        u[i] = level
    x = np.zeros(3)
    X = np.empty((n, 3))
    for i in range(n + burn):
        x = Ad @ x + Bd * u[i] + L @ rng.standard_normal(3)
        if i >= burn:
            X[i - burn] = x
    phi, p, w = X.T
    cl = -K_TRUE * phi + D_TRUE * RIG.beta * p + w + 2e-4 * rng.standard_normal(n)
    phi_meas = phi + np.deg2rad(0.005) * rng.standard_normal(n)
    return np.arange(n) * dt, phi_meas, cl, u[burn:]


@pytest.fixture(scope="module")
def fits():
    out = []
    for seed in range(8):
        t, phi, cl, _ = linear_run(seed)
        out.append((LinearRollML(orders=(1,)).fit(t, phi, cl, RIG), t, phi, cl))
    return out


def test_recovers_stiffness_and_damping_over_seeds(fits):
    d = np.array([m.damping_ for m, *_ in fits])
    k = np.array([m.stiffness_ for m, *_ in fits])
    # a median of 8 with ~10 % relative SE each: its SE is ~4 %; 10 % is 2.5 of those
    assert abs(np.median(d) / D_TRUE - 1) < 0.10, d
    assert abs(np.median(k) / K_TRUE - 1) < 0.10, k
    z = [(m.damping_ - D_TRUE) / m.damping_se_ for m, *_ in fits]
    assert max(abs(v) for v in z) < 4.0, z  # no run far outside its own interval
    assert all(m.damping_ < 0 for m, *_ in fits)  # stable, as a stationary record requires


def test_least_squares_fails_on_the_same_records(fits):
    """Equation error: zero-lag covariances fix the damping near zero (issue 11)."""
    ls = []
    for _, t, phi, cl in fits:
        p_hat = np.gradient(phi, t) * RIG.beta
        design = np.column_stack([np.ones_like(phi), phi, p_hat])
        coef, *_ = np.linalg.lstsq(design, cl, rcond=None)
        ls.append(coef[2])
    assert abs(np.median(ls)) < 0.1 * abs(D_TRUE), ls  # nowhere near the truth


def test_fit_is_accepted_where_the_model_holds(fits):
    # under the model fit_p is uniform; all 8 below 0.01 has probability 1e-16
    assert sum(m.fit_p_ > 0.01 for m, *_ in fits) >= 6, [m.fit_p_ for m, *_ in fits]
    assert all(m.forcing_order_ == 1 for m, *_ in fits)


def test_an_exogenous_input_is_used_and_ignoring_it_is_flagged():
    t, phi, cl, u = linear_run(11, u_rms=60.0)
    with_u = LinearRollML(orders=(1,)).fit(t, phi, cl, RIG, u)
    without = LinearRollML(orders=(1,)).fit(t, phi, cl, RIG, None)
    assert abs(with_u.damping_ / D_TRUE - 1) < 0.10, with_u.damping_
    assert abs((with_u.damping_ - D_TRUE) / with_u.damping_se_) < 4
    assert without.fit_p_ < 1e-3  # the misfit is said, not hidden


def test_summary_names_and_not_fitted():
    with pytest.raises(NotFittedError):
        LinearRollML().summary()
    t, phi, cl, _ = linear_run(3, duration_s=20.0)
    s = LinearRollML(orders=(1,)).fit(t, phi, cl, RIG).summary()
    assert set(s) == {
        "damping_ml",
        "damping_ml_se",
        "stiffness_ml",
        "stiffness_ml_se",
        "forcing_order",
        "ml_fit_p",
    }


@pytest.mark.slow
def test_interval_coverage_over_40_seeds():
    """95 % intervals cover the truth on 88-98 % of runs (binomial: 40 runs, 2 SE)."""
    hits_d = hits_k = 0
    n = 40
    for seed in range(100, 100 + n):
        t, phi, cl, _ = linear_run(seed, duration_s=45.0)
        m = LinearRollML().fit(t, phi, cl, RIG)
        hits_d += abs(m.damping_ - D_TRUE) < 1.96 * m.damping_se_
        hits_k += abs(m.stiffness_ - K_TRUE) < 1.96 * m.stiffness_se_
    assert 0.85 <= hits_d / n <= 1.0 and 0.85 <= hits_k / n <= 1.0, (hits_d, hits_k)
