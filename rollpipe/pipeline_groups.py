"""Group-level stages of the pipeline: frequency series and campaigns (pipeline I/O).

After every run's run-level stages, :func:`process_groups` groups the finished runs
by the first group stage's ``group_key`` and runs the group stages over each group;
the group artifact ``<out>/<group_dir>/<group>.parquet`` is written here, as the run
artifacts are in :mod:`rollpipe.pipeline`.
"""

from __future__ import annotations

import re
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pandas as pd

from rollpipe._version import __version__
from rollpipe.config import Config, as_dict
from rollpipe.errors import RollpipeError, one_line
from rollpipe.io.artifacts import read_artifact, read_artifact_info, stage_key, write_artifact
from rollpipe.io.figures import save_figures
from rollpipe.io.metadata import TEST_TYPES
from rollpipe.plots import group_figures
from rollpipe.stages import REGISTRY
from rollpipe.stages.base import GroupMember
from rollpipe.verdicts import verdict_row

if TYPE_CHECKING:
    from rollpipe.pipeline import ProgressFn, RunOutcome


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


def _group_members(outcomes: list[RunOutcome], out_dir: Path) -> list[GroupMember]:
    def loader(path: Path):
        return lambda: read_artifact(path)[0]

    return [GroupMember(o.run_id, o.meta, o.scalars, loader(o.last_artifact)) for o in outcomes]


def process_groups(
    cfg: Config,
    outcomes: list[RunOutcome],
    out_dir: Path,
    from_stage: str | None = None,
    to_stage: str | None = None,
    force: bool = False,
    progress: ProgressFn | None = None,
) -> list[GroupOutcome]:
    """Run the group-level stages (e.g. a frequency series) over groups of finished runs.

    A group's artifact ``<out>/<group_dir>/<group>.parquet`` holds its table and, in
    its metadata, the stage key (members' run-level keys and the group stages'
    configs), the group scalars and the scalars given to each member run; an
    up-to-date group is not recomputed. Member runs' verdict rows get their scalars;
    a failed group marks its members ``status = error``.
    """
    note = progress or (lambda *_: None)
    results: list[GroupOutcome] = []
    for test_type in TEST_TYPES:
        all_names = tuple(getattr(cfg.pipeline, test_type))
        group_names = tuple(n for n in all_names if REGISTRY[n].level == "group")
        if not group_names:
            continue
        if to_stage is not None and to_stage in all_names and to_stage not in group_names:
            continue
        first = REGISTRY[group_names[0]]
        runs = [o for o in outcomes if o.status == "ok" and o.test_type == test_type and o.complete]
        groups: dict[str, list[RunOutcome]] = {}
        for o in runs:
            groups.setdefault(first.group_key(o.meta), []).append(o)
        for gid, members in sorted(groups.items()):
            results.append(
                _process_group(cfg, gid, members, group_names, out_dir, from_stage, force, note)
            )
    return results


def _process_group(cfg, gid, members, group_names, out_dir, from_stage, force, note):
    first = REGISTRY[group_names[0]]
    path = out_dir / first.group_dir / f"{safe_name(gid)}.parquet"
    configs = [(n, as_dict(cfg.stage_config(n))) for n in group_names]
    key = stage_key("group", [("members", {o.run_id: o.last_key for o in members}), *configs])
    outcome = GroupOutcome(gid, [o.run_id for o in members], path)
    current = group_names[0]
    try:
        info = read_artifact_info(path) if path.exists() else None
        redo = force or (from_stage in group_names)
        if info is not None and info.get("stage_key") == key and not redo:
            outcome.per_run = info.get("per_run", {})
            outcome.scalars = info.get("scalars", {})
            outcome.stages = [(n, "up to date") for n in group_names]
        else:
            state: dict[str, Any] = {}
            table = None
            per_run: dict[str, dict] = {o.run_id: {} for o in members}
            scalars: dict[str, Any] = {}
            notes: list[str] = []
            group_members = _group_members(members, out_dir)
            for name in group_names:
                current = name
                res = REGISTRY[name].run_group(group_members, cfg.stage_config(name), state)
                state.update(res.state)
                table = res.table if res.table is not None else table
                for run_id, extra in res.per_run.items():
                    per_run.setdefault(run_id, {}).update(extra)
                scalars.update(res.scalars)
                notes += res.notes
                if cfg.report.plots and res.plot_data:
                    save_figures(
                        group_figures(name, res.plot_data), path.parent, path.stem, cfg.report.dpi
                    )
                outcome.stages.append((name, "ran"))
                note(gid, name, "ran")
            write_artifact(
                path,
                table if table is not None else pd.DataFrame(),
                {
                    "group": gid,
                    "stages": [n for n, _ in configs],
                    "config": dict(configs),
                    "version": __version__,
                    "members": outcome.members,
                    "stage_key": key,
                    "scalars": scalars,
                    "per_run": per_run,
                    "notes": notes,
                },
            )
            outcome.per_run, outcome.scalars, outcome.notes = per_run, scalars, notes
    except RollpipeError as exc:
        outcome.error = f"{first.group_dir} {gid}: {one_line(exc)}"
        outcome.error_kind = "input"
    except Exception as exc:
        outcome.error = (
            f"{first.group_dir} {gid}: internal error in stage '{current}': "
            f"{type(exc).__name__}: {one_line(exc)}"
        )
        outcome.error_kind = "internal"
        outcome.detail = traceback.format_exc()
    for o in members:
        if outcome.error:
            o.status, o.error, o.error_kind = "error", outcome.error, outcome.error_kind
            o.row = verdict_row(o.run_id, o.test_type, "error", o.error)
        else:
            o.scalars = {**o.scalars, **outcome.per_run.get(o.run_id, {})}
            o.row = verdict_row(o.run_id, o.test_type, "ok", "", o.scalars, o.meta)
            o.stages += outcome.stages
    return outcome


def safe_name(text: str) -> str:
    """A file-name-safe version of a group id."""
    return re.sub(r"[^A-Za-z0-9_.+-]+", "_", str(text)).strip("_") or "group"
