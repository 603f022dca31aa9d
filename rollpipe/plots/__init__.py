"""Plots for test reports (matplotlib, Agg backend, no global pyplot state).

The pipeline draws each stage's figures from the stage's result after the stage ran:
stages compute, they never plot (python-control's rule: computing a response and
plotting it are separate functions). One figure function per stage:

- run level, ``RUN_FIGURES[stage](frame, scalars, meta) -> {name: Figure}``;
- group level, ``GROUP_FIGURES[stage](plot_data) -> {name: Figure}`` with the
  ``plot_data`` of the stage's :class:`~rollpipe.stages.base.GroupResult`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pandas as pd

from rollpipe.plots.campaign import campaign_figures
from rollpipe.plots.classify import classify_figure
from rollpipe.plots.discrepancy import discrepancy_figure
from rollpipe.plots.ftr import derivatives_figure, filter_figure, fit_figure, friction_figure
from rollpipe.plots.ingest import ingest_figures
from rollpipe.plots.oscillation import atf_fit_figures
from rollpipe.plots.oscillation_time import compare_figures

RunFigureFn = Callable[[pd.DataFrame, dict[str, Any], dict[str, Any]], dict[str, Any]]
GroupFigureFn = Callable[[dict[str, Any]], dict[str, Any]]

RUN_FIGURES: dict[str, RunFigureFn] = {
    "ingest": ingest_figures,
    "friction": friction_figure,
    "filter": filter_figure,
    "fuzzy_fit": fit_figure,
    "derivatives": derivatives_figure,
    "classify": classify_figure,
    "discrepancy": discrepancy_figure,
}

GROUP_FIGURES: dict[str, GroupFigureFn] = {
    "atf_fit": atf_fit_figures,
    "compare": compare_figures,
    "campaign_fit": campaign_figures,
}


def run_figures(
    stage: str, frame: pd.DataFrame, scalars: dict[str, Any], meta: dict[str, Any]
) -> dict[str, Any]:
    """The report figures of run-level stage ``stage`` ({} if it draws none)."""
    fn = RUN_FIGURES.get(stage)
    return fn(frame, scalars, meta) if fn is not None else {}


def group_figures(stage: str, plot_data: dict[str, Any]) -> dict[str, Any]:
    """The report figures of group-level stage ``stage`` from its ``plot_data``."""
    fn = GROUP_FIGURES.get(stage)
    return fn(plot_data) if fn is not None and plot_data else {}
