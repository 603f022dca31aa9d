"""Plots for test reports (matplotlib, Agg backend, no global pyplot state).

The pipeline draws each stage's figures from the stage's result after the stage ran:
stages compute, they never plot (python-control's rule: computing a response and
plotting it are separate functions). One figure function per stage:

- run level, ``RUN_FIGURES[stage](frame, scalars, meta) -> {name: Figure}``;
- group level, ``GROUP_FIGURES[stage](plot_data) -> {name: Figure}`` with the
  ``plot_data`` of the stage's :class:`~rollpipe.stages.base.GroupResult`.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

import pandas as pd

RunFigureFn = Callable[[pd.DataFrame, dict[str, Any], dict[str, Any]], dict[str, Any]]
GroupFigureFn = Callable[[dict[str, Any]], dict[str, Any]]

#: stage -> ``module:function`` of its figure function, imported when first drawn (so a
#: process that draws nothing, e.g. with plots off, never imports matplotlib)
RUN_FIGURES: dict[str, str] = {
    "ingest": "rollpipe.plots.ingest:ingest_figures",
    "friction": "rollpipe.plots.ftr:friction_figure",
    "filter": "rollpipe.plots.ftr:filter_figure",
    "fuzzy_fit": "rollpipe.plots.ftr:fit_figure",
    "derivatives": "rollpipe.plots.ftr:derivatives_figure",
    "classify": "rollpipe.plots.classify:classify_figure",
    "discrepancy": "rollpipe.plots.discrepancy:discrepancy_figure",
}

GROUP_FIGURES: dict[str, str] = {
    "atf_fit": "rollpipe.plots.oscillation:atf_fit_figures",
    "compare": "rollpipe.plots.oscillation_time:compare_figures",
    "campaign_fit": "rollpipe.plots.campaign:campaign_figures",
}


def figure_function(registry: dict[str, str], stage: str) -> Callable[..., dict[str, Any]] | None:
    """The figure function registered for ``stage`` (imported now), or None."""
    target = registry.get(stage)
    if target is None:
        return None
    module, _, name = target.partition(":")
    return getattr(importlib.import_module(module), name)


def run_figures(
    stage: str, frame: pd.DataFrame, scalars: dict[str, Any], meta: dict[str, Any]
) -> dict[str, Any]:
    """The report figures of run-level stage ``stage`` ({} if it draws none)."""
    fn = figure_function(RUN_FIGURES, stage)
    return fn(frame, scalars, meta) if fn is not None else {}


def group_figures(stage: str, plot_data: dict[str, Any]) -> dict[str, Any]:
    """The report figures of group-level stage ``stage`` from its ``plot_data``."""
    fn = figure_function(GROUP_FIGURES, stage)
    return fn(plot_data) if fn is not None and plot_data else {}
