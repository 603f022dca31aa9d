"""Campaign-level fit: one fuzzy model over several free-to-roll runs of one configuration.

Within one run alpha, beta and phi lie on a curve, so only the totals along the
motion are fixed by the data. Runs of one configuration at different sting pitch
``theta`` put the data on a surface, and alpha and beta separate (DOMAIN.md, "What
the data can and cannot tell"). Inputs default to ``(alpha, beta, p_hat)``:

- phi never separates: at fixed alpha and beta the flow does not know the bank angle
  (``phi`` is a function of ``(alpha, beta)`` on the rig), so a phi term is an artifact;
- likewise ``betadot_hat = sin(alpha) p_hat`` and
  ``alphadot_hat = -sin(beta) cos^2(alpha)/cos(theta) p_hat`` are functions of
  ``(alpha, beta, p_hat)`` on the rig, in every run: ``Clbetadot`` and ``Clalphadot``
  never separate from the alpha and beta dependence of ``Clp``. The model's
  ``dCl/dp_hat`` at fixed (alpha, beta) *is* the total damping
  ``Clp + Clbetadot dbeta/dphi + Clalphadot dalpha/dphi``. Add the rates to
  ``inputs`` to see their (low) identifiability.

:func:`fit_campaign` returns a :class:`CampaignFit`: the model, per-run derivative
frames (``clbeta``, ``clalpha``, ``clp``, ``clbeta_alpha = d2Cl/dbeta dalpha``,
``dcl_dphi_total``, ``damping_total``, each with ``_ident``) and scalars. Held-out
scores leave one run out at a time (contiguous time blocks for a single run).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from rollpipe.errors import RunDataError
from rollpipe.models import model_derivatives as md
from rollpipe.models.fuzzy import FuzzyModel
from rollpipe.models.fuzzy_fitting import kept_mask
from rollpipe.physics import derivatives as pd_

DEFAULT_INPUTS = ("alpha_rad", "beta_rad", "p_hat")
CAMPAIGN_COLUMNS = ("clbeta", "clalpha", "clp", "clbeta_alpha", "dcl_dphi_total", "damping_total")


@dataclass
class CampaignFit:
    """Result of :func:`fit_campaign`."""

    #: the fitted model (inputs ``inputs``)
    model: FuzzyModel
    inputs: list[str]
    #: one frame per run (rows = the run's fitted points): time_s, theta_rad, the
    #: derivative columns and their ``_ident``
    derivatives: list[pd.DataFrame]
    #: fit quality, structure, median derivatives and identifiability
    scalars: dict[str, Any] = field(default_factory=dict)


def fit_campaign(
    frames: Sequence[pd.DataFrame],
    metas: Sequence[dict[str, Any]],
    inputs: Sequence[str] = DEFAULT_INPUTS,
    target: str = "cl_balance",
    nodes: dict | int | None = None,
    use_filter: bool = True,
    max_rules: int = 64,
    *,
    rel_step: float = 0.05,
    ident_queries: int = 100,
    ident_bandwidth: float = 0.5,
    ident_max_width: float = 1.0,
    ident_max_data: int = 3000,
) -> CampaignFit:
    """Fit one fuzzy model over several runs and evaluate its derivatives per run.

    Parameters
    ----------
    frames : sequence of DataFrame
        Run frames after ingest (and friction / filter: the ``kept`` column is used
        when present and ``use_filter``).
    metas : sequence of dict
        Their metadata (``span_m``, ``velocity_mps``, ``theta_deg``).
    inputs : sequence of str
        Model inputs (module doc for why the default is ``(alpha, beta, p_hat)``).
    target : str
        ``cl_balance`` (default) or ``cl_corr``.
    nodes : None, int or dict
        Fixed structure; default: searched, scored by leaving one run out.
    use_filter : bool
        Fit on the filter's kept points.
    max_rules : int
        Rule budget of the search.
    rel_step : float
        Central-difference step as a fraction of the local cell width.
    ident_queries, ident_bandwidth, ident_max_width, ident_max_data
        Identifiability settings
        (:func:`~rollpipe.models.model_derivatives.identifiability_columns`: query
        points, neighbourhood width in cell widths, its cap in input standard
        deviations, data points). The cap defaults to one standard deviation (the
        derivatives stage's is 0.3), so that the neighbourhoods reach across the
        runs' theta.

    Returns
    -------
    CampaignFit
    """
    if len(frames) != len(metas) or not frames:
        raise RunDataError("fit_campaign: expected as many metadata dicts as frames, at least one")
    names = list(inputs)
    xs, ys, labels, masks, thetas = [], [], [], [], []
    for i, (f, meta) in enumerate(zip(frames, metas, strict=True)):
        missing = [c for c in [*names, target, "theta_rad"] if c not in f.columns]
        if missing:
            raise RunDataError(
                f"fit_campaign: run {meta.get('run_id', i)}: missing columns {missing}"
            )
        keep = kept_mask(f, use_filter)
        masks.append(keep)
        xs.append(f[names].to_numpy(dtype=float)[keep])
        ys.append(f[target].to_numpy(dtype=float)[keep])
        labels.append(np.full(int(keep.sum()), i))
        thetas.append(f["theta_rad"].to_numpy(dtype=float)[keep])
    X, y = np.vstack(xs), np.concatenate(ys)
    blocks = np.concatenate(labels) if len(frames) >= 2 else None
    model = FuzzyModel(nodes=nodes, max_rules=max_rules).fit(X, y, names, blocks=blocks)
    b2v = [float(m["span_m"]) / (2.0 * float(m["velocity_mps"])) for m in metas]
    widths = model.local_cell_widths(X)
    theta = np.concatenate(thetas)
    n = X.shape[0]
    grad = model.gradient(X, method="central", rel_step=rel_step)

    def partial(name: str) -> np.ndarray:
        return grad[:, names.index(name)] if name in names else np.zeros(n)

    phi = pd_.roll_angle(X, names, theta)
    stiff_dir, damp_dir = pd_.path_directions(names, phi, theta)
    cols = {
        "clbeta": partial(pd_.BETA),
        "clalpha": partial(pd_.ALPHA),
        "clp": partial(pd_.P_HAT),
        "clbeta_alpha": md.cross_partial(model, X, names, pd_.BETA, pd_.ALPHA, widths, rel_step),
        "dcl_dphi_total": md.directional_derivative(model, X, stiff_dir, widths, rel_step),
        "damping_total": md.directional_derivative(model, X, damp_dir, widths, rel_step),
    }
    directions = {
        "clbeta": pd_.axis(names, pd_.BETA, n),
        "clalpha": pd_.axis(names, pd_.ALPHA, n),
        "clp": pd_.axis(names, pd_.P_HAT, n),
        "dcl_dphi_total": pd_.data_stiffness_direction(
            names, phi, theta, X[:, names.index(pd_.P_HAT)] if pd_.P_HAT in names else 0 * phi
        ),
        "damping_total": damp_dir,
    }
    for extra in (pd_.BETADOT, pd_.ALPHADOT):
        if extra in names:
            key = "clbetadot" if extra == pd_.BETADOT else "clalphadot"
            cols[key] = partial(extra)
            directions[key] = pd_.axis(names, extra, n)
    # runs sit apart in alpha: the neighbourhood must reach the next run's theta
    ident = md.identifiability_columns(
        model,
        X,
        X,
        directions,
        queries=ident_queries,
        bandwidth=ident_bandwidth,
        max_width=ident_max_width,
        max_data=ident_max_data,
    )
    for key, values in ident.items():
        cols[f"{key}_ident"] = values
    cols["clbeta_alpha_ident"] = np.minimum(ident["clbeta"], ident["clalpha"])
    out_frames = []
    start = 0
    for i, f in enumerate(frames):
        m = int(masks[i].sum())
        rows = slice(start, start + m)
        start += m
        d = {"time_s": f["time_s"].to_numpy()[masks[i]], "theta_rad": theta[rows]}
        d.update({k: v[rows] for k, v in cols.items()})
        d["b_over_2v_s"] = np.full(m, b2v[i])
        out_frames.append(pd.DataFrame(d))
    scalars: dict[str, Any] = {
        "campaign_n_runs": len(frames),
        "campaign_n_points": int(n),
        "campaign_inputs": names,
        "campaign_structure": dict(model.structure_),
        "campaign_r2": float(model.r2_),
        "campaign_r2_heldout": float(model.cv_r2_),
        "campaign_heldout": "leave one run out" if blocks is not None else "time blocks",
        "campaign_rms": float(model.rms_),
        "campaign_median": {k: float(np.median(v)) for k, v in cols.items()},
        # identifiability on the excursions (|beta| above half its largest value): a run
        # that decays spends most points near wings level, where clbeta alone is
        # determined, so the median over points hides how the excursions fare
        "campaign_ident_excursion": _excursion_ident(X, names, cols),
    }
    return CampaignFit(model, names, out_frames, scalars)


def _excursion_ident(X: np.ndarray, names: list[str], cols: dict) -> dict[str, float]:
    """Median identifiability where ``|beta|`` exceeds half its largest value."""
    if pd_.BETA not in names:
        return {}
    b = np.abs(X[:, names.index(pd_.BETA)])
    far = b > 0.5 * b.max()
    if far.sum() < 10:
        return {}
    return {
        k: float(np.median(cols[f"{k}_ident"][far]))
        for k in ("clbeta", "clalpha", "clbeta_alpha")
        if f"{k}_ident" in cols
    }
