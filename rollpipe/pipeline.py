"""The one place that reads runs, calls stages in the configured order, writes artifacts.

Data flow per run: run file -> :func:`read_run` -> ingest frame -> each stage adds
columns and scalars -> ``<out>/<run_id>/NN_<stage>.parquet`` -> a verdict row. An
artifact whose stored key (input hash, package version, configs of the stage and
all before it) matches is "up to date" and is not recomputed.
"""

from __future__ import annotations

import contextlib
import importlib
import multiprocessing
import os
import traceback
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from rollpipe._version import __version__
from rollpipe.config import Config, as_dict
from rollpipe.errors import ConfigError, RollpipeError, RunDataError, one_line
from rollpipe.io.artifacts import (
    artifact_name,
    read_artifact,
    read_artifact_info,
    stage_key,
    write_artifact,
)
from rollpipe.io.figures import save_figures
from rollpipe.io.runfile import NanPolicy, RunRef, discover_runs, input_hash, read_run
from rollpipe.pipeline_groups import GroupOutcome, process_groups
from rollpipe.plots import run_figures
from rollpipe.report import write_report
from rollpipe.stages import REGISTRY
from rollpipe.verdicts import verdict_row, write_verdicts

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
    scalars: dict[str, Any] = field(default_factory=dict)
    last_artifact: Path | None = None
    last_key: str = ""
    complete: bool = False  # every run-level stage of its list ran or is up to date


@dataclass
class PipelineReport:
    """The outcome of a batch."""

    outcomes: list[RunOutcome]
    out_dir: Path
    verdict_paths: tuple[Path, Path] | None = None
    report_path: Path | None = None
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


def _nan_policy(cfg: Config) -> NanPolicy:
    ingest = cfg.stage_config("ingest")
    return NanPolicy(ingest.max_gap_samples, ingest.max_missing_fraction)


def _stage_range(
    names: tuple[str, ...], from_stage: str | None, to_stage: str | None
) -> tuple[int, int]:
    start = (
        names.index(from_stage)
        if from_stage in names
        else (0 if from_stage is None else len(names))
    )
    stop = names.index(to_stage) + 1 if to_stage in names else len(names)
    return start, stop


def _known_test_type(
    ref: RunRef, out_dir: Path, digest: str | None
) -> tuple[str | None, dict | None]:
    """The test type and metadata recorded by a previous ingest of the same input."""
    if digest is None:
        return None, None
    info = read_artifact_info(out_dir / ref.stem / artifact_name(1, "ingest"))
    if info and info.get("input_hash") == digest:
        run_meta = info.get("run") or {}
        return run_meta.get("test_type"), run_meta
    return None, None


def _save_objects(objects: dict[str, Any], stem: Path) -> dict[str, dict[str, str]]:
    """Save fitted objects (``.save(path)``) beside an artifact; return where and what."""
    saved = {}
    for key, obj in objects.items():
        if obj is None or not hasattr(obj, "save"):
            continue
        path = stem.with_name(f"{stem.stem}.{key.lstrip('_')}.npz")
        obj.save(path)
        cls = type(obj)
        saved[key] = {"path": path.name, "class": f"{cls.__module__}:{cls.__qualname__}"}
    return saved


def _load_objects(saved: dict[str, dict[str, str]], run_dir: Path) -> dict[str, Any]:
    """Load the objects :func:`_save_objects` recorded in an artifact's metadata."""
    out = {}
    for key, entry in (saved or {}).items():
        module, _, qualname = entry["class"].partition(":")
        cls = getattr(importlib.import_module(module), qualname)
        out[key] = cls.load(run_dir / entry["path"])
    return out


def run_level(names: tuple[str, ...]) -> tuple[str, ...]:
    """The run-level prefix of a stage list (group-level stages follow it)."""
    return tuple(n for n in names if REGISTRY[n].level == "run")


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
    outcome = RunOutcome(ref.stem, ref.label, "", "ok")
    note = progress or (lambda *_: None)
    current = "read"
    try:
        digest = input_hash(ref)
        test_type, meta = _known_test_type(ref, out_dir, digest)
        run = None
        if test_type is None or force:
            run = read_run(ref, _nan_policy(cfg))
            meta, test_type, digest = run.meta, run.meta["test_type"], run.input_hash
            outcome.notes += run.notes
        outcome.test_type = test_type
        outcome.meta = meta
        all_names = tuple(getattr(cfg.pipeline, test_type))
        names = run_level(all_names)
        start, stop = _stage_range(all_names, from_stage, to_stage)
        stop = min(stop, len(names))
        start = min(start, len(names))
        run_dir = out_dir / ref.stem
        chain: list[tuple[str, dict]] = []
        scalars: dict[str, Any] = {}
        upstream: dict[str, dict] = {}
        saved: dict[str, dict] = {}  # objects saved by each stage (fitted models)
        frame: pd.DataFrame | None = None
        for i, name in enumerate(names):
            current = name
            spec = REGISTRY[name]
            stage_cfg = cfg.stage_config(name)
            cfg_dict = as_dict(stage_cfg)
            chain.append((name, cfg_dict))
            key = stage_key(digest, chain)
            path = run_dir / artifact_name(i + 1, name)
            if i >= stop:
                break
            info = read_artifact_info(path) if path.exists() else None
            fresh = info is not None and info.get("stage_key") == key
            if i < start or (fresh and not force):
                if info is None:
                    raise RunDataError(
                        f"{path}: artifact: expected an earlier run's output for --from, found none"
                    )
                upstream[name] = info.get("scalars", {})
                saved[name] = info.get("objects", {})
                if i >= start and run is None:
                    outcome.notes += info.get("notes", [])
                scalars.update(upstream[name])
                frame = None
                outcome.last_artifact, outcome.last_key = path, key
                if i >= start:
                    outcome.stages.append((name, "up to date"))
                    note(ref.stem, name, "up to date")
                continue
            if frame is None:
                if i == 0:
                    if run is None:
                        run = read_run(ref, _nan_policy(cfg))
                        outcome.notes += run.notes
                    frame = run.frame
                else:
                    frame, _ = read_artifact(run_dir / artifact_name(i, names[i - 1]))
            for prev, entry in saved.items():  # fitted objects of skipped stages
                if entry and not any(k in upstream[prev] for k in entry):
                    upstream[prev] = {**upstream[prev], **_load_objects(entry, run_dir)}
            result = spec.run(frame, meta, stage_cfg, upstream)
            objects = {k: v for k, v in result.scalars.items() if k.startswith("_")}
            stage_scalars = {k: v for k, v in result.scalars.items() if not k.startswith("_")}
            if i == 0 and run is not None:
                stage_scalars["sampling"] = run.sampling
            notes = (run.notes if (i == 0 and run is not None) else []) + result.notes
            outcome.notes += result.notes
            saved[name] = _save_objects(objects, path)
            write_artifact(
                path,
                result.frame,
                {
                    "stage": name,
                    "run": meta,
                    "config": cfg_dict,
                    "version": __version__,
                    "input_hash": digest,
                    "input_files": [
                        str(p.resolve()) for p in (ref.data_path, ref.sidecar_path) if p
                    ],
                    "stage_key": key,
                    "scalars": stage_scalars,
                    "objects": saved[name],
                    "notes": notes,
                },
            )
            upstream[name] = {**stage_scalars, **objects}
            scalars.update(stage_scalars)
            frame = result.frame
            outcome.last_artifact, outcome.last_key = path, key
            if cfg.report.plots:
                try:
                    figures = run_figures(name, frame, stage_scalars, meta)
                    save_figures(figures, run_dir, name, cfg.report.dpi)
                except Exception as exc:  # a figure must not cost the run its results
                    outcome.notes.append(
                        f"plot of stage '{name}' failed: {type(exc).__name__}: {one_line(exc)}"
                    )
            outcome.stages.append((name, "ran"))
            note(ref.stem, name, "ran")
        outcome.complete = stop == len(names)
        outcome.scalars = scalars
        outcome.row = verdict_row(ref.stem, test_type, "ok", "", scalars, meta)
    except RollpipeError as exc:
        msg = one_line(exc)
        if ref.label not in msg and str(ref.stem) not in msg.split(":")[0]:
            msg = f"{ref.label}: {msg}"
        outcome.status, outcome.error, outcome.error_kind = "error", msg, "input"
    except Exception as exc:  # an internal failure must not stop the batch
        outcome.status, outcome.error_kind = "error", "internal"
        outcome.error = (
            f"{ref.label}: internal error in stage '{current}': "
            f"{type(exc).__name__}: {one_line(exc)}"
        )
        outcome.detail = traceback.format_exc()
    if outcome.status == "error":
        outcome.row = verdict_row(ref.stem, outcome.test_type, "error", outcome.error)
        note(ref.stem, current, "error")
    note(ref.stem, "", "done")
    return outcome


def find_runs(cfg: Config, runs: list[str] | None = None) -> list[RunRef]:
    """The runs of ``--runs`` globs, else of the config's; none at all is an error."""
    patterns = list(runs) if runs else cfg.run_patterns()
    refs = discover_runs(patterns)
    if not refs:
        where = "--runs" if runs else "config.runs"
        raise ConfigError(
            f"{where}: expected run files (<run_id>.csv|.parquet + .yaml), found none matching "
            + ", ".join(patterns)
        )
    return refs


def run_pipeline(
    cfg: Config,
    runs: list[str] | None = None,
    out_dir: str | os.PathLike | None = None,
    from_stage: str | None = None,
    to_stage: str | None = None,
    force: bool = False,
    jobs: int | None = None,
    progress: ProgressFn | None = None,
    on_start: Callable[[list[RunRef]], None] | None = None,
) -> PipelineReport:
    """Process every run matched by ``runs`` (else the config's globs); write verdicts."""
    refs = find_runs(cfg, runs)
    out = Path(out_dir) if out_dir is not None else _config_path(cfg, cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    if on_start:
        on_start(refs)
    jobs = jobs or cfg.jobs
    outcomes: list[RunOutcome] = []
    if jobs <= 1 or len(refs) <= 1:
        for ref in refs:
            outcomes.append(process_run(ref, cfg, out, from_stage, to_stage, force, progress))
    else:
        # one BLAS thread per worker process: N processes x N threads thrash 2 cores
        with (
            _single_threaded_children(),
            ProcessPoolExecutor(
                max_workers=jobs, mp_context=multiprocessing.get_context("spawn")
            ) as pool,
        ):
            futures = [
                pool.submit(process_run, ref, cfg, out, from_stage, to_stage, force) for ref in refs
            ]
            for future in as_completed(futures):
                outcome = future.result()
                if progress:
                    for stage, status in outcome.stages:
                        progress(outcome.run_id, stage, status)
                    progress(outcome.run_id, "", "done")
                outcomes.append(outcome)
    outcomes.sort(key=lambda o: o.run_id)
    # a --runs subset: runs processed earlier into this folder still belong to their
    # series / campaign; bring them back (up to date, from their artifacts) so a group
    # is not refitted on part of its members
    earlier = _earlier_runs(out, {o.run_id for o in outcomes}) if runs else []
    others = [process_run(ref, cfg, out, None, to_stage, False) for ref in earlier]
    others = [o for o in others if o.status == "ok" and o.complete]
    groups = process_groups(cfg, outcomes + others, out, from_stage, to_stage, force, progress)
    report = PipelineReport(outcomes, out, groups=groups)
    if refs:
        rows = [o.row for o in outcomes + others]
        report.verdict_paths = write_verdicts(rows, out, keep_others=bool(runs))
        report.report_path = write_report(outcomes, out, groups)
    return report


def _earlier_runs(out_dir: Path, exclude: set[str]) -> list[RunRef]:
    """Runs with artifacts in ``out_dir`` whose input files still exist (not ``exclude``)."""
    refs = []
    for first in sorted(out_dir.glob(f"*/{artifact_name(1, 'ingest')}")):
        stem = first.parent.name
        if stem in exclude:
            continue
        info = read_artifact_info(first) or {}
        files = [Path(f) for f in info.get("input_files", [])]
        if files and all(f.exists() for f in files):
            data = next((f for f in files if f.suffix.lower() in (".csv", ".parquet")), None)
            side = next((f for f in files if f.suffix.lower() in (".yaml", ".yml")), None)
            if data is not None and data.stem == stem:
                refs.append(RunRef(stem, data, side))
    return refs


@contextlib.contextmanager
def _single_threaded_children():
    """Environment for spawned workers: BLAS / OpenMP pools of one thread."""
    names = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
    saved = {n: os.environ.get(n) for n in names}
    os.environ.update({n: "1" for n in names})
    try:
        yield
    finally:
        for n, v in saved.items():
            if v is None:
                os.environ.pop(n, None)
            else:
                os.environ[n] = v


def _config_path(cfg: Config, value: str) -> Path:
    path = Path(value)
    return path if path.is_absolute() else cfg.base_dir / path
