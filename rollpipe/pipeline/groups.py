"""Group-level stages: frequency series and campaigns, after every run's run-level stages.

:func:`process_groups` groups the finished runs by the first group stage's
``group_key`` and runs the group stages over each group, as one step of the stage
loop (:mod:`rollpipe.pipeline.loop`) whose artifact is
``<out>/<group_dir>/<group>.parquet``.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd

from rollpipe.config import Config
from rollpipe.io.artifacts import read_artifact, read_artifact_info, safe_name
from rollpipe.io.metadata import TEST_TYPES
from rollpipe.io.plotdata import load_plot_data, save_plot_data
from rollpipe.options import as_dict
from rollpipe.pipeline.cache import base_info, code_changed, is_fresh, stage_key
from rollpipe.pipeline.executor import Executor
from rollpipe.pipeline.failures import classify_failure
from rollpipe.pipeline.loop import Figures, Produced, Step, plan_steps, run_steps
from rollpipe.pipeline.outcomes import GroupOutcome, ProgressFn, RunOutcome
from rollpipe.plots import group_figures
from rollpipe.stages import REGISTRY
from rollpipe.stages.base import GroupMember
from rollpipe.stages.handoffs import Upstream
from rollpipe.verdicts import verdict_row


def _group_members(outcomes: list[RunOutcome]) -> list[GroupMember]:
    def loader(path: Path):
        return lambda: read_artifact(path)[0]

    def handoffs(o: RunOutcome) -> Upstream:
        up = Upstream()
        for name, scalars in o.stage_scalars.items():
            kind = REGISTRY[name].handoff
            if kind is not None:
                up.put(kind, lambda kind=kind, s=scalars: kind.from_outputs(s, {}))
        return up

    return [
        GroupMember(o.run_id, o.meta, o.scalars, loader(o.last_artifact), handoffs(o))
        for o in outcomes
    ]


def process_groups(
    cfg: Config,
    outcomes: list[RunOutcome],
    out_dir: Path,
    from_stage: str | None = None,
    to_stage: str | None = None,
    force: bool = False,
    progress: ProgressFn | None = None,
    executor: Executor | None = None,
) -> list[GroupOutcome]:
    """Run the group-level stages (e.g. a frequency series) over groups of finished runs.

    A group's artifact ``<out>/<group_dir>/<group>.parquet`` holds its table and, in
    its metadata, the stage key (members' run-level keys and the group stages'
    configs), the group scalars and the scalars given to each member run; an
    up-to-date group is not recomputed. Member runs' verdict rows get their scalars;
    a failed group marks its members ``status = error``. With an ``executor``, the
    groups run on its workers (a Dask cluster; a local pool of ``--jobs`` takes the
    groups that compute when there are two or more), else here, one after the other.
    """
    note = progress or (lambda *_: None)
    work = _group_work(cfg, outcomes, to_stage)
    call = functools.partial(
        run_group, cfg=cfg, out_dir=out_dir, from_stage=from_stage, force=force
    )
    results: dict[int, GroupOutcome] = {}
    away = set(range(len(work))) if executor is not None else set()
    if executor is not None and executor.name != "dask":
        # a local pool takes only the groups that compute: reusing one is a metadata
        # read here, and a single computing group would only pay a worker's start-up
        away = {
            k for k, item in enumerate(work) if not _fresh(item, cfg, out_dir, from_stage, force)
        }
        if len(away) < 2:
            away = set()
    for k, item in enumerate(work):
        if k not in away:
            results[k] = call(item, note=note)
    if away:  # on the executor's workers; a group whose worker died twice is an error
        index = {id(work[k]): k for k in away}

        def done(item, outcome: GroupOutcome) -> None:  # noqa: ANN001
            for stage, what in outcome.stages:
                note(outcome.group_id, stage, what)
            results[index[id(item)]] = outcome

        def lost(item, why: str) -> None:  # noqa: ANN001
            gid, members, group_names = item
            path = out_dir / REGISTRY[group_names[0]].group_dir / f"{safe_name(gid)}.parquet"
            outcome = GroupOutcome(gid, [o.run_id for o in members], path)
            outcome.error = f"{REGISTRY[group_names[0]].group_dir} {gid}: internal error: {why}"
            outcome.error_kind = "internal"
            note(gid, "", "error")
            results[index[id(item)]] = outcome

        executor.map(call, [work[k] for k in sorted(away)], done, lost)
    for k, (_, members, group_names) in enumerate(work):
        _give_members(results[k], members, group_names)
    return [results[k] for k in range(len(work))]


class _GroupWork:
    """One group's chain of group stages, run as one step."""

    def __init__(self, cfg, gid, members, group_names, path, configs, key, outcome) -> None:  # noqa: ANN001
        self.cfg, self.gid, self.members = cfg, gid, members
        self.group_names, self.path, self.configs, self.key = group_names, path, configs, key
        self.outcome = outcome
        self.current = group_names[0]

    def plot_data_path(self, stage: str) -> Path:
        """Where a group stage's ``plot_data`` is kept: ``<group>.<stage>.plot.npz``."""
        return self.path.with_name(f"{self.path.stem}.{stage}.plot.npz")

    def _figures(self, stage: str, data: Callable[[], dict[str, Any]]) -> Figures:
        return Figures(
            lambda: group_figures(stage, data()), self.path.parent, self.path.stem, stage
        )

    def redraw(self, info: dict[str, Any]) -> list[Figures]:
        """The group's figures from the saved plot data (no stage runs)."""
        return [
            self._figures(name, lambda p=self.plot_data_path(name): load_plot_data(p))
            for name in self.group_names
            if self.plot_data_path(name).exists()
        ]

    def reuse(self, info: dict[str, Any]) -> None:
        self.outcome.per_run = info.get("per_run", {})
        self.outcome.scalars = info.get("scalars", {})

    def compute(self) -> Produced:
        state: dict[type, Any] = {}
        table = None
        per_run: dict[str, dict] = {o.run_id: {} for o in self.members}
        scalars: dict[str, Any] = {}
        notes: list[str] = []
        figures: list[Figures] = []
        group_members = _group_members(self.members)
        for name in self.group_names:
            self.current = name
            res = REGISTRY[name].run_group(group_members, self.cfg.stage_config(name), state)
            state.update(res.state)
            table = res.table if res.table is not None else table
            for run_id, extra in res.per_run.items():
                per_run.setdefault(run_id, {}).update(extra)
            scalars.update(res.scalars)
            notes += res.notes
            if res.plot_data:
                save_plot_data(self.plot_data_path(name), res.plot_data)
                figures.append(self._figures(name, lambda data=res.plot_data: data))
        self.outcome.per_run, self.outcome.scalars, self.outcome.notes = per_run, scalars, notes
        info = {
            **base_info(self.key, scalars, notes, dict(self.configs)),
            "group": self.gid,
            "stages": [n for n, _ in self.configs],
            "members": self.outcome.members,
            "per_run": per_run,
        }
        return Produced(table if table is not None else pd.DataFrame(), info, figures)


def _group_work(
    cfg: Config, outcomes: list[RunOutcome], to_stage: str | None
) -> list[tuple[str, list[RunOutcome], tuple[str, ...]]]:
    """The groups of finished runs: ``(group id, members, group stages)``, sorted."""
    work: list[tuple[str, list[RunOutcome], tuple[str, ...]]] = []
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
        work += [(gid, members, group_names) for gid, members in sorted(groups.items())]
    return work


def _fresh(item, cfg: Config, out_dir: Path, from_stage: str | None, force: bool) -> bool:  # noqa: ANN001
    """Whether :func:`run_group` would reuse the group's artifact (not forced, its key
    that of this work)."""
    if force or from_stage in item[2]:
        return False
    path, _, key = _group_step(item, cfg, out_dir)
    return is_fresh(read_artifact_info(path), key)


def _group_step(item, cfg: Config, out_dir: Path) -> tuple[Path, list, str]:  # noqa: ANN001
    """A group's artifact path, its stages' configs and its stage key."""
    gid, members, group_names = item
    first = REGISTRY[group_names[0]]
    path = out_dir / first.group_dir / f"{safe_name(gid)}.parquet"
    configs = [(n, as_dict(cfg.stage_config(n))) for n in group_names]
    key = stage_key("group", [("members", {o.run_id: o.last_key for o in members}), *configs])
    return path, configs, key


def plan_groups(
    cfg: Config,
    outcomes: list[RunOutcome],
    changed: set[str],
    out_dir: Path,
    from_stage: str | None = None,
    to_stage: str | None = None,
    force: bool = False,
) -> list[tuple[str, str, str, str]]:
    """What :func:`process_groups` would do, writing nothing: ``(group id, stage, action,
    reason)``; ``changed`` holds the runs whose run-level stages would run."""
    plan = []
    for item in _group_work(cfg, outcomes, to_stage):
        gid, members, group_names = item
        path, _, key = _group_step(item, cfg, out_dir)
        redo = sorted(o.run_id for o in members if o.run_id in changed)

        def explain(info, key=key, redo=redo) -> str:  # noqa: ANN001
            if info is None:
                return "missing artifact"
            if is_fresh(info, key):
                return "up to date"
            if redo:
                return "member run(s) change: " + ", ".join(redo)
            if code_changed(info):
                return "code changed"
            return "config or members changed"

        step = Step(group_names, key, path, lambda: None, lambda info: None, explain=explain)
        step_force = force or (from_stage in group_names)
        plan += [(gid, *entry) for entry in plan_steps([step], force=step_force)]
    return plan


def run_group(
    item: tuple[str, list[RunOutcome], tuple[str, ...]],
    cfg: Config,
    out_dir: Path,
    from_stage: str | None = None,
    force: bool = False,
    note: ProgressFn | None = None,
) -> GroupOutcome:
    """One group ``(group id, member runs, group stages)``: its stages run or reused,
    its artifact written; never raises (a failure is the outcome's ``error``). What an
    executor's worker calls; the members' rows are the caller's (:func:`_give_members`)."""
    gid, members, group_names = item
    note = note or (lambda *_: None)
    first = REGISTRY[group_names[0]]
    path, configs, key = _group_step(item, cfg, out_dir)
    outcome = GroupOutcome(gid, [o.run_id for o in members], path)
    work = _GroupWork(cfg, gid, members, group_names, path, configs, key, outcome)

    def status(stage: str, what: str) -> None:
        outcome.stages.append((stage, what))
        note(gid, stage, what)

    try:
        run_steps(
            [Step(group_names, key, path, work.compute, work.reuse, redraw=work.redraw)],
            force=force or (from_stage in group_names),
            plots=cfg.report.plots,
            dpi=cfg.report.dpi,
            status=status,
            figure_failed=outcome.notes.append,
        )
    except Exception as exc:  # bad input or a bug: the group's error, its members' too
        failure = classify_failure(exc, f"{first.group_dir} {gid}", work.current)
        outcome.error, outcome.error_kind, outcome.detail = (
            failure.message,
            failure.kind,
            failure.detail,
        )
    return outcome


def _give_members(
    outcome: GroupOutcome, members: list[RunOutcome], group_names: tuple[str, ...]
) -> None:
    """The group's scalars into its members' rows, or its error."""
    for o in members:
        if outcome.error:
            o.status, o.error, o.error_kind = "error", outcome.error, outcome.error_kind
            o.row = verdict_row(o.run_id, o.test_type, "error", o.error, meta=o.meta)
        else:
            given = outcome.per_run.get(o.run_id, {})
            o.scalars = {**o.scalars, **given}
            declared = {c for n in group_names for c in REGISTRY[n].verdict}
            o.verdict_fields.update({c: v for c, v in given.items() if c in declared})
            o.row = verdict_row(o.run_id, o.test_type, "ok", "", o.verdict_fields, o.meta)
            o.stages += outcome.stages
