"""FuzzyModel: accuracy on known functions, gradients, structure search, persistence."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from rollpipe.errors import RollpipeError
from rollpipe.models import FuzzyModel, NotFittedError


def _rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(a**2)))


# ---------------------------------------------------------------- accuracy
def test_heldout_rms_on_smooth_trajectory_below_one_percent(trajectory_data):
    X, y = trajectory_data
    model = FuzzyModel().fit(X, y)
    rel = model.cv_rms_ / np.ptp(y)
    assert rel < 0.01, (rel, model.structure_)
    assert model.cv_r2_ > 0.999
    assert model.r2_ >= model.cv_r2_


def test_heldout_rms_on_scattered_points_below_one_percent(scattered_data):
    X, y, X_test, y_test = scattered_data
    model = FuzzyModel().fit(X, y)
    assert model.cv_rms_ / np.ptp(y) < 0.01
    # fresh points never seen in the fit, same box
    assert _rms(model.predict(X_test) - y_test) / np.ptp(y_test) < 0.01


def test_fixed_structure_matches_requested_nodes(scattered_data):
    X, y, _, _ = scattered_data
    model = FuzzyModel(nodes={"x0": 6, "x1": 2}).fit(X, y)
    assert model.structure_ == {"x0": 6, "x1": 2, "x2": 1, "x3": 1}
    assert model.premise_features_ == ["x0", "x1"]
    assert model.n_rules_ == 12
    assert model.n_coef_ == 12 * 5
    assert model.coef_.shape == (12, 5)
    np.testing.assert_allclose(model.nodes_["x0"], np.linspace(X[:, 0].min(), X[:, 0].max(), 6))
    assert model.search_log_ == []


def test_explicit_node_positions_and_quantile_placement(scattered_data):
    X, y, _, _ = scattered_data
    model = FuzzyModel(nodes={"x0": [-1.0, -0.3, 0.0, 0.3, 1.0]}).fit(X, y)
    np.testing.assert_array_equal(model.nodes_["x0"], [-1.0, -0.3, 0.0, 0.3, 1.0])
    q = FuzzyModel(nodes={"x0": 5}, placement="quantile").fit(X, y)
    inner = np.quantile(X[:, 0], [0.25, 0.5, 0.75])
    np.testing.assert_allclose(q.nodes_["x0"][1:-1], inner)


# --------------------------------------------------------------- gradient
def test_gradient_matches_finite_differences_of_predict(trajectory_data):
    X, y = trajectory_data
    model = FuzzyModel(nodes={"x0": 5, "x1": 3, "x2": 2}).fit(X, y)
    rng = np.random.default_rng(3)
    pts = rng.uniform(-0.95, 0.95, size=(300, 4))
    grad = model.gradient(pts)
    h = 1e-6
    fd = np.empty_like(grad)
    for j in range(4):
        e = np.zeros(4)
        e[j] = h
        fd[:, j] = (model.predict(pts + e) - model.predict(pts - e)) / (2 * h)
    # the analytic gradient is exact away from nodes; a central step crossing a node
    # (probability ~1e-6 here) would show up as an outlier
    np.testing.assert_allclose(grad, fd, rtol=1e-6, atol=1e-6)
    central = model.gradient(pts, method="central", rel_step=1e-5)
    np.testing.assert_allclose(central, grad, rtol=1e-5, atol=1e-5)


def test_gradient_of_smooth_function_close_to_truth(scattered_data):
    X, y, X_test, _ = scattered_data
    model = FuzzyModel().fit(X, y)
    x0, x1, x2, x3 = X_test.T
    sech2 = 1.0 / np.cosh(2.5 * x0) ** 2
    true = np.column_stack(
        [
            2.5 * sech2 * (1 + 0.3 * x1) + 0.4 * x3,
            0.3 * np.tanh(2.5 * x0) + 0.8 * x2,
            0.8 * x1,
            0.5 + 0.4 * x0,
        ]
    )
    err = model.gradient(X_test, method="central", rel_step=0.25) - true
    # derivatives of a piecewise fit are rougher than its values (measured: 0.7 % of
    # the largest |dy/dx0| for the tanh input, < 0.05 % for the others)
    rel = np.sqrt(np.mean(err**2, axis=0)) / np.abs(true).max(axis=0)
    assert np.all(rel < 0.03), rel
    err_analytic = model.gradient(X_test) - true
    assert np.all(np.sqrt(np.mean(err_analytic**2, axis=0)) / np.abs(true).max(axis=0) < 0.03)


def test_gradient_exact_for_affine_function():
    rng = np.random.default_rng(11)
    X = rng.uniform([-3.0, 10.0, 0.0], [3.0, 20.0, 0.01], size=(800, 3))
    slope = np.array([1.5, -0.2, 40.0])
    y = 0.7 + X @ slope
    model = FuzzyModel(nodes=[3, 4, 2], ridge=1e-10, ridge_affine=1e-10).fit(X, y)
    np.testing.assert_allclose(model.predict(X), y, atol=1e-7)
    for method in ("analytic", "central"):
        grad = model.gradient(X[:50], method=method)
        np.testing.assert_allclose(grad, np.tile(slope, (50, 1)), rtol=1e-5)


def test_gradient_exact_for_multilinear_function():
    rng = np.random.default_rng(12)
    X = rng.uniform(-1.0, 2.0, size=(1500, 3))
    a, b, c = X.T
    y = 1.0 + 2.0 * a - b + 3.0 * a * b * c
    # two nodes on a and b make the rule weights span {1, a, b, ab}; c enters the
    # affine consequents, so a*b*c is represented exactly
    model = FuzzyModel(nodes={"x0": 2, "x1": 2}, ridge=1e-12).fit(X, y)
    assert model.rms_ < 1e-6
    pts = rng.uniform(-0.9, 1.9, size=(100, 3))
    a, b, c = pts.T
    true = np.column_stack([2.0 + 3.0 * b * c, -1.0 + 3.0 * a * c, 3.0 * a * b])
    np.testing.assert_allclose(model.gradient(pts), true, atol=1e-5)


# ------------------------------------------------------------- structure
def test_search_gives_nonlinear_input_more_nodes_than_linear_one():
    rng = np.random.default_rng(5)
    X = rng.uniform(-1.0, 1.0, size=(4000, 3))
    y = np.tanh(3.0 * X[:, 0]) + 0.8 * X[:, 1] + 0.3 * X[:, 2] + 0.01 * rng.standard_normal(4000)
    model = FuzzyModel().fit(X, y, feature_names=["strong", "linear", "weak"])
    assert model.structure_["strong"] >= 3
    assert model.structure_["linear"] == 1
    assert model.structure_["strong"] > model.structure_["linear"]
    log = model.search_log_
    assert log[0]["step"] == 0 and not log[-1]["accepted"]
    assert all(entry["accepted"] for entry in log[1:-1])


def test_search_respects_rule_budget(scattered_data):
    X, y, _, _ = scattered_data
    model = FuzzyModel(max_rules=6, max_nodes=4).fit(X, y)
    assert model.n_rules_ <= 6
    assert max(model.structure_.values()) <= 4


def test_search_with_explicit_blocks(scattered_data):
    X, y, _, _ = scattered_data
    groups = np.repeat(np.arange(4), X.shape[0] // 4)
    model = FuzzyModel(cv_blocks=0).fit(X, y, blocks=groups)
    assert np.isfinite(model.cv_r2_)
    with pytest.raises(RollpipeError, match="cv_blocks"):
        FuzzyModel(cv_blocks=0).fit(X, y)


# ------------------------------------------------------ constant inputs
def test_constant_inputs_drop_out(scattered_data):
    X, y, X_test, y_test = scattered_data
    Xc = np.column_stack([X[:, :2], np.full(len(X), 0.8), X[:, 2:], np.zeros(len(X))])
    names = ["x0", "x1", "mach", "x2", "x3", "k"]
    model = FuzzyModel(nodes={"x0": 6, "mach": 3, "k": 4}).fit(Xc, y, feature_names=names)
    assert model.dropped_features_ == ["mach", "k"]
    assert model.active_features_ == ["x0", "x1", "x2", "x3"]
    assert model.structure_["mach"] == 0 and model.structure_["k"] == 0
    assert "mach" not in model.nodes_
    ref = FuzzyModel(nodes={"x0": 6}).fit(X, y)
    Xt = np.column_stack(
        [X_test[:, :2], np.full(len(X_test), 0.9), X_test[:, 2:], np.ones(len(X_test))]
    )
    np.testing.assert_allclose(model.predict(Xt), ref.predict(X_test), rtol=1e-12, atol=1e-12)
    grad = model.gradient(Xt[:20])
    assert np.all(grad[:, [2, 5]] == 0.0)
    widths = model.local_cell_widths(Xt[:20])
    assert np.all(np.isnan(widths[:, [2, 5]]))
    np.testing.assert_allclose(widths[:, 0], np.ptp(X[:, 0]) / 5)
    np.testing.assert_allclose(widths[:, 1], np.ptp(X[:, 1]))
    searched = FuzzyModel().fit(Xc, y, feature_names=names)
    assert searched.dropped_features_ == ["mach", "k"]


# --------------------------------------------------------- fitted state
@pytest.mark.parametrize("call", ["predict", "gradient", "save"])
def test_unfitted_model_raises(call, tmp_path):
    model = FuzzyModel()
    arg = tmp_path / "m.npz" if call == "save" else np.zeros((3, 2))
    with pytest.raises(NotFittedError, match="not fitted"):
        getattr(model, call)(arg)
    assert issubclass(NotFittedError, ValueError) and issubclass(NotFittedError, AttributeError)


def test_save_load_round_trip(tmp_path, trajectory_data):
    X, y = trajectory_data
    names = ["alpha", "beta", "phi", "p_hat"]
    model = FuzzyModel(nodes={"alpha": 4, "phi": 3}).fit(X, y, feature_names=names)
    path = tmp_path / "sub" / "04_fuzzy_fit.model.npz"
    model.save(path)
    assert sorted(p.name for p in path.parent.iterdir()) == [path.name]  # no temp file left
    loaded = FuzzyModel.load(path)
    pts = np.random.default_rng(1).uniform(-1, 1, size=(500, 4))
    np.testing.assert_array_equal(loaded.predict(pts), model.predict(pts))
    np.testing.assert_array_equal(loaded.gradient(pts), model.gradient(pts))
    assert loaded.feature_names_ == names
    assert loaded.structure_ == model.structure_
    assert loaded.get_params() == model.get_params()
    for attr in ("r2_", "cv_r2_", "rms_", "n_rules_", "n_coef_", "condition_"):
        assert getattr(loaded, attr) == getattr(model, attr)
    # a name without the .npz suffix is written as given (np.savez would append one)
    other = tmp_path / "model.bin"
    model.save(other)
    assert other.exists()
    np.testing.assert_array_equal(FuzzyModel.load(other).predict(pts), model.predict(pts))


def test_save_load_after_search_keeps_log(tmp_path, scattered_data):
    X, y, X_test, _ = scattered_data
    model = FuzzyModel(max_rules=8).fit(X, y)
    model.save(tmp_path / "m.npz")
    loaded = FuzzyModel.load(tmp_path / "m.npz")
    assert loaded.search_log_ == model.search_log_
    assert loaded.get_params()["nodes"] is None
    np.testing.assert_array_equal(loaded.predict(X_test), model.predict(X_test))


def test_fit_is_deterministic(trajectory_data):
    X, y = trajectory_data
    a = FuzzyModel(max_rules=20).fit(X, y)
    b = FuzzyModel(max_rules=20).fit(X, y)
    np.testing.assert_array_equal(a.coef_, b.coef_)
    assert a.search_log_ == b.search_log_
    c = FuzzyModel(nodes=a.structure_, mode="lms", lms_max_iter=300).fit(X, y)
    d = FuzzyModel(nodes=a.structure_, mode="lms", lms_max_iter=300).fit(X, y)
    np.testing.assert_array_equal(c.coef_, d.coef_)


# ------------------------------------------------------- solvers, modes
def test_lsmr_on_sparse_design_agrees_with_cholesky(scattered_data):
    X, y, X_test, _ = scattered_data
    chol = FuzzyModel(nodes={"x0": 5, "x1": 2}).fit(X, y)
    lsmr = FuzzyModel(nodes={"x0": 5, "x1": 2}, solver="lsmr").fit(X, y)
    np.testing.assert_allclose(lsmr.predict(X_test), chol.predict(X_test), atol=1e-7)


def test_lms_mode_reaches_comparable_r2_on_easy_case():
    rng = np.random.default_rng(9)
    X = rng.uniform(-1.0, 1.0, size=(3000, 2))
    y = X[:, 0] ** 2 + 0.5 * X[:, 1] + 0.02 * rng.standard_normal(3000)
    ls = FuzzyModel(nodes={"x0": 3}).fit(X, y)
    lms = FuzzyModel(nodes={"x0": 3}, mode="lms").fit(X, y)
    assert lms.mode == "lms" and lms.n_iter_ > 0
    assert lms.r2_ > ls.r2_ - 2e-3, (lms.r2_, ls.r2_)
    assert lms.r2_ <= ls.r2_ + 1e-9  # least squares is the optimum on the same structure
    assert np.isnan(lms.cv_r2_)
    its = [it for it, _ in lms.lms_history_]
    assert its == sorted(its)
    target = FuzzyModel(nodes={"x0": 3}, mode="lms", lms_target_r2=0.9).fit(X, y)
    assert target.r2_ >= 0.9 and target.n_iter_ < lms.n_iter_


def test_standardisation_improves_conditioning():
    rng = np.random.default_rng(4)
    n = 2000
    alpha = 0.15 + 0.02 * np.sin(np.linspace(0, 60, n))  # rad, small spread
    mach = 0.8 + 1e-3 * rng.standard_normal(n)  # large offset, tiny spread
    X = np.column_stack([alpha, mach])
    y = np.sin(40 * alpha) + 0.1 * (mach - 0.8) / 1e-3
    # the unregularised problem: what standardisation alone buys
    std = FuzzyModel(nodes={"x0": 4}, ridge_affine=1e-9).fit(X, y)
    raw = FuzzyModel(nodes={"x0": 4}, standardize=False, ridge_affine=1e-9).fit(X, y)
    assert std.condition_ < 1e9
    assert raw.condition_ > 100 * std.condition_


# ------------------------------------------------------------ input checks
def test_dataframe_input_and_column_order(scattered_data):
    X, y, X_test, _ = scattered_data
    frame = pd.DataFrame(X, columns=["a", "b", "c", "d"])
    model = FuzzyModel(nodes={"a": 4}).fit(frame, y)
    assert model.feature_names_ == ["a", "b", "c", "d"]
    test = pd.DataFrame(X_test, columns=["a", "b", "c", "d"])
    np.testing.assert_array_equal(model.predict(test[["d", "c", "b", "a"]]), model.predict(X_test))
    with pytest.raises(ValueError, match="lacks"):
        model.predict(test[["a", "b"]])


def test_bad_inputs_give_clear_errors(scattered_data):
    X, y, _, _ = scattered_data
    with pytest.raises(RollpipeError, match="did you mean 'x1'"):
        FuzzyModel(nodes={"x11": 3}).fit(X, y)
    with pytest.raises(RollpipeError, match="mode"):
        FuzzyModel(mode="gradient").fit(X, y)
    with pytest.raises(RollpipeError, match="strictly increasing"):
        FuzzyModel(nodes={"x0": [0.0, 0.0, 1.0]}).fit(X, y)
    with pytest.raises(ValueError, match="rows"):
        FuzzyModel().fit(X, y[:-1])
    bad = X.copy()
    bad[3, 2] = np.nan
    with pytest.raises(ValueError, match="x2"):
        FuzzyModel().fit(bad, y)
    model = FuzzyModel(nodes=2).fit(X, y)
    with pytest.raises(ValueError, match="expected"):
        model.predict(X[:, :3])


def test_summary_scalars(scattered_data):
    X, y, _, _ = scattered_data
    summary = FuzzyModel(nodes={"x0": 5}).fit(X, y).summary()
    assert set(summary) >= {"r2", "r2_heldout", "rms", "structure", "n_coef", "condition"}
    assert summary["n_coef"] == 25


# ----------------------------------------------------------- sample weights
def test_zero_weight_rows_are_out_of_the_fit_but_get_heldout_predictions(trajectory_data):
    X, y = trajectory_data
    rng = np.random.default_rng(8)
    spikes = rng.choice(len(y), size=60, replace=False)
    y_spiky = y.copy()
    y_spiky[spikes] += 50.0 * np.ptp(y)
    keep = np.ones(len(y))
    keep[spikes] = 0.0
    nodes = {"x0": 5, "x1": 3}
    clean = FuzzyModel(nodes=nodes).fit(X, y, sample_weight=keep)
    weighted = FuzzyModel(nodes=nodes).fit(X, y_spiky, sample_weight=keep)
    # what the zero-weight rows hold does not matter at all
    np.testing.assert_allclose(weighted.predict(X), clean.predict(X), rtol=1e-9, atol=1e-12)
    # and the fit is close to one on all (spike-free) rows
    full = FuzzyModel(nodes=nodes).fit(X, y)
    assert _rms(weighted.predict(X) - full.predict(X)) < 1e-3 * np.ptp(y)
    assert weighted.cv_pred_.shape == y.shape and np.all(np.isfinite(weighted.cv_pred_))
    # scores are over the kept rows; the spikes stand out in the held-out prediction
    assert abs(weighted.cv_r2_ - clean.cv_r2_) < 1e-4
    assert np.all(np.abs(y_spiky[spikes] - weighted.cv_pred_[spikes]) > 40 * np.ptp(y))
    lsmr = FuzzyModel(nodes=nodes, solver="lsmr").fit(X, y_spiky, sample_weight=keep)
    np.testing.assert_allclose(lsmr.predict(X), weighted.predict(X), atol=1e-6 * np.ptp(y))
    lms = FuzzyModel(nodes=nodes, mode="lms", lms_max_iter=3000).fit(X, y_spiky, sample_weight=keep)
    assert lms.r2_ > 0.99


def test_sample_weight_equals_row_subset_fit(scattered_data):
    X, y, X_test, _ = scattered_data
    keep = np.arange(len(y)) % 3 != 0
    nodes = {"x0": [-1.0, -0.5, 0.0, 0.5, 1.0], "x1": [-1.0, 1.0]}
    sub = FuzzyModel(nodes=nodes, ridge=1e-12, ridge_affine=0.0).fit(X[keep], y[keep])
    wtd = FuzzyModel(nodes=nodes, ridge=1e-12, ridge_affine=0.0).fit(
        X, y, sample_weight=keep.astype(float)
    )
    np.testing.assert_allclose(wtd.predict(X_test), sub.predict(X_test), atol=1e-7)
    assert wtd.r2_ == pytest.approx(sub.r2_, abs=1e-10)


def test_bad_sample_weight_rejected(scattered_data):
    X, y, _, _ = scattered_data
    for bad in (np.ones(3), -np.ones(len(y)), np.zeros(len(y))):
        with pytest.raises(ValueError, match="sample_weight"):
            FuzzyModel(nodes=2).fit(X, y, sample_weight=bad)
