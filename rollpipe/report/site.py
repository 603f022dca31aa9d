"""What the HTML report shows of an output folder: plain data, read by the pipeline.

The pages are written from a :class:`Site` only (:func:`rollpipe.report.write_site`);
how it is read from the artifacts, row files and figure records on disk is the
pipeline's (:mod:`rollpipe.pipeline.site`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rollpipe.io.artifacts import safe_name


@dataclass
class RunPage:
    """One run: its verdict row, notes and figures (file names in ``<out>/<run_id>/``)."""

    run_id: str
    row: dict[str, Any]
    notes: list[str] = field(default_factory=list)
    #: ``(stage, file name)`` of the configured stages' figures, in stage order
    figures: list[tuple[str, str]] = field(default_factory=list)
    #: the stages of the run's last batch, in order
    stages: list[str] = field(default_factory=list)
    #: the run's scalars (every run-level stage's, from its row file)
    scalars: dict[str, Any] = field(default_factory=dict)
    #: the run's metadata (from its row file)
    meta: dict[str, Any] = field(default_factory=dict)
    #: a page ``<out>/<run_id>/index.html`` (not for a run that failed before any stage
    #: wrote its folder: it is on the index and under problems found)
    has_page: bool = True


@dataclass
class GroupPage:
    """A frequency series (``series/``) or a campaign (``campaigns/``)."""

    kind: str  # "series" | "campaigns"
    group_id: str
    members: list[str]
    scalars: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    error: str = ""
    #: file names in ``<out>/<kind>/`` (the group stages' figures, then the report's own)
    figures: list[str] = field(default_factory=list)

    @property
    def file_stem(self) -> str:
        return safe_name(self.group_id)


@dataclass
class Site:
    """An output folder as the report shows it."""

    out: Path
    #: the verdict table's rows, sorted by run
    rows: list[dict[str, Any]]
    runs: dict[str, RunPage]
    series: list[GroupPage] = field(default_factory=list)
    campaigns: list[GroupPage] = field(default_factory=list)
    #: one line each: what went wrong or needs a look (errors, failed figures, ...)
    problems: list[str] = field(default_factory=list)
