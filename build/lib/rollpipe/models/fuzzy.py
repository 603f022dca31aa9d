"""Takagi-Sugeno fuzzy-logic model with hat memberships (Lan's algorithm, linear form).

The model of the first paper (refs 13-14 there) as a scikit-learn style estimator:
:class:`FuzzyModel` ``.fit(X, y) -> self``, ``.predict``, ``.gradient``, ``.save`` /
``FuzzyModel.load``. Fitted by sparse damped least squares on standardised inputs,
with the number of nodes per input chosen on held-out contiguous time blocks; the
paper's iterative (LMS) training is available as ``mode="lms"`` for comparison.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rollpipe.errors import NotFittedError, RollpipeError, did_you_mean
from rollpipe.models import _fuzzy_solvers as solve
from rollpipe.models._fuzzy_basis import RuleBasis, Scalings, scalings
from rollpipe.models._fuzzy_grad import gradient_analytic, gradient_central
from rollpipe.models._fuzzy_inputs import as_2d, check_finite, fitted_columns
from rollpipe.models._fuzzy_io import REPORT, read_model, save_model
from rollpipe.models._fuzzy_search import greedy_search, resolve_nodes
from rollpipe.models._membership import PLACEMENTS
from rollpipe.models._tsk_linalg import evaluate
from rollpipe.models.blocks import fold_labels
from rollpipe.physics.stats import r2_score

NodeSpec = None | int | Mapping[str, int | ArrayLike] | Sequence[int | ArrayLike]


class FuzzyModel:
    """Takagi-Sugeno fuzzy-logic model: hat memberships, affine rule consequents.

    Parameters
    ----------
    nodes : None, int, dict or list
        Structure. ``None``: chosen by greedy forward search on held-out time blocks.
        ``int``: that many nodes for every input. ``dict``: feature name -> node count
        or explicit node positions [input units]; unlisted inputs get one node. list:
        one entry (count or positions) per column. One node = not in the premise.
    ridge : float
        Tikhonov weight on the rule deviations from the global affine model
        (dimensionless: standardised inputs and output, mean squared error loss).
    ridge_affine : float
        Tikhonov weight on the slopes of the global affine model (not the intercept).
        On the free-to-roll rig alpha, beta and phi are nearly collinear; with 1e-9 their
        slopes took large opposing values that extrapolated wildly off the data
        (held-out R^2 -9e3 on a stick-slip run, -0.33 with 1e-4, which also moved a
        free decay's median stiffness from 0.95 to 0.98 of the truth).
    standardize : bool
        Scale inputs to zero mean and unit variance before building the consequents
        (keep True; False exists to show the conditioning it buys).
    mode : {"lstsq", "lms"}
        ``"lstsq"``: damped least squares (exact minimiser). ``"lms"``: the paper's
        gradient iterations on the same structure, from zero, until R^2 stops improving.
    solver : {"cholesky", "lsmr"}
        ``"cholesky"``: normal equations accumulated cell by cell, dense Cholesky.
        ``"lsmr"``: LSMR on the scipy.sparse design with appended damping rows
        (slower; a cross-check). Held-out scores always use the Cholesky path.
    placement : {"uniform", "quantile"}
        Node placement for node counts (see Notes).
    cv_blocks : int
        Number of contiguous time blocks for the held-out score and the structure
        search (k-fold over blocks); 0 or 1 disables the held-out score (the search
        then needs explicit ``blocks`` in ``fit``).
    min_gain : float
        Search stops when the best extra node lowers the held-out RMS by less than
        this fraction.
    max_nodes : int
        Most nodes per input in the search.
    max_rules : int
        Rule budget of the search (product of node counts of premise inputs). The
        default 64 (576 coefficients with 8 inputs) bounds a search that runs to the
        budget at about 2 s on 12,000 samples; raise it for campaign fits.
    const_tol : float
        An input whose range is at most ``const_tol * max(1, max|x|)`` is constant
        and drops out.
    lms_max_iter, lms_patience, lms_tol, lms_target_r2
        LMS stopping: at most ``lms_max_iter`` iterations; stop when R^2 gained less
        than ``lms_tol`` over ``lms_patience`` iterations (the paper's rule) or, if
        ``lms_target_r2`` is set, only when R^2 reaches it.

    Attributes
    ----------
    coef_ : ndarray, shape (n_rules_, 1 + n_active)
        Rule consequents ``[c0, c1..cd]`` in standardised units (see Notes).
    nodes_ : dict[str, ndarray]
        Nodes of each active input [input units].
    structure_ : dict[str, int]
        Node count per input (0 for a dropped input).
    feature_names_, active_features_, dropped_features_, premise_features_ : list[str]
    n_rules_, n_coef_ : int
    r2_, rms_ : float
        Fit-data R^2 and RMS residual [output units].
    cv_r2_, cv_rms_ : float
        Held-out R^2 and RMS over the time blocks (NaN when disabled or ``mode="lms"``).
    cv_pred_ : ndarray, shape (n,), or None
        Held-out prediction of every fit row from the model fitted without its block
        [output units] (not saved by :meth:`save`).
    condition_ : float
        1-norm condition estimate of the damped normal matrix (the design's own
        condition number is about its square root); NaN for ``mode="lms"``.
    search_log_ : list[dict]
        One entry per search step: candidate scores and the accepted structure.
    n_iter_, lms_history_
        LMS iterations and ``[(iteration, R^2), ...]`` (``mode="lms"`` only).

    Notes
    -----
    Input ``j`` with nodes ``t_0 < ... < t_{m-1}`` has hat memberships
    ``mu_ji(x) = max(0, 1 - |x - t_i| / h)``, ``h`` the adjacent cell width; they sum
    to one. Inputs clamp to ``[t_0, t_{m-1}]`` in the premise. A rule per node
    combination of the premise inputs (those with ``m >= 2``), weight
    ``w_r = prod_j mu_{j,i_j}``, consequent ``f_r = c_r0 + sum_k c_rk z_k`` affine in
    *all* active standardised inputs ``z_k = (x_k - mean_k)/std_k``, output
    ``y = ybar + s_y sum_r w_r f_r`` (``sum_r w_r = 1``). Each sample activates at most
    ``2**P`` rules. The loss is
    ``mean((y_s - A c)^2) + ridge |d|^2 + ridge_affine |g_slopes|^2`` with
    ``c_r = g + d_r``: empty or sparse cells shrink to the global affine model.

    Placement: ``"uniform"`` equally spaced over the fit data's range, ``"quantile"``
    at its quantiles (end nodes at min and max either way). Node ranges and the
    standardisation come from all fit data, also in the held-out folds.

    Solving: the design ``A`` (``n x q(R+1)``, ``q = 1 + n_active``, at most
    ``(2**P + 1) q`` non-zeros per row) is sparse. ``solver="cholesky"`` forms
    ``A^T A`` cell by cell without storing ``A`` (the samples of one premise cell
    share their ``2**P`` rules, so each cell adds one dense block), cost
    ``O(n (2**P q)^2 + (qR)^3)``, and solves the damped normal equations by Cholesky;
    squaring the condition number is acceptable because the inputs are standardised
    and the damping floors the spectrum (``condition_`` reports it). ``"lsmr"`` runs
    LSMR on ``A`` as a ``scipy.sparse`` matrix (``_tsk_linalg.design_matrix``).

    LMS (``mode="lms"``): the paper updates the consequent coefficients iteratively
    until R^2 stops changing (20,000 iterations there). Here: batch gradient steps
    ``c <- c - A_r^T (A_r c - y_s) / (n L)`` on the rule block only (the paper's
    parametrisation, no damping, start at zero), ``L`` the largest eigenvalue of
    ``A_r^T A_r / n`` by power iteration. Batch rather than per-sample updates, which
    would be a Python loop over samples; both converge to the least-squares optimum.
    With ``nodes=None`` the structure is still chosen by the least-squares search.
    """

    def __init__(
        self,
        nodes: NodeSpec = None,
        ridge: float = 1e-6,
        ridge_affine: float = 1e-4,
        standardize: bool = True,
        mode: str = "lstsq",
        solver: str = "cholesky",
        placement: str = "uniform",
        cv_blocks: int = 5,
        min_gain: float = 0.01,
        max_nodes: int = 8,
        max_rules: int = 64,
        const_tol: float = 1e-9,
        lms_max_iter: int = 20000,
        lms_patience: int = 500,
        lms_tol: float = 1e-5,
        lms_target_r2: float | None = None,
    ) -> None:
        self.nodes = nodes
        self.ridge = ridge
        self.ridge_affine = ridge_affine
        self.standardize = standardize
        self.mode = mode
        self.solver = solver
        self.placement = placement
        self.cv_blocks = cv_blocks
        self.min_gain = min_gain
        self.max_nodes = max_nodes
        self.max_rules = max_rules
        self.const_tol = const_tol
        self.lms_max_iter = lms_max_iter
        self.lms_patience = lms_patience
        self.lms_tol = lms_tol
        self.lms_target_r2 = lms_target_r2

    # ------------------------------------------------------------------ params
    _PARAMS = (
        "nodes ridge ridge_affine standardize mode solver placement cv_blocks min_gain "
        "max_nodes max_rules const_tol lms_max_iter lms_patience lms_tol lms_target_r2"
    ).split()

    def get_params(self) -> dict[str, Any]:
        """Constructor parameters (scikit-learn style)."""
        return {name: getattr(self, name) for name in self._PARAMS}

    def _check_params(self) -> None:
        choices = {
            "mode": ("lstsq", "lms"),
            "solver": ("cholesky", "lsmr"),
            "placement": PLACEMENTS,
        }
        for key, allowed in choices.items():
            value = getattr(self, key)
            if value not in allowed:
                raise RollpipeError(
                    f"FuzzyModel.{key}: expected one of {allowed}, got {value!r}"
                    + did_you_mean(str(value), allowed)
                )
        if not self.ridge > 0:
            raise RollpipeError(f"FuzzyModel.ridge: expected a number > 0, got {self.ridge}")
        if not self.ridge_affine >= 0:
            raise RollpipeError(f"FuzzyModel.ridge_affine: expected >= 0, got {self.ridge_affine}")
        if self.max_nodes < 1 or self.max_rules < 1 or self.cv_blocks < 0:
            raise RollpipeError("FuzzyModel: max_nodes, max_rules >= 1 and cv_blocks >= 0")

    # --------------------------------------------------------------------- fit
    def fit(
        self,
        X: ArrayLike,
        y: ArrayLike,
        feature_names: Sequence[str] | None = None,
        blocks: ArrayLike | None = None,
        sample_weight: ArrayLike | None = None,
    ) -> FuzzyModel:
        """Fit the model (and choose its structure when ``nodes`` is None).

        Parameters
        ----------
        X : array_like or DataFrame, shape (n, d)
            Inputs, rows in time order [input units].
        y : array_like, shape (n,)
            Target [output units], e.g. ``cl_balance``.
        feature_names : sequence of str, optional
            Column names (default: DataFrame columns or ``x0, x1, ...``).
        blocks : array_like of int, shape (n,), optional
            Held-out block label per row (e.g. run id in a campaign fit); default
            ``cv_blocks`` contiguous blocks.
        sample_weight : array_like, shape (n,), optional
            Non-negative weight per row in the loss and in every score. Weight 0 keeps
            a row out of the fit (the filter stage's removed points) while it still
            gets a held-out prediction in ``cv_pred_``. Input scalings, node ranges
            and constant detection use all rows.

        Returns
        -------
        FuzzyModel
            ``self``.
        """
        self._check_params()
        X, names = as_2d(X, feature_names)
        y = np.asarray(y, dtype=float).ravel()
        n = X.shape[0]
        if y.size != n:
            raise ValueError(f"y has {y.size} values, X has {n} rows")
        check_finite(X, names, "X")
        if not np.all(np.isfinite(y)):
            raise ValueError("y contains non-finite values")
        sw = None
        if sample_weight is not None:
            sw = np.asarray(sample_weight, dtype=float).ravel()
            if sw.size != n or not np.all(np.isfinite(sw)) or np.any(sw < 0) or sw.sum() <= 0:
                raise ValueError(
                    f"sample_weight must be {n} finite values >= 0 with a positive sum"
                )
        self._set_scalings(names, scalings(X, y, sw, self.const_tol, self.standardize))
        xa, ys = X[:, self.active_], (y - self.y_mean_) / self.y_scale_
        labels = fold_labels(n, self.cv_blocks, blocks)
        has_cv = np.unique(labels).size >= 2

        penalty = (self.ridge, self.ridge_affine)

        def heldout_rms(node_list: list[NDArray[np.float64]]) -> float:
            basis = RuleBasis(node_list, self.x_mean_, self.x_scale_)
            return solve.fit_structure(basis, xa, ys, labels, *penalty, sw, full=False)["cv_rms"]

        self.search_log_: list[dict[str, Any]] = []
        if self.nodes is None:
            if not has_cv:
                raise RollpipeError("FuzzyModel: structure search needs cv_blocks >= 2 or blocks")
            node_list, self.search_log_ = greedy_search(
                xa,
                self.active_features_,
                heldout_rms,
                self.placement,
                self.min_gain,
                self.max_nodes,
                self.max_rules,
            )
        else:
            node_list = resolve_nodes(
                self.nodes, self.feature_names_, self.active_features_, xa, self.placement
            )
        self._set_structure(node_list)
        basis = self._basis
        self.n_iter_, self.lms_history_ = 0, []
        cv_pred = None
        self.condition_ = float("nan")
        if self.mode == "lms":
            stop = (self.lms_max_iter, self.lms_patience, self.lms_tol, self.lms_target_r2)
            self.coef_, self.lms_history_, self.n_iter_ = solve.lms_coefficients(
                basis, xa, ys, *stop, sw
            )
        else:
            result = solve.fit_structure(basis, xa, ys, labels, *penalty, sw, cv=has_cv)
            self.coef_, self.condition_ = result["coef"], result["cond"]
            cv_pred = result["cv_pred"]
            if self.solver == "lsmr":
                self.coef_ = solve.lsmr_coefficients(basis, xa, ys, *penalty, sw)
        fitted = self._predict_active(xa)
        self.rms_ = solve.rms(y - fitted, sw)
        self.r2_ = r2_score(y, fitted, sw)
        if cv_pred is None:
            self.cv_pred_ = None
            self.cv_r2_ = self.cv_rms_ = float("nan")
        else:
            self.cv_pred_ = self.y_mean_ + self.y_scale_ * cv_pred
            self.cv_rms_ = solve.rms(y - self.cv_pred_, sw)
            self.cv_r2_ = r2_score(y, self.cv_pred_, sw)
        return self

    def refit_iv(self, X: ArrayLike, y: ArrayLike, Z: ArrayLike) -> FuzzyModel:
        """Re-estimate the consequents by instrumental variables, structure kept.

        Equation error is biased where the noise in ``y`` also drove the inputs (on the
        rig: turbulence is in the balance moment *and* pushed the roll rate). With
        instruments ``Z`` (the inputs at an earlier time, beyond the noise's correlation
        time) the consequents solve ``(B^T A / n + diag(pen)) c = B^T y / n``, ``A`` and
        ``B`` the design matrices of ``X`` and ``Z`` (same rules, same penalty as
        :meth:`fit`). ``rms_``, ``r2_`` are recomputed on ``X``; the held-out scores of
        the least-squares fit (``cv_*``) no longer apply and become NaN.

        Parameters
        ----------
        X, Z : array_like, shape (n, n_features_in_)
            Inputs and their instruments, row by row.
        y : array_like, shape (n,)
            Target [output units].
        """
        xa = self._prepare(X, "refit_iv")[:, self.active_]
        za = self._prepare(Z, "refit_iv")[:, self.active_]
        y = np.asarray(y, dtype=float).ravel()
        if y.size != xa.shape[0] or za.shape[0] != xa.shape[0]:
            raise ValueError("refit_iv: X, Z and y must have the same number of rows")
        ys = (y - self.y_mean_) / self.y_scale_
        self.coef_ = solve.iv_coefficients(self._basis, xa, za, ys, self.ridge, self.ridge_affine)
        fitted = self._predict_active(xa)
        self.rms_ = solve.rms(y - fitted, None)
        self.r2_ = r2_score(y, fitted, None)
        self.cv_pred_ = None
        self.cv_r2_ = self.cv_rms_ = float("nan")
        self.estimator_ = "iv"
        return self

    def _set_scalings(self, names: list[str], sc: Scalings) -> None:
        """Install the feature names and the input and output scalings (fitted state)."""
        self.feature_names_ = names
        self.n_features_in_ = len(names)
        self.active_ = sc.active
        self.active_features_ = [names[j] for j in sc.active]
        self.dropped_features_ = [n for j, n in enumerate(names) if j not in set(sc.active)]
        self.x_mean_, self.x_scale_ = sc.x_mean, sc.x_scale
        self.x_min_, self.x_max_ = sc.x_min, sc.x_max
        self.y_mean_, self.y_scale_ = sc.y_mean, sc.y_scale

    def _set_structure(self, node_list: list[NDArray[np.float64]]) -> None:
        """Install the rule basis of ``node_list`` and its structure attributes."""
        self._basis = basis = RuleBasis(node_list, self.x_mean_, self.x_scale_)
        names = self.feature_names_
        self.nodes_ = {names[j]: t for j, t in zip(self.active_, basis.nodes, strict=True)}
        self.structure_ = {name: len(self.nodes_.get(name, ())) for name in names}
        self.premise_features_ = [self.active_features_[a] for a in basis.premise]
        self.n_rules_, self.n_coef_ = basis.n_rules, basis.n_coef

    # ----------------------------------------------------------------- predict
    def _predict_active(self, xa: NDArray[np.float64]) -> NDArray[np.float64]:
        zt, rules, weights = self._basis.regressors(xa)
        return self.y_mean_ + self.y_scale_ * evaluate(self.coef_, zt, rules, weights)

    def _check_fitted(self, what: str) -> None:
        if not hasattr(self, "coef_"):
            raise NotFittedError(
                f"This FuzzyModel is not fitted yet; call fit(X, y) before {what}()"
            )

    def _prepare(self, X: ArrayLike, what: str) -> NDArray[np.float64]:
        self._check_fitted(what)
        return fitted_columns(X, self.feature_names_, what)

    def predict(self, X: ArrayLike) -> NDArray[np.float64]:
        """Model output at each row of ``X`` (shape (n, n_features_in_)) [output units]."""
        arr = self._prepare(X, "predict")
        return self._predict_active(arr[:, self.active_])

    def gradient(
        self, X: ArrayLike, method: str = "analytic", rel_step: float = 0.05
    ) -> NDArray[np.float64]:
        """Partial derivatives ``dy/dx_j`` of the fitted model at each row.

        Parameters
        ----------
        X : array_like, shape (n, n_features_in_)
        method : {"analytic", "central"}
            ``"analytic"``: exact derivative of the piecewise-polynomial model
            (right-hand derivative on an interior node, zero membership slope outside
            the node range). ``"central"``: ``(y(x+h e_j) - y(x-h e_j)) / 2h`` with
            ``h = rel_step`` times the width of the cell holding ``x_j`` (times the
            input's range for a linear-only input), the paper's scheme; within ``h``
            of an end node the stencil stops at the node (one-sided difference).
        rel_step : float
            Step as a fraction of the local cell width (``"central"`` only).

        Returns
        -------
        ndarray, shape (n, n_features_in_)
            ``dy/dx_j`` [output units / input units]; zero for dropped (constant)
            inputs, whose derivative the data do not determine (``dropped_features_``).
        """
        arr = self._prepare(X, "gradient")
        xa = arr[:, self.active_]
        out = np.zeros(arr.shape)
        if method == "analytic":
            grad = gradient_analytic(self._basis, self.coef_, self.y_scale_, xa)
        elif method == "central":
            if not rel_step > 0:
                raise ValueError(f"rel_step must be > 0, got {rel_step}")
            widths = self._basis.widths(xa, self.x_max_ - self.x_min_)
            grad = gradient_central(self._predict_active, self._basis, widths, xa, rel_step)
        else:
            raise ValueError(f"method must be 'analytic' or 'central', got {method!r}")
        out[:, self.active_] = grad
        return out

    def local_cell_widths(self, X: ArrayLike) -> NDArray[np.float64]:
        """Width of the cell holding each row, per input [input units].

        The scale for derivative steps (``gradient(method="central")`` uses
        ``rel_step`` times this). A linear-only input gets its fit-data range; a
        dropped (constant) input gets NaN.
        """
        arr = self._prepare(X, "local_cell_widths")
        out = np.full(arr.shape, np.nan)
        out[:, self.active_] = self._basis.widths(arr[:, self.active_], self.x_max_ - self.x_min_)
        return out

    def summary(self) -> dict[str, Any]:
        """Scalars for a stage result: fit quality, structure, size, conditioning."""
        self._check_fitted("summary")
        return {
            "r2": self.r2_,
            "r2_heldout": self.cv_r2_,
            "rms": self.rms_,
            "rms_heldout": self.cv_rms_,
            "structure": dict(self.structure_),
            "n_rules": self.n_rules_,
            "n_coef": self.n_coef_,
            "condition": self.condition_,
            "dropped_features": list(self.dropped_features_),
            "mode": self.mode,
            "n_iter": self.n_iter_,
        }

    # ----------------------------------------------------------- persistence
    def save(self, path: str | os.PathLike) -> None:
        """Write the fitted model to an ``.npz`` file atomically (temp file + rename).

        No pickles: arrays plus the constructor parameters and fit report as JSON.
        """
        self._check_fitted("save")
        save_model(self, path)

    @classmethod
    def load(cls, path: str | os.PathLike) -> FuzzyModel:
        """Read a model written by :meth:`save`."""
        params, state = read_model(path)
        model = cls(**params)
        model._set_scalings(state["feature_names"], state["scalings"])
        model._set_structure(state["nodes"])
        model.coef_ = state["coef"]
        report = state["report"]
        for key in REPORT:
            setattr(model, key, report[key])
        model.search_log_ = report["search_log_"]
        model.lms_history_ = [tuple(h) for h in report["lms_history_"]]
        return model
