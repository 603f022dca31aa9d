"""Stage ``derivatives``: roll derivatives of the fitted fuzzy model at every kept point.

DOMAIN.md stage 5; formulas, units and signs in :mod:`rollpipe.physics.derivatives`,
the model evaluation in :mod:`rollpipe.models.model_derivatives`.
Central differences of the fuzzy_fit model, steps ``rel_step`` times the local cell
width of each input. Columns (NaN on points the model was not fitted on):

- the paper's partials ``clp``, ``clbeta``, ``clbetadot``, ``clphi``, ``cl_alpha_phi``
  (and ``clalpha``, ``clalphadot``), its combinations ``clp_osc``, ``c_phi``,
  ``c_phidot`` and contributions ``dcl_phi``, ``dcl_alphaphi``, ``dcl_osc``;
- the totals along the rig's path, which the data determine: ``dcl_dphi_total``
  (``= -K``; ``stiffness_k = -dcl_dphi_total`` too, positive when restoring) and
  ``damping_total`` (negative = damped);
- ``dcl_dphi_total_se``, ``damping_total_se``: moving-block bootstrap standard errors
  (:func:`bootstrap_totals`; residuals are strongly coloured, so plain least-squares
  errors would be several times too small), and the SEs of the run medians. They are
  *sampling* errors at the fitted structure: on a low-noise simulated wing rock the
  median stiffness SE was below 1 % while the estimate sat 9 % from the truth, i.e. the
  structure's bias dominates and is not in these numbers;
- ``dcl_dphi_total_structure_sd``, ``damping_total_structure_sd``: the spread of the
  totals across the search's equally good structures (:func:`structure_spread`), and the
  range of the run medians over them;
- ``<name>_ident`` in [0, 1] for each partial, combination and total: the
  identifiability of :mod:`rollpipe.physics.identifiability` (1 = the data move along
  that direction independently of its kinematic twins; 0 = the value comes from the
  model's structure, not from the data). For the mixed ``cl_alpha_phi`` it is the
  smaller of the alpha and phi values, for ``c_phi`` the smaller of ``clphi`` and
  ``cl_alpha_phi``; ``c_phidot`` shares the direction of ``clp_osc``. A partial in an
  input the model does not have (dropped as constant, or not configured) is 0 with
  identifiability 0. ``dcl_dphi_total`` is taken at fixed rates (the simulator's
  truth definition), a direction that leaves the data (``alphadot_hat`` follows
  phi at fixed ``p_hat``); its ``_ident`` is that of the fixed-``p_hat`` direction,
  which differs from it by the small ``Clbetadot``/``Clalphadot`` rate-twin terms.

The model comes from the fuzzy_fit stage's private ``_model`` scalar; when it is not
there (an up-to-date fuzzy_fit artifact whose model was not reloaded) it is refitted
deterministically from the frame and fuzzy_fit's ``fuzzy_nodes``, with a warning.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from rollpipe.errors import RunDataError
from rollpipe.models import model_derivatives as md
from rollpipe.models.fuzzy import FuzzyModel
from rollpipe.models.fuzzy_fitting import (
    fit_fixed,
    fixed_structure,
)
from rollpipe.options import option
from rollpipe.physics import derivatives as pd_
from rollpipe.physics.kinematics import ftr_alpha_beta, ftr_path_slopes
from rollpipe.stages.base import Contract, StageResult, StageSpec
from rollpipe.stages.handoffs import FittedFuzzy, Upstream

PARTIALS = ("clp", "clbeta", "clbetadot", "clphi", "cl_alpha_phi")
EXTRA_PARTIALS = ("clalpha", "clalphadot")
COMBINATIONS = ("clp_osc", "c_phi", "c_phidot", "dcl_phi", "dcl_alphaphi", "dcl_osc")
TOTALS = ("dcl_dphi_total", "damping_total")
IDENT = PARTIALS + ("clp_osc", "c_phi", "c_phidot") + TOTALS
COLUMNS = PARTIALS + COMBINATIONS + TOTALS + tuple(f"{n}_ident" for n in IDENT)
#: partial column -> model input
INPUT_OF = {
    "clp": pd_.P_HAT,
    "clbeta": pd_.BETA,
    "clbetadot": pd_.BETADOT,
    "clphi": pd_.PHI,
    "clalpha": pd_.ALPHA,
    "clalphadot": pd_.ALPHADOT,
}


@dataclass(frozen=True)
class DerivativesConfig:
    """Settings of the derivatives stage."""

    rel_step: float = option(
        0.05, lo=1e-4, hi=0.5, doc="central-difference step as a fraction of the cell width"
    )
    ident_queries: int = option(
        100, lo=10, hi=5000, doc="points at which the identifiability is computed"
    )
    ident_bandwidth: float = option(
        0.5, lo=0.05, hi=5.0, doc="identifiability neighbourhood width in cell widths"
    )
    ident_max_width: float = option(
        0.3, lo=0.01, hi=10.0, doc="cap on the neighbourhood width [input standard deviations]"
    )
    ident_max_data: int = option(
        3000, lo=100, hi=100_000, doc="data points (evenly subsampled) for the neighbourhoods"
    )
    structure_tolerance: float = option(
        0.01,
        lo=0.0,
        hi=0.5,
        doc="structures within this relative held-out RMS of the best count as equally good",
    )
    max_structures: int = option(
        8, lo=0, hi=64, doc="most equally good structures refitted (0: off)"
    )
    bootstrap: int = option(
        40, lo=0, hi=2000, doc="moving-block bootstrap replicates for the totals' SEs (0: off)"
    )
    seed: int = option(0, lo=0, doc="seed of the bootstrap")


def _model_for(frame: pd.DataFrame, upstream: Upstream) -> tuple[FuzzyModel, FittedFuzzy]:
    fz = upstream.require(FittedFuzzy, "derivatives", "fuzzy_fit")
    if fz.model is None:
        warnings.warn(
            "derivatives: fuzzy_fit's in-memory model is not available; refitting it from "
            "the frame with the recorded nodes",
            RuntimeWarning,
            stacklevel=3,
        )
    return fz.model_for(frame), fz


def compute(
    model: FuzzyModel,
    X: np.ndarray,
    names: list[str],
    theta_rad: np.ndarray,
    b_over_2v_s: float,
    X_fit: np.ndarray | None = None,
    cfg: DerivativesConfig | None = None,
) -> dict[str, np.ndarray]:
    """Every derivative column (and identifiability) of ``model`` at the rows of ``X``.

    Parameters
    ----------
    model : FuzzyModel
        Fitted on inputs ``names``.
    X : ndarray, shape (n, len(names))
        Evaluation points [input units].
    names : list of str
        The model's inputs (canonical column names).
    theta_rad : ndarray, shape (n,)
        Sting pitch at each row [rad] (for the path directions).
    b_over_2v_s : float
        ``b / 2V`` [s] (for ``c_phidot``).
    X_fit : ndarray, optional
        The data the model was fitted on (default ``X``), for the identifiability.
    cfg : DerivativesConfig, optional

    Returns
    -------
    dict of str -> ndarray, shape (n,)
    """
    cfg = cfg or DerivativesConfig()
    X_fit = X if X_fit is None else X_fit
    n = X.shape[0]

    def col(name: str) -> np.ndarray:
        return X[:, names.index(name)] if name in names else np.zeros(n)

    widths = model.local_cell_widths(X)
    grad = model.gradient(X, method="central", rel_step=cfg.rel_step)
    out: dict[str, np.ndarray] = {}
    for key, inp in INPUT_OF.items():
        out[key] = grad[:, names.index(inp)] if inp in names else np.zeros(n)
    out["cl_alpha_phi"] = md.cross_partial(
        model, X, names, pd_.ALPHA, pd_.PHI, widths, cfg.rel_step
    )
    phi = pd_.roll_angle(X, names, theta_rad)
    alpha = col(pd_.ALPHA) if pd_.ALPHA in names else ftr_alpha_beta(phi, theta_rad)[0]
    stiff_dir, damp_dir = pd_.path_directions(names, phi, theta_rad)
    _, dbdphi = ftr_path_slopes(phi, theta_rad)
    out.update(
        pd_.paper_combinations(
            out, alpha, phi, col(pd_.P_HAT), col(pd_.BETADOT), dbdphi, b_over_2v_s
        )
    )
    out["dcl_dphi_total"] = md.directional_derivative(model, X, stiff_dir, widths, cfg.rel_step)
    out["damping_total"] = md.directional_derivative(model, X, damp_dir, widths, cfg.rel_step)
    out["stiffness_k"] = -out["dcl_dphi_total"]
    directions = {key: pd_.axis(names, inp, n) for key, inp in INPUT_OF.items()}
    directions["clp_osc"] = (
        pd_.axis(names, pd_.P_HAT, n) + pd_.axis(names, pd_.BETADOT, n) * np.sin(alpha)[:, None]
    )
    # the fixed-rates direction leaves the data (alphadot_hat = dalpha/dphi p_hat):
    # its identifiability is that of the fixed-p_hat direction along the data
    directions["dcl_dphi_total"] = pd_.data_stiffness_direction(
        names, phi, theta_rad, col(pd_.P_HAT)
    )
    directions["damping_total"] = damp_dir
    ident = md.identifiability_columns(
        model,
        X,
        X_fit,
        directions,
        queries=cfg.ident_queries,
        bandwidth=cfg.ident_bandwidth,
        max_width=cfg.ident_max_width,
        max_data=cfg.ident_max_data,
    )
    for key in INPUT_OF:
        out[f"{key}_ident"] = ident[key]
    out["cl_alpha_phi_ident"] = np.minimum(ident["clalpha"], ident["clphi"])
    out["clp_osc_ident"] = ident["clp_osc"]
    out["c_phi_ident"] = np.minimum(ident["clphi"], out["cl_alpha_phi_ident"])
    out["c_phidot_ident"] = ident["clp_osc"]
    out["dcl_dphi_total_ident"] = ident["dcl_dphi_total"]
    out["damping_total_ident"] = ident["damping_total"]
    return out


def bootstrap_totals(
    model: FuzzyModel,
    X: np.ndarray,
    y: np.ndarray,
    names: list[str],
    theta_rad: np.ndarray,
    cfg: DerivativesConfig,
) -> dict[str, Any]:
    """Moving-block bootstrap standard errors of the two path totals.

    The residuals of a tunnel run are strongly coloured, so rows are resampled in
    blocks several correlation times long (twice the lag where the residual
    autocorrelation falls below 0.05, at least 20 rows); each replicate refits the
    model with the same node positions and re-evaluates ``dcl_dphi_total`` and
    ``damping_total`` at every point. Returns per-point standard errors and the
    standard errors of the run medians.
    """
    from rollpipe.models.blocks import moving_block_bootstrap
    from rollpipe.physics.stats import acf_bandwidth

    nodes = fixed_structure(model)
    resid = y - model.predict(X)
    block = int(min(max(2 * acf_bandwidth(resid), 20), max(X.shape[0] // 4, 1)))
    rng = np.random.default_rng(cfg.seed)
    phi = pd_.roll_angle(X, names, theta_rad)
    reps: dict[str, list[np.ndarray]] = {"dcl_dphi_total": [], "damping_total": []}
    for _ in range(cfg.bootstrap):
        idx = moving_block_bootstrap(X.shape[0], block, rng)
        m = fit_fixed(X[idx], y[idx], names, nodes)
        for key, v in md.totals_along_path(m, X, names, phi, theta_rad, cfg.rel_step).items():
            reps[key].append(v)
    out: dict[str, Any] = {"bootstrap_block_rows": block, "bootstrap_replicates": cfg.bootstrap}
    for key, values in reps.items():
        arr = np.asarray(values)
        out[f"{key}_se"] = arr.std(axis=0, ddof=1)
        out[f"{key}_median_se"] = float(np.std(np.median(arr, axis=1), ddof=1))
    return out


def equally_good_structures(model: FuzzyModel, tolerance: float, limit: int) -> list[dict]:
    """Structures of the model's search whose held-out RMS is within ``tolerance`` of the best.

    Rebuilt from ``search_log_``: each step's candidates are the structure then current
    with nodes added to one input. The fitted structure comes first.
    """
    log = getattr(model, "search_log_", None) or []
    chosen = {k: int(v) for k, v in model.structure_.items() if int(v) >= 1}
    scored: list[tuple[float, dict]] = []
    current: dict | None = None
    for row in log:
        # a step's candidates add nodes to the structure current before that step
        for cand, rms in (row.get("candidates") or {}).items():
            if current is None:
                continue
            name, _, add = cand.rpartition("+")
            struct = dict(current)
            struct[name] = struct.get(name, 1) + int(add)
            scored.append((float(rms), struct))
        if "structure" in row:  # the starting or the newly accepted structure
            current = {k: int(v) for k, v in row["structure"].items()}
            if row.get("cv_rms") is not None:
                scored.append((float(row["cv_rms"]), dict(current)))
    if not scored:
        return [chosen]
    best = min(r for r, _ in scored)
    good = [chosen]
    for rms, struct in sorted(scored, key=lambda item: item[0]):
        struct = {k: v for k, v in struct.items() if v >= 1}
        if rms <= best * (1.0 + tolerance) and struct not in good:
            good.append(struct)
    return good[: max(limit, 1)]


def structure_spread(
    model: FuzzyModel,
    X: np.ndarray,
    y: np.ndarray,
    names: list[str],
    theta_rad: np.ndarray,
    cfg: DerivativesConfig,
) -> dict[str, Any]:
    """Spread of the path totals across equally good structures (DOMAIN.md).

    Each structure of :func:`equally_good_structures` is refitted and the totals
    re-evaluated; the per-point standard deviation across them and the range of the
    run medians say how much of a total comes from the choice of structure rather
    than from the data.
    """
    structures = equally_good_structures(model, cfg.structure_tolerance, cfg.max_structures)
    phi = pd_.roll_angle(X, names, theta_rad)
    values: dict[str, list[np.ndarray]] = {"dcl_dphi_total": [], "damping_total": []}
    for struct in structures:
        m = FuzzyModel(nodes={k: v for k, v in struct.items() if k in names}, cv_blocks=0)
        m.fit(X, y, names)
        for key, v in md.totals_along_path(m, X, names, phi, theta_rad, cfg.rel_step).items():
            values[key].append(v)
    out: dict[str, Any] = {"structures_compared": structures}
    for key, vals in values.items():
        arr = np.asarray(vals)
        out[f"{key}_structure_sd"] = arr.std(axis=0) if len(vals) > 1 else np.zeros(X.shape[0])
        med = np.median(arr, axis=1)
        out[f"{key}_median_structure_range"] = [float(med.min()), float(med.max())]
    return out


def run(
    frame: pd.DataFrame,
    meta: dict[str, Any],
    cfg: DerivativesConfig,
    upstream: Upstream | None = None,
) -> StageResult:
    """Derivative columns at the kept points (NaN elsewhere) and their summaries."""
    model, fz = _model_for(frame, upstream or Upstream())
    names = list(model.feature_names_)
    kept = fz.kept(frame)
    X_all = frame[names].to_numpy(dtype=float)
    X = X_all[kept]
    if "theta_rad" not in frame.columns:
        raise RunDataError(
            "stages.derivatives: expected column 'theta_rad' (the sting pitch, written by "
            "ingest), found none"
        )
    theta = frame["theta_rad"].to_numpy(dtype=float)[kept]
    b2v = float(meta["span_m"]) / (2.0 * float(meta["velocity_mps"]))
    cols = compute(model, X, names, theta, b2v, X, cfg)
    out = frame.copy()
    for key, values in cols.items():
        full = np.full(len(frame), np.nan)
        full[kept] = values
        out[key] = full
    med = {k: float(np.median(v)) for k, v in cols.items()}
    scalars: dict[str, Any] = {
        "dcl_dphi_total_median": med["dcl_dphi_total"],
        "stiffness_k_median": med["stiffness_k"],
        "damping_total_median": med["damping_total"],
        "derivatives_n_points": int(kept.sum()),
        "derivatives_rel_step": cfg.rel_step,
        "ident_median": {k: med[f"{k}_ident"] for k in IDENT},
        "stiffness_k_fraction_negative": float(np.mean(cols["stiffness_k"] < 0)),
    }
    y = frame[fz.target].to_numpy(dtype=float)[kept]
    if cfg.max_structures > 0:
        spread = structure_spread(model, X, y, names, theta, cfg)
        for key in ("dcl_dphi_total", "damping_total"):
            full = np.full(len(frame), np.nan)
            full[kept] = spread.pop(f"{key}_structure_sd")
            out[f"{key}_structure_sd"] = full
        scalars.update(spread)
    if cfg.bootstrap >= 2:
        boot = bootstrap_totals(model, X, y, names, theta, cfg)
        for key in ("dcl_dphi_total", "damping_total"):
            full = np.full(len(frame), np.nan)
            full[kept] = boot.pop(f"{key}_se")
            out[f"{key}_se"] = full
        scalars.update(boot)
    notes = [
        "derivatives: only the totals along the path are fixed by one run's data; median "
        "identifiability "
        + ", ".join(f"{k} {med[f'{k}_ident']:.2f}" for k in ("clbeta", "clp", "dcl_dphi_total"))
    ]
    return StageResult(out, scalars, notes)


SPEC = StageSpec(
    name="derivatives",
    run=run,
    config_cls=DerivativesConfig,
    test_types=("free_to_roll",),
    columns={"free_to_roll": COLUMNS},
    doc="roll derivatives of the fuzzy model, the path totals and their identifiability",
    requires=Contract(columns=("theta_rad",), models=("fuzzy_model",)),
)
