"""Stage ``filter``: the paper's model-based filter, with a robust residual scale.

DOMAIN.md stage 3. The fuzzy model's structure (nodes per input) is chosen once, on
all points; then, pass by pass with a falling threshold, points far from the model's
prediction are dropped and the model is refitted on the kept points with that fixed
structure. Nothing is dropped silently: ``removed_in_pass`` says in which pass each
point went (0 = kept).

Residual rules (``mode``):

- ``mad`` (default): ``|y - yhat| / s`` with ``s = 1.4826 MAD(y - yhat)`` over *all*
  points under the current model (robust to the outliers themselves, and stable
  from pass to pass: the kept points' spread would shrink as the tails go and erode
  the distribution). Thresholds are in robust standard deviations.
- ``percent``: the paper's ``100 |y - yhat| / |yhat|`` [%], thresholds in percent
  (the paper went from 1000 % down to 50 %). It removes the points where the
  prediction crosses zero, which classification needs; kept for reproducing the paper.

Stopping: after each pass, stop when the kept points' R^2 reaches ``r2_target`` or
when the removed fraction reaches ``max_removed_fraction`` (a pass that would exceed
the cap removes only its worst points up to the cap), whichever comes first, else at
the end of the threshold schedule. ``r2_target`` defaults to none in ``mad`` mode (the
schedule ends at a statistical floor, 2.5 robust SD: about 1.2 % of Gaussian noise)
and to the paper's 0.8 in ``percent`` mode.

Scalars: the pass log (threshold, scale, points removed and kept, R^2 on kept points),
``n_samples``, ``n_kept``, ``filter_r2_all`` (R^2 of the final model over all points),
``filter_r2_kept`` and ``filter_r2_heldout``: held-out R^2 on *all* points of each
contiguous time block, the model fitted on the kept points of the other blocks.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from rollpipe.columns import STATE_INPUTS
from rollpipe.errors import ConfigError
from rollpipe.models.fuzzy import FuzzyModel
from rollpipe.models.fuzzy_fitting import (
    check_nodes,
    fit_fixed,
    fixed_structure,
    heldout_r2_all,
    model_inputs,
    target_values,
)
from rollpipe.options import option
from rollpipe.physics.stats import mad_scale, r2_score
from rollpipe.stages.base import Contract, StageResult, StageSpec

COLUMNS = ("kept", "removed_in_pass")


@dataclass(frozen=True)
class FilterConfig:
    """Settings of the filter stage."""

    mode: str = option("mad", choices=("mad", "percent"), doc="residual rule (module doc)")
    thresholds: tuple[float, ...] = option(
        (),
        doc="falling thresholds; default (6, 4, 3, 2.5) robust SD, or (1000, 500, 200, 100, 50) %",
    )
    r2_target: float | None = option(
        None, lo=0.0, hi=1.0, lo_open=True, hi_open=True, doc="stop once R^2 on kept points >= this"
    )
    max_removed_fraction: float = option(
        0.2, lo=0.0, hi=0.9, lo_open=True, doc="cap on the fraction of points removed"
    )
    target: str = option("cl_balance", choices=("cl_balance", "cl_corr"), doc="filtered signal")
    inputs: tuple[str, ...] = option(
        STATE_INPUTS,
        doc="model inputs (constant ones drop out); the paper's eight add k_local, mach",
    )
    nodes: dict | None = option(None, doc="fixed structure {input: nodes}; default: searched")
    cv_blocks: int = option(
        5, lo=2, hi=50, doc="time blocks for the structure search and held-out R^2"
    )
    max_rules: int = option(64, lo=1, hi=4096, doc="rule budget of the structure search")


def resolved_thresholds(cfg: FilterConfig) -> tuple[float, ...]:
    """The threshold schedule of ``cfg`` (its mode's default when not given), falling."""
    if cfg.thresholds:
        th = tuple(float(v) for v in cfg.thresholds)
        if any(v <= 0 for v in th) or any(b >= a for a, b in zip(th, th[1:], strict=False)):
            raise ConfigError(
                f"stages.filter.thresholds: expected strictly falling positive numbers, got {list(th)}"
            )
        return th
    return (6.0, 4.0, 3.0, 2.5) if cfg.mode == "mad" else (1000.0, 500.0, 200.0, 100.0, 50.0)


def run(
    frame: pd.DataFrame,
    meta: dict[str, Any],
    cfg: FilterConfig,
    upstream: Mapping[str, dict] | None = None,
) -> StageResult:
    """Model-based filter: ``kept`` / ``removed_in_pass`` columns and the pass log."""
    where = "stages.filter"
    names = model_inputs(frame, cfg.inputs, f"{where}.inputs")
    y = target_values(frame, cfg.target, f"{where}.target")
    x = frame[names].to_numpy(dtype=float)
    n = y.size
    thresholds = resolved_thresholds(cfg)
    r2_target = cfg.r2_target
    if r2_target is None and cfg.mode == "percent":
        r2_target = 0.8  # the paper's stop
    nodes_cfg = check_nodes(cfg.nodes, names, f"{where}.nodes")
    # structure on all points (the paper's order), then fixed
    first = FuzzyModel(nodes=nodes_cfg, cv_blocks=cfg.cv_blocks, max_rules=cfg.max_rules)
    first.fit(x, y, names)
    nodes = fixed_structure(first)
    model = first
    removed = np.zeros(n, dtype=np.int64)
    cap = int(np.floor(cfg.max_removed_fraction * n))
    log: list[dict[str, Any]] = []
    pred = model.predict(x)
    r2_kept = r2_score(y, pred)
    stop = "schedule done"
    if r2_target is not None and r2_kept >= r2_target:
        stop = "r2 target reached before any pass"
        thresholds = ()
    for k, thr in enumerate(thresholds, start=1):
        resid = y - pred
        if cfg.mode == "mad":
            scale = mad_scale(resid)
            score = np.abs(resid) / scale if scale > 0 else np.zeros(n)
        else:
            scale = float("nan")
            with np.errstate(divide="ignore", invalid="ignore"):
                score = np.where(pred != 0, 100.0 * np.abs(resid / pred), np.inf)
        kept = removed == 0
        new = kept & (score > thr)
        capped = False
        room = cap - int((~kept).sum())
        if new.sum() > room:
            # remove only the worst points up to the cap
            cand = np.flatnonzero(new)
            worst = cand[np.argsort(score[cand])[::-1][: max(room, 0)]]
            new = np.zeros(n, dtype=bool)
            new[worst] = True
            capped = True
        removed[new] = k
        kept = removed == 0
        if new.any():
            model = fit_fixed(x[kept], y[kept], names, nodes)
            pred = model.predict(x)
        r2_kept = r2_score(y[kept], pred[kept])
        log.append(
            {
                "pass": k,
                "threshold": thr,
                "scale": scale,
                "n_removed": int(new.sum()),
                "n_kept": int(kept.sum()),
                "r2_kept": r2_kept,
            }
        )
        if capped:
            stop = f"cap of {cfg.max_removed_fraction:g} removed reached"
            break
        if r2_target is not None and r2_kept >= r2_target:
            stop = f"r2 target {r2_target:g} reached"
            break
    kept = removed == 0
    out = frame.copy()
    out["kept"] = kept
    out["removed_in_pass"] = removed
    scalars: dict[str, Any] = {
        "n_samples": int(n),
        "n_kept": int(kept.sum()),
        "filter_removed_fraction": float(1.0 - kept.mean()),
        "filter_mode": cfg.mode,
        "filter_target": cfg.target,
        "filter_structure": dict(first.structure_),
        "filter_r2_initial": float(first.r2_),
        "filter_r2_kept": float(r2_kept),
        "filter_r2_all": r2_score(y, pred),
        "filter_r2_heldout": heldout_r2_all(x, y, names, nodes, kept, cfg.cv_blocks),
        "filter_passes": log,
        "filter_stop": stop,
    }
    notes = [f"filter: {int((~kept).sum())} of {n} points removed in {len(log)} passes ({stop})"]
    return StageResult(out, scalars, notes)


SPEC = StageSpec(
    name="filter",
    run=run,
    config_cls=FilterConfig,
    test_types=("free_to_roll",),
    columns={"free_to_roll": COLUMNS},
    doc="model-based filter: passes with a falling threshold (robust MAD scale or the paper's %)",
    requires=lambda cfg, test_type: Contract(columns=(*cfg.inputs, cfg.target)),
    provides=Contract(scalars=("n_kept",)),
    verdict=("n_kept",),
)
