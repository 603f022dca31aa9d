"""The one coefficient of determination (physics.stats.r2_score)."""

from __future__ import annotations

import numpy as np

from rollpipe.physics.stats import r2_score


def test_r2_score_plain_and_weighted():
    rng = np.random.default_rng(0)
    y = rng.standard_normal(500)
    pred = y + 0.1 * rng.standard_normal(500)
    plain = r2_score(y, pred)
    expected = 1.0 - np.sum((y - pred) ** 2) / np.sum((y - y.mean()) ** 2)
    assert plain == expected
    # unit weights give the plain value; zero weights drop rows
    assert abs(r2_score(y, pred, np.ones(500)) - plain) < 1e-14
    w = np.r_[np.ones(300), np.zeros(200)]
    assert abs(r2_score(y, pred, w) - r2_score(y[:300], pred[:300])) < 1e-12
    assert r2_score(y, y) == 1.0


def test_r2_score_is_nan_for_a_constant_target():
    y = np.full(10, 2.0)
    assert np.isnan(r2_score(y, y + 1.0))
    assert np.isnan(r2_score(y, y, np.ones(10)))


def test_ljung_box_has_its_size_on_white_noise_and_rejects_an_ar1():
    from scipy import stats as sps

    from rollpipe.physics.stats import ljung_box

    rng = np.random.default_rng(11)
    p = np.array([sps.chi2.sf(ljung_box(rng.standard_normal(2000), 20), 20) for _ in range(400)])
    # p <= 0.05 on 5 % of 400 (binomial sd 4.4): 2.5 sd either side
    assert 9 <= np.count_nonzero(p <= 0.05) <= 31
    e = rng.standard_normal(2000)
    ar = np.zeros_like(e)
    for k in range(1, e.size):
        ar[k] = 0.2 * ar[k - 1] + e[k]
    assert sps.chi2.sf(ljung_box(ar, 20), 20) < 1e-6
