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


@dataclass(frozen=True)
class Contract:
    """What a stage needs from the stages before it, or gives the stages after it.

    ``columns`` are artifact columns (the frame a stage receives), ``scalars`` scalar
    results by name, ``models`` fitted models by name (e.g. ``fuzzy_model`` and
    ``fuzzy_model:cl_balance``, the fuzzy model of the balance coefficient).
    """

    columns: tuple[str, ...] = ()
    scalars: tuple[str, ...] = ()
    models: tuple[str, ...] = ()

    def missing(self, available: Contract) -> Contract:
        """What of this contract ``available`` lacks."""
        return Contract(
            tuple(c for c in self.columns if c not in available.columns),
            tuple(c for c in self.scalars if c not in available.scalars),
            tuple(c for c in self.models if c not in available.models),
        )

    def __or__(self, other: Contract) -> Contract:
        def union(a: tuple[str, ...], b: tuple[str, ...]) -> tuple[str, ...]:
            return a + tuple(x for x in b if x not in a)

        return Contract(
            union(self.columns, other.columns),
            union(self.scalars, other.scalars),
            union(self.models, other.models),
        )

    def __bool__(self) -> bool:
        return bool(self.columns or self.scalars or self.models)


#: ``contract(stage_config, test_type) -> Contract``, or a fixed :class:`Contract`
ContractFn = Callable[[Any, str], Contract]


@dataclass
class StageResult:
    """A stage's output: the run's frame with the stage's columns, scalars, fitted models.

    ``scalars`` are JSON-able (the artifact's metadata, the verdict table through
    ``StageSpec.verdict``); ``models`` are fitted objects by their contract name (e.g.
    ``fuzzy_model``), saved beside the artifact when they have ``save``/``load``. Later
    stages read neither by key: they get the stage's typed hand-off
    (``StageSpec.handoff``, :mod:`rollpipe.stages.handoffs`).
    """

    frame: pd.DataFrame
    scalars: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    models: dict[str, Any] = field(default_factory=dict)


@dataclass
class GroupMember:
    """One run of a group, as a group-level stage sees it."""

    run_id: str
    meta: dict[str, Any]
    #: merged scalars of the run's run-level stages
    scalars: dict[str, Any]
    #: loads the frame of the run's last run-level artifact (lazily: it may be large)
    load_frame: Callable[[], pd.DataFrame]
    #: the run's typed hand-offs (:class:`rollpipe.stages.handoffs.Upstream`)
    upstream: Any = None

    def get(self, kind: type) -> Any:
        """The run's hand-off of type ``kind`` (e.g. its ``SeriesPoint``), or None."""
        return self.upstream.get(kind) if self.upstream is not None else None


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
    #: typed results passed to later group stages of the same group, by type
    state: dict[type, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


#: ``run(frame, meta, cfg, upstream) -> StageResult``; ``upstream`` holds the earlier
#: stages' typed hand-offs (:class:`rollpipe.stages.handoffs.Upstream`).
StageFn = Callable[[pd.DataFrame, dict[str, Any], Any, Any], StageResult]
GroupFn = Callable[[list[GroupMember], Any, dict[type, Any]], GroupResult]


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
    #: what the stage needs from the stages before it (checked when the config loads)
    requires: Contract | ContractFn = Contract()
    #: what it gives the stages after it, beyond ``columns`` (which it always gives)
    provides: Contract | ContractFn = Contract()
    #: the typed result later stages read (a class with ``from_outputs(scalars, models)``)
    handoff: type | None = None
    #: verdict-table columns (rollpipe.verdicts.SCHEMA) this stage fills from its scalars
    #: (group stages: from the scalars they give each member run); one stage per column
    #: and test type
    verdict: tuple[str, ...] = ()

    def needs(self, cfg: Any, test_type: str) -> Contract:
        """The stage's requirements under config ``cfg`` for ``test_type`` runs."""
        return self.requires(cfg, test_type) if callable(self.requires) else self.requires

    def gives(self, cfg: Any, test_type: str) -> Contract:
        """What the stage gives under ``cfg``: its ``provides`` and its ``columns``."""
        extra = self.provides(cfg, test_type) if callable(self.provides) else self.provides
        return Contract(columns=tuple(self.columns.get(test_type, ()))) | extra
