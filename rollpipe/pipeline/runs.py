"""Run-level stages over one run: read it, run or reuse each stage, write its artifacts.

Data flow per run: run file -> :func:`read_run` -> ingest frame -> each stage adds
columns and scalars -> ``<out>/<run_id>/NN_<stage>.parquet`` -> a verdict row.
:func:`analyze_frame` (the Python API's ``analyze``) runs the same steps on a frame in
memory, writing nothing; :func:`plan_run` (``rollpipe run --dry-run``) says what
:func:`process_run` would do and why.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from rollpipe.config import Config
from rollpipe.io.artifacts import artifact_name, read_artifact
from rollpipe.io.metadata import TEST_TYPES
from rollpipe.io.runfile import NanPolicy, Run, RunRef, input_hash, read_run, with_source
from rollpipe.options import as_dict
from rollpipe.pipeline.cache import (
    SavedModels,
    base_info,
    known_test_type,
    save_objects,
    stage_key,
    stale_reason,
)
from rollpipe.pipeline.failures import classify_failure
from rollpipe.pipeline.loop import Figures, Produced, Step, plan_steps, run_steps
from rollpipe.pipeline.outcomes import ProgressFn, RunOutcome
from rollpipe.plots import run_figures
from rollpipe.stages import REGISTRY
from rollpipe.stages.handoffs import Upstream
from rollpipe.verdicts import verdict_row


def nan_policy(cfg: Config) -> NanPolicy:
    """The ingest stage's missing-value policy, which reading a run applies."""
    ingest = cfg.stage_config("ingest")
    return NanPolicy(ingest.max_gap_samples, ingest.max_missing_fraction)


def stage_range(
    names: tuple[str, ...], from_stage: str | None, to_stage: str | None
) -> tuple[int, int]:
    """Positions ``[start, stop)`` of ``--from`` / ``--to`` in a stage list."""
    start = (
        names.index(from_stage)
        if from_stage in names
        else (0 if from_stage is None else len(names))
    )
    stop = names.index(to_stage) + 1 if to_stage in names else len(names)
    return start, stop


def run_level(names: tuple[str, ...]) -> tuple[str, ...]:
    """The run-level prefix of a stage list (group-level stages follow it)."""
    return tuple(n for n in names if REGISTRY[n].level == "run")


def final_key(ref: RunRef, cfg: Config, test_type: str) -> str | None:
    """The stage key the last run-level stage of ``test_type`` would have for ``ref`` now
    (``None`` if the input is missing): a recorded outcome with this key is up to date."""
    digest = input_hash(with_source(ref, cfg.source))
    if digest is None or test_type not in TEST_TYPES:
        return None
    names = run_level(tuple(getattr(cfg.pipeline, test_type)))
    chain = [(name, as_dict(cfg.stage_config(name))) for name in names]
    return stage_key(digest, chain) if chain else None


class _RunWork:
    """The state one run's steps share: the frame, the upstream results, saved objects."""

    def __init__(
        self, ref: RunRef, cfg: Config, out_dir: Path | None, outcome: RunOutcome, keep=False
    ) -> None:
        self.ref, self.cfg, self.outcome = ref, cfg, outcome
        #: ``None``: in memory (the Python API), nothing read from or written to disk
        self.run_dir = out_dir / ref.stem if out_dir is not None else None
        #: ``keep``: every stage's frame and fitted objects are kept (the Python API)
        self.keep = keep
        self.frames: dict[str, pd.DataFrame] = {}
        self.models: dict[str, dict[str, Any]] = {}
        self.current = "read"
        self.run = None  # the RunData, once read
        self.meta: dict[str, Any] = {}
        self.digest = ""
        self.names: tuple[str, ...] = ()
        self.frame: pd.DataFrame | None = None
        self.upstream = Upstream()  # the stages' typed hand-offs

    def hand_on(self, name: str, scalars: dict[str, Any], models: Mapping[str, Any]) -> None:
        """Stage ``name``'s results: its typed hand-off for later stages, its declared
        verdict columns, its scalars for the group stages."""
        spec = REGISTRY[name]
        if spec.handoff is not None:
            kind = spec.handoff
            self.upstream.put(kind, lambda: kind.from_outputs(scalars, models))
        fields = self.outcome.verdict_fields
        fields.update({c: scalars[c] for c in spec.verdict if c in scalars})
        self.outcome.stage_scalars[name] = scalars

    def read(self) -> None:
        self.run = read_run(self.ref, nan_policy(self.cfg))
        self.outcome.notes += self.run.notes

    def reuse(self, i: int, key: str, path: Path, info: dict[str, Any], report: bool) -> None:
        name = self.names[i]
        self.current = name
        scalars = info.get("scalars", {})
        self.hand_on(name, scalars, SavedModels(info.get("objects"), self.run_dir))
        if report and self.run is None:
            self.outcome.notes += info.get("notes", [])
        self.frame = None
        self.outcome.last_artifact, self.outcome.last_key = path, key

    def compute(self, i: int, key: str, path: Path | None, cfg_dict: dict) -> Produced:
        name = self.names[i]
        self.current = name
        spec, stage_cfg = REGISTRY[name], self.cfg.stage_config(name)
        frame = self.frame
        if frame is None:
            if i == 0:
                if self.run is None:
                    self.read()
                frame = self.run.frame
            else:
                frame, _ = read_artifact(self.run_dir / artifact_name(i, self.names[i - 1]))
        result = spec.run(frame, self.meta, stage_cfg, self.upstream)
        stage_scalars = dict(result.scalars)
        first_read = i == 0 and self.run is not None
        if first_read:
            stage_scalars["sampling"] = self.run.sampling
        notes = (self.run.notes if first_read else []) + result.notes
        self.outcome.notes += result.notes
        saved = save_objects(result.models, path) if path is not None else {}
        if self.keep:
            self.frames[name], self.models[name] = result.frame, dict(result.models)
        info = {
            **base_info(key, stage_scalars, notes, cfg_dict),
            "stage": name,
            "run": self.meta,
            "input_hash": self.digest,
            "input_files": [
                str(p.resolve()) for p in (self.ref.data_path, self.ref.sidecar_path) if p
            ],
            "objects": saved,
        }
        self.hand_on(name, stage_scalars, result.models)
        self.frame = result.frame
        self.outcome.last_artifact, self.outcome.last_key = path, key
        meta, out_frame = self.meta, result.frame
        figures = Figures(
            lambda: run_figures(name, out_frame, stage_scalars, meta), self.run_dir, name, name
        )
        return Produced(result.frame, info, [figures])

    def redraw(self, name: str, path: Path, info: dict[str, Any]) -> Figures:
        """The figures of an up-to-date stage, drawn from its artifact (no stage runs)."""

        def draw() -> dict[str, Any]:
            frame, stored = read_artifact(path)
            return run_figures(name, frame, stored.get("scalars", {}), stored.get("run", {}))

        return Figures(draw, self.run_dir, name, name)


def _prepare(
    work: _RunWork,
    out_dir: Path | None,
    from_stage: str | None,
    to_stage: str | None,
    force: bool,
) -> tuple[list[Step], int]:
    """The run's test type, metadata and input hash (from an earlier ingest of the same
    input, else by reading it), and its steps up to ``--to``; also the stop position."""
    ref, cfg, outcome = work.ref, work.cfg, work.outcome
    if work.run is None:
        digest = input_hash(ref)
        test_type, meta = known_test_type(ref, out_dir, digest) if out_dir else (None, None)
        if test_type is None or force:
            work.read()
    if work.run is not None:
        meta, test_type, digest = work.run.meta, work.run.meta["test_type"], work.run.input_hash
    outcome.test_type, outcome.meta = test_type, meta
    work.meta, work.digest = meta, digest
    all_names = tuple(getattr(cfg.pipeline, test_type))
    work.names = names = run_level(all_names)
    start, stop = stage_range(all_names, from_stage, to_stage)
    stop, start = min(stop, len(names)), min(start, len(names))
    chain: list[tuple[str, dict]] = []
    steps = []
    for i, name in enumerate(names[:stop]):
        cfg_dict = as_dict(cfg.stage_config(name))
        chain.append((name, cfg_dict))
        key = stage_key(digest, chain)
        path = work.run_dir / artifact_name(i + 1, name) if work.run_dir is not None else None
        steps.append(
            Step(
                names=(name,),
                key=key,
                path=path,
                compute=lambda i=i, key=key, path=path, c=cfg_dict: work.compute(i, key, path, c),
                reuse=lambda info, i=i, key=key, path=path: work.reuse(
                    i, key, path, info, report=i >= start
                ),
                required=i < start,
                redraw=lambda info, name=name, path=path: [work.redraw(name, path, info)],
                explain=lambda info, key=key, c=cfg_dict: stale_reason(info, key, digest, c),
            )
        )
    return steps, stop


def _run(work: _RunWork, steps: list[Step], stop: int, force: bool, progress: ProgressFn) -> None:
    """The stage loop over ``steps``, then the run's verdict row."""
    ref, cfg, outcome = work.ref, work.cfg, work.outcome

    def status(stage: str, what: str) -> None:
        outcome.stages.append((stage, what))
        progress(ref.stem, stage, what)

    run_steps(
        steps,
        force=force,
        plots=cfg.report.plots and work.run_dir is not None,
        dpi=cfg.report.dpi,
        status=status,
        figure_failed=outcome.notes.append,
    )
    outcome.complete = stop == len(work.names)
    outcome.scalars = {k: v for s in outcome.stage_scalars.values() for k, v in s.items()}
    outcome.row = verdict_row(
        ref.stem, outcome.test_type, "ok", "", outcome.verdict_fields, outcome.meta
    )


def process_run(
    ref: RunRef,
    cfg: Config,
    out_dir: Path,
    from_stage: str | None = None,
    to_stage: str | None = None,
    force: bool = False,
    progress: ProgressFn | None = None,
) -> RunOutcome:
    """Run the configured run-level stages over one run; never raises for bad input."""
    ref = with_source(ref, cfg.source)  # a reference rebuilt from a row file has none
    outcome = RunOutcome(ref.stem, ref.label, "", "ok")
    note = progress or (lambda *_: None)
    work = _RunWork(ref, cfg, out_dir, outcome)
    try:
        steps, stop = _prepare(work, out_dir, from_stage, to_stage, force)
        _run(work, steps, stop, force, note)
    except Exception as exc:  # bad input or a bug: the run's error, the batch goes on
        failure = classify_failure(exc, ref.label, work.current, str(ref.stem))
        outcome.status, outcome.error, outcome.error_kind = "error", failure.message, failure.kind
        outcome.detail = failure.detail
        outcome.row = verdict_row(
            ref.stem, outcome.test_type, "error", outcome.error, meta=outcome.meta
        )
        note(ref.stem, work.current, "error")
    note(ref.stem, "", "done")
    return outcome


def plan_run(
    ref: RunRef,
    cfg: Config,
    out_dir: Path,
    from_stage: str | None = None,
    to_stage: str | None = None,
    force: bool = False,
) -> tuple[list[tuple[str, str, str]], RunOutcome]:
    """What :func:`process_run` would do to each stage, writing nothing:
    ``(stage, run | skip | reuse, reason)`` (:func:`~rollpipe.pipeline.cache.stale_reason`),
    and the outcome the run would have for its groups (metadata, test type, its last
    stage's key, whether every run-level stage is in the list). Raises what reading the
    run raises (a run never ingested is read)."""
    work = _RunWork(ref, cfg, out_dir, RunOutcome(ref.stem, ref.label, "", "ok"))
    steps, stop = _prepare(work, out_dir, from_stage, to_stage, force)
    if steps:
        work.outcome.last_key = steps[-1].key
    work.outcome.complete = stop == len(work.names)
    return plan_steps(steps, force=force), work.outcome


def analyze_frame(
    frame: pd.DataFrame,
    meta: dict[str, Any],
    cfg: Config,
    to_stage: str | None = None,
    sampling: dict[str, Any] | None = None,
    notes: list[str] | None = None,
) -> _RunWork:
    """The run-level stages over a run in memory (``frame`` and ``meta`` as
    :func:`~rollpipe.io.runfile.read_run` gives them), through the same steps and loop
    as :func:`process_run`, nothing written; raises what a stage raises. The returned
    work holds ``frames``, ``models`` and ``outcome`` (scalars by stage, verdict row)."""
    ref = RunRef(str(meta["run_id"]), None, None)
    outcome = RunOutcome(ref.stem, ref.label, "", "ok")
    work = _RunWork(ref, cfg, None, outcome, keep=True)
    work.run = Run(ref, frame, dict(meta), "in memory", dict(sampling or {}), list(notes or []))
    outcome.notes += work.run.notes
    steps, stop = _prepare(work, None, None, to_stage, True)
    _run(work, steps, stop, True, lambda *_: None)
    return work
