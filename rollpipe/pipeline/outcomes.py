"""What a batch reports: one outcome per run and per group, and the progress callback."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: ``callback(run_id, stage, status)``; status is ``ran``, ``up to date``, ``done`` or ``error``
ProgressFn = Callable[[str, str, str], None]


@dataclass
class RunOutcome:
    """What happened to one run."""

    run_id: str
    label: str
    test_type: str
    status: str  # ok | error
    error: str = ""
    error_kind: str = ""  # input | internal
    stages: list[tuple[str, str]] = field(default_factory=list)
    row: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    detail: str = ""  # traceback of an internal error
    meta: dict[str, Any] = field(default_factory=dict)
    #: every run-level stage's scalars (what group stages see of the run)
    scalars: dict[str, Any] = field(default_factory=dict)
    #: each run-level stage's own scalars, by stage (the members' hand-offs in groups)
    stage_scalars: dict[str, dict[str, Any]] = field(default_factory=dict)
    #: the verdict-table values, each from the stage that declares its column
    verdict_fields: dict[str, Any] = field(default_factory=dict)
    last_artifact: Path | None = None
    last_key: str = ""
    complete: bool = False  # every run-level stage of its list ran or is up to date


@dataclass
class GroupOutcome:
    """What happened to one group (e.g. a frequency series)."""

    group_id: str
    members: list[str]
    path: Path
    stages: list[tuple[str, str]] = field(default_factory=list)
    scalars: dict[str, Any] = field(default_factory=dict)
    per_run: dict[str, dict[str, Any]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    error: str = ""
    error_kind: str = ""
    detail: str = ""


@dataclass
class PipelineReport:
    """The outcome of a batch."""

    outcomes: list[RunOutcome]
    out_dir: Path
    verdict_paths: tuple[Path, Path] | None = None
    report_path: Path | None = None
    html_path: Path | None = None  # <out>/index.html
    groups: list[GroupOutcome] = field(default_factory=list)

    @property
    def n_errors(self) -> int:
        return sum(o.status == "error" for o in self.outcomes)

    @property
    def exit_code(self) -> int:
        """0 all ok, 1 an internal failure, 2 bad input (and no internal failure)."""
        kinds = {o.error_kind for o in self.outcomes if o.status == "error"}
        if "internal" in kinds:
            return 1
        return 2 if "input" in kinds else 0
