"""Instrumental-variable consequents of the fuzzy model: consistent where least squares
is biased by noise that also drove the input."""

from __future__ import annotations

import numpy as np

from rollpipe.models.fuzzy import FuzzyModel


def _ar_data(n=20000, a=0.95, b=-0.5, seed=0):
    """x driven by the same coloured shock that is in y: LS on y ~ x is biased."""
    rng = np.random.default_rng(seed)
    e = rng.standard_normal(n)
    shock = np.convolve(e, np.ones(3) / 3, mode="same")  # short correlation (2 samples)
    x = np.zeros(n)
    for i in range(1, n):
        x[i] = a * x[i - 1] + shock[i]
    y = b * x + shock
    return x, y


def test_iv_removes_the_bias_least_squares_has():
    x, y = _ar_data()
    X = x[:, None]
    ls = FuzzyModel(nodes={"x": 1}, cv_blocks=0).fit(X[10:], y[10:], ["x"])
    slope_ls = float(ls.gradient(np.array([[0.0]]))[0, 0])
    iv = FuzzyModel(nodes={"x": 1}, cv_blocks=0).fit(X[10:], y[10:], ["x"])
    iv.refit_iv(X[10:], y[10:], np.roll(X, 5, axis=0)[10:])
    slope_iv = float(iv.gradient(np.array([[0.0]]))[0, 0])
    assert abs(slope_ls - -0.5) > 0.05  # the bias is real (-0.435 here)
    assert abs(slope_iv - -0.5) < abs(slope_ls - -0.5) / 4, (slope_ls, slope_iv)
    assert iv.estimator_ == "iv" and np.isnan(iv.cv_r2_)


def test_iv_equals_least_squares_when_the_instrument_is_the_input():
    rng = np.random.default_rng(1)
    X = rng.uniform(-1, 1, size=(3000, 2))
    y = np.sin(2 * X[:, 0]) + X[:, 1] ** 2 + 0.01 * rng.standard_normal(3000)
    ls = FuzzyModel(nodes={"a": 3, "b": 3}, cv_blocks=0).fit(X, y, ["a", "b"])
    pred = ls.predict(X)
    iv = FuzzyModel(nodes={"a": 3, "b": 3}, cv_blocks=0).fit(X, y, ["a", "b"]).refit_iv(X, y, X)
    np.testing.assert_allclose(iv.predict(X), pred, atol=1e-8)
