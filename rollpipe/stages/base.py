"""What every stage returns, and the stage specification kept in the registry.

Two levels of stage:

- ``run``: ``run(frame, meta, cfg, upstream) -> StageResult`` on one run.
- ``group``: after every run's run-level stages, runs are grouped by
  ``group_key(meta)`` (e.g. a forced-oscillation frequency series, or one
  configuration of a free-to-roll campaign) and
  ``run_group(members, cfg, state) -> GroupResult`` sees the whole group. Group-level
  stages come after all run-level ones in a stage list. ``state`` carries what earlier
  group stages of the same group returned (e.g. fitted models).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import pandas as pd


@dataclass
class StageResult:
    """A stage's output: the run's frame with the stage's columns, and scalars."""

    frame: pd.DataFrame
    scalars: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


@dataclass
class GroupMember:
    """One run of a group, as a group-level stage sees it."""

    run_id: str
    meta: dict[str, Any]
    #: merged scalars of the run's run-level stages
    scalars: dict[str, Any]
    #: loads the frame of the run's last run-level artifact (lazily: it may be large)
    load_frame: Callable[[], pd.DataFrame]


@dataclass
class GroupResult:
    """A group-level stage's output."""

    #: the group's table (e.g. one row per frequency), or None
    table: pd.DataFrame | None = None
    #: scalars of the group as a whole
    scalars: dict[str, Any] = field(default_factory=dict)
    #: scalars added to each member run's verdict row, by run_id
    per_run: dict[str, dict[str, Any]] = field(default_factory=dict)
    #: what the stage's report figures need (drawn by :mod:`rollpipe.plots` after the
    #: stage, never by the stage itself); empty when there is nothing to draw
    plot_data: dict[str, Any] = field(default_factory=dict)
    #: passed to later group stages of the same group
    state: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


#: ``run(frame, meta, cfg, upstream) -> StageResult``; ``upstream`` maps earlier
#: stage names to their scalars.
StageFn = Callable[[pd.DataFrame, dict[str, Any], Any, Mapping[str, dict[str, Any]]], StageResult]
GroupFn = Callable[[list[GroupMember], Any, dict[str, Any]], GroupResult]


@dataclass(frozen=True)
class StageSpec:
    """A registered stage."""

    name: str
    run: StageFn | None
    config_cls: type
    test_types: tuple[str, ...]
    #: columns the stage guarantees per OUTPUT_FORMAT.md, by test type
    columns: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    doc: str = ""
    level: str = "run"  # "run" or "group"
    run_group: GroupFn | None = None
    #: group name of a run's metadata (group-level stages only)
    group_key: Callable[[dict[str, Any]], str] | None = None
    #: folder under <out> for the group artifacts, e.g. "series"
    group_dir: str = "groups"
