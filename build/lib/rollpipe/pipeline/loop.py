"""The one stage loop, for run-level stages and group-level stage chains alike.

A :class:`Step` is a unit of work with one artifact: a run-level stage
(``<out>/<run_id>/NN_<stage>.parquet``) or a group's chain of group stages
(``<out>/<group_dir>/<group>.parquet``). For every step the loop reads the artifact's
metadata once, reuses it when it is up to date (or when the step lies before
``--from``), otherwise computes, writes the artifact atomically and draws the step's
figures. Freshness, the artifact metadata and the figures are handled here only.
A step without a path (the Python API's in-memory analysis) is always computed and
nothing is written; :func:`plan_steps` says what :func:`run_steps` would do, and why.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from rollpipe.errors import RunDataError, one_line
from rollpipe.io.artifacts import write_artifact
from rollpipe.io.figures import figures_current, save_figures, write_figure_record
from rollpipe.pipeline.cache import artifact_info, is_fresh

#: ``status(stage, "ran" | "up to date")``
StatusFn = Callable[[str, str], None]


@dataclass
class Figures:
    """Figures to draw once a step's artifact is written: ``draw() -> {name: Figure}``
    saved as ``<directory>/<prefix>[_<name>].png``."""

    draw: Callable[[], dict[str, Any]]
    directory: Path
    prefix: str
    stage: str


@dataclass
class Produced:
    """What a step's computation gives the loop to write."""

    frame: pd.DataFrame
    info: dict[str, Any]
    figures: list[Figures] = field(default_factory=list)


@dataclass
class Step:
    """One unit of work with its own artifact.

    Attributes
    ----------
    names : tuple of str
        The stage(s) the step runs (one run-level stage, or a group's chain).
    key : str
        The stage key the artifact must carry to be up to date.
    path : Path or None
        The artifact; ``None``: computed in memory, nothing read or written.
    compute : callable
        ``compute() -> Produced``: run the stage(s).
    reuse : callable
        ``reuse(info)``: take an up-to-date artifact's metadata instead.
    required : bool
        The step lies before ``--from``: its artifact is reused whatever its key, and
        a missing one is an error; no status is reported for it.
    redraw : callable, optional
        ``redraw(info) -> [Figures]``: the step's figures drawn from its saved outputs,
        for an up-to-date artifact whose figures are missing or older (plots turned on
        after a run without them): no stage runs.
    explain : callable, optional
        ``explain(info) -> str``: why the artifact is or is not up to date (a dry run).
    """

    names: tuple[str, ...]
    key: str
    path: Path | None
    compute: Callable[[], Produced]
    reuse: Callable[[dict[str, Any]], None]
    required: bool = False
    redraw: Callable[[dict[str, Any]], list[Figures]] | None = None
    explain: Callable[[dict[str, Any] | None], str] | None = None


def _decide(step: Step, info: dict[str, Any] | None, force: bool) -> str:
    """``required`` (before --from), ``reuse`` (up to date) or ``compute``."""
    if step.path is None:
        return "compute"
    if step.required:
        if info is None:
            raise RunDataError(
                f"{step.path}: artifact: expected an earlier run's output for --from, found none"
            )
        return "required"
    return "reuse" if is_fresh(info, step.key) and not force else "compute"


def plan_steps(steps: Iterable[Step], *, force: bool) -> list[tuple[str, str, str]]:
    """What :func:`run_steps` would do, writing nothing: ``(stage, action, reason)`` with
    action ``run`` / ``skip`` / ``reuse`` (before --from) and the reason from the step's
    ``explain`` (``forced`` with ``force``)."""
    plan = []
    for step in steps:
        info = artifact_info(step.path) if step.path is not None else None
        action = _decide(step, info, force)
        why = step.explain(info) if step.explain else ""
        if action == "compute" and force and why == "up to date":
            why = "forced"
        name = {"compute": "run", "reuse": "skip", "required": "reuse"}[action]
        if action == "required":
            why = "before --from"
        plan += [(stage, name, why) for stage in step.names]
    return plan


def run_steps(
    steps: Iterable[Step],
    *,
    force: bool,
    plots: bool,
    dpi: int,
    status: StatusFn,
    figure_failed: Callable[[str], None],
) -> None:
    """Run ``steps`` in order (see the module docstring); raises what a stage raises."""
    for step in steps:
        info = artifact_info(step.path) if step.path is not None else None
        action = _decide(step, info, force)
        if action == "required":
            step.reuse(info)
            continue
        if action == "reuse":
            step.reuse(info)
            if plots and step.redraw is not None and not figures_current(step.path, step.key):
                _draw(step, step.redraw(info), dpi, figure_failed)
            for name in step.names:
                status(name, "up to date")
            continue
        produced = step.compute()
        if step.path is not None:
            write_artifact(step.path, produced.frame, produced.info)
            if plots:
                _draw(step, produced.figures, dpi, figure_failed)
        for name in step.names:
            status(name, "ran")


def _draw(
    step: Step, figures: list[Figures], dpi: int, figure_failed: Callable[[str], None]
) -> None:
    """Draw a step's figures and record them (not recorded if one failed: retried later)."""
    files: list[str] = []
    complete = True
    for fig in figures:
        written = draw_figures(fig, dpi, figure_failed)
        complete = complete and written is not None
        files += written or []
    if complete:
        write_figure_record(step.path, step.key, files)


def draw_figures(fig: Figures, dpi: int, figure_failed: Callable[[str], None]) -> list[str] | None:
    """Draw and save one stage's figures; a failure is a note, never the run's error."""
    try:
        return save_figures(fig.draw(), fig.directory, fig.prefix, dpi)
    except Exception as exc:  # a figure must not cost the run its results
        figure_failed(f"plot of stage '{fig.stage}' failed: {type(exc).__name__}: {one_line(exc)}")
        return None
