"""A batch: every run (in worker processes with ``--jobs``), then groups, verdicts, report."""

from __future__ import annotations

import contextlib
import multiprocessing
import os
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from rollpipe.config import Config
from rollpipe.errors import ConfigError
from rollpipe.io.artifacts import artifact_name, read_artifact_info
from rollpipe.io.runfile import RunRef, discover_runs
from rollpipe.pipeline.groups import process_groups
from rollpipe.pipeline.outcomes import PipelineReport, ProgressFn, RunOutcome
from rollpipe.pipeline.runs import process_run
from rollpipe.report import write_report
from rollpipe.verdicts import write_verdicts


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
