"""A batch: every run (in worker processes with ``--jobs``), then groups, verdicts, report.

As each run ends its verdict-row file (:mod:`~rollpipe.pipeline.rowfiles`) is written
and the verdict table rewritten (both atomically), so an interrupted batch leaves a
valid table of what finished. A worker that dies is survived
(:mod:`~rollpipe.pipeline.pool`), on the local pool or a Dask cluster
(:mod:`~rollpipe.pipeline.dask_pool`, ``executor="dask"``: the runs and the groups). The end of a batch (groups, verdicts, report) runs
under a lock on ``<out>/.rollpipe.lock`` and merges the row files of every run in the
folder, so several batches writing into one folder (shards of a campaign) lose no
row: the last to finish writes the whole table and report.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable
from pathlib import Path

from rollpipe.config import Config
from rollpipe.errors import ConfigError
from rollpipe.io.artifacts import artifact_name, read_artifact_info
from rollpipe.io.lock import file_lock
from rollpipe.io.metadata import TEST_TYPES
from rollpipe.io.runfile import DATA_SUFFIXES, RunRef, discover_runs, input_hash, with_source
from rollpipe.pipeline.cache import known_test_type
from rollpipe.pipeline.executor import Executor
from rollpipe.pipeline.groups import process_groups
from rollpipe.pipeline.outcomes import PipelineReport, ProgressFn, RunOutcome
from rollpipe.pipeline.pool import LocalPool
from rollpipe.pipeline.rowfiles import read_row_files, write_row_file
from rollpipe.pipeline.runs import final_key, process_run
from rollpipe.pipeline.site import write_html_report
from rollpipe.report import write_report
from rollpipe.verdicts import verdict_row, write_verdicts

#: what every batch writing into one output folder locks while it merges
LOCK_FILE = ".rollpipe.lock"


def find_runs(cfg: Config, runs: list[str] | None = None) -> list[RunRef]:
    """The runs of ``--runs`` globs, else of the config's; none at all is an error."""
    patterns = list(runs) if runs else cfg.run_patterns()
    refs = discover_runs(patterns, source=cfg.source)
    if not refs:
        where = "--runs" if runs else "config.runs"
        raise ConfigError(
            f"{where}: expected run files (<run_id>.csv|.parquet|.mat + .yaml or a run log), found none matching "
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
    worker: Callable[..., RunOutcome] = process_run,
    executor: str = "local",
    scheduler: str | None = None,
    run_timeout_s: float | None = None,
) -> PipelineReport:
    """Process every run matched by ``runs`` (else the config's globs); write verdicts.

    ``worker`` is the per-run function, called as ``worker(ref, cfg=, out_dir=,
    from_stage=, to_stage=, force=)`` (and ``progress=`` without workers); it must be
    module-level, so spawned workers can load it (the tests inject one that kills its
    worker). ``executor``: ``local`` (this process with ``jobs`` 1, else a pool of
    ``jobs`` processes) or ``dask`` (the runs and the groups on the Dask scheduler at
    ``scheduler``, else on a ``LocalCluster`` of ``jobs`` workers). ``run_timeout_s``
    (else the config's ``run_timeout_s``): a run's wall-clock limit on the local pool,
    which then runs even one job in a worker process (a hung run is killed, retried
    once, then given an error row).
    """
    if executor not in EXECUTORS:
        raise ConfigError(f"--executor: expected one of {', '.join(EXECUTORS)}, got {executor!r}")
    if scheduler is not None and executor != "dask":
        raise ConfigError(f"--scheduler: expected --executor dask with it, got {executor!r}")
    refs = find_runs(cfg, runs)
    out = output_dir(cfg, out_dir)
    out.mkdir(parents=True, exist_ok=True)
    jobs = jobs or cfg.jobs
    timeout = run_timeout_s if run_timeout_s is not None else cfg.run_timeout_s
    if timeout is not None and executor == "dask":
        raise ConfigError("run_timeout_s: expected --executor local with it (dask: not supported)")
    pool = open_executor(executor, jobs, scheduler, len(refs), timeout)
    try:
        if on_start:
            on_start(refs)
        return _run_batch(
            cfg, refs, out, bool(runs), from_stage, to_stage, force, progress, worker, pool
        )
    finally:
        if pool is not None:
            pool.close()


#: the ``--executor`` choices
EXECUTORS = ("local", "dask")


def open_executor(
    kind: str,
    jobs: int,
    scheduler: str | None = None,
    n_runs: int = 2,
    timeout_s: float | None = None,
) -> Executor | None:
    """The executor of a batch: ``None`` (this process: ``local`` with one job or one
    run and no timeout), the local pool, or Dask (imported here, only when chosen)."""
    if kind == "dask":
        from rollpipe.pipeline.dask_pool import DaskExecutor

        return DaskExecutor(scheduler, jobs)
    if timeout_s is not None:  # only a worker process can be killed when it hangs
        return LocalPool(max(1, min(jobs, n_runs)), timeout_s)
    return LocalPool(jobs) if jobs > 1 and n_runs > 1 else None


def _run_batch(cfg, refs, out, subset, from_stage, to_stage, force, progress, worker, pool):  # noqa: ANN001, ANN202
    outcomes: list[RunOutcome] = []

    def finished(ref: RunRef, outcome: RunOutcome) -> None:
        write_row_file(outcome, ref, out, input_hash(ref))
        outcomes.append(outcome)
        with file_lock(out / LOCK_FILE):
            write_verdicts([o.row for o in outcomes], out, keep_others=True)

    call = functools.partial(
        worker, cfg=cfg, out_dir=out, from_stage=from_stage, to_stage=to_stage, force=force
    )
    if pool is None:
        for ref in refs:
            finished(ref, call(ref, progress=progress))
    else:

        def done(ref: RunRef, outcome: RunOutcome) -> None:
            if progress:
                for stage, status in outcome.stages:
                    progress(outcome.run_id, stage, status)
                progress(outcome.run_id, "", "done")
            finished(ref, outcome)

        def lost(ref: RunRef, why: str) -> None:
            outcome = lost_run(ref, out, why)
            if progress:
                progress(outcome.run_id, "", "error")
                progress(outcome.run_id, "", "done")
            finished(ref, outcome)

        pool.map(call, refs, done, lost)
    # the group stages on the batch's workers too: Dask's, or a local pool of as many
    # (without the runs' time limit: a group may rightly take longer than one run)
    if pool is not None and pool.name == "dask":
        groups_on = pool
    elif pool is not None and getattr(pool, "jobs", 1) > 1:
        groups_on = LocalPool(pool.jobs)
    else:
        groups_on = None
    return finish_batch(
        cfg,
        outcomes,
        out,
        subset,
        from_stage,
        to_stage,
        force,
        progress,
        keep_others=subset,
        executor=groups_on,
    )


def run_one(
    cfg: Config,
    run_file: str | os.PathLike,
    out_dir: str | os.PathLike | None = None,
    force: bool = False,
) -> RunOutcome:
    """One run's run-level stages and its row file ``<out>/verdict_rows/<run_id>.json``.

    What a Makefile rule or one task of a cluster scheduler's array job calls; a
    later :func:`merge_outputs` makes the table, the groups and the report.
    """
    refs = discover_runs([str(run_file)], source=cfg.source)
    if len(refs) != 1:
        raise ConfigError(f"{run_file}: expected one run's data file or sidecar, found {len(refs)}")
    out = output_dir(cfg, out_dir)
    outcome = process_run(refs[0], cfg, out, force=force)
    write_row_file(outcome, refs[0], out, input_hash(refs[0]))
    return outcome


def merge_outputs(
    cfg: Config,
    out_dir: str | os.PathLike | None = None,
    progress: ProgressFn | None = None,
    jobs: int = 1,
) -> PipelineReport:
    """The end of a batch made of row files (``run_one``): every run of ``out`` with
    one, the group stages, ``verdicts.parquet`` / ``.csv`` and ``report.md``.

    ``jobs`` > 1: the group stages (and their figures) run on a local pool of that many
    workers (:class:`~rollpipe.pipeline.pool.LocalPool`), the same results as one after
    the other here; a group whose worker died twice is an error."""
    out = output_dir(cfg, out_dir)
    if not out.is_dir():
        raise ConfigError(f"{out}: no such output folder (run `rollpipe run-one` first)")
    with file_lock(out / LOCK_FILE):
        outcomes = other_runs(cfg, out, set())
    if not outcomes:
        raise ConfigError(
            f"{out}: expected verdict-row files verdict_rows/<run_id>.json, found none"
        )
    pool = LocalPool(jobs) if jobs > 1 else None
    return finish_batch(cfg, outcomes, out, False, progress=progress, executor=pool)


def lost_run(ref: RunRef, out_dir: Path, why: str) -> RunOutcome:
    """The error outcome of a run whose worker process died (``why``: how, one line)."""
    test_type, meta = known_test_type(ref, out_dir, input_hash(ref))
    hint = " (out of memory, or a crash in a native library?)" if "died" in why else ""
    message = f"{ref.label}: internal error: {why}{hint}"
    outcome = RunOutcome(ref.stem, ref.label, test_type or "", "error", message, "internal")
    outcome.meta = meta or {}
    outcome.row = verdict_row(ref.stem, outcome.test_type, "error", message, meta=outcome.meta)
    return outcome


def finish_batch(
    cfg: Config,
    outcomes: list[RunOutcome],
    out: Path,
    include_others: bool,
    from_stage: str | None = None,
    to_stage: str | None = None,
    force: bool = False,
    progress: ProgressFn | None = None,
    keep_others: bool = False,
    executor: Executor | None = None,
) -> PipelineReport:
    """Under the folder's lock: the group stages, the verdict table and the report over
    ``outcomes`` and (``include_others``) the other finished runs of ``out``.

    ``keep_others``: the table keeps rows of runs it does not otherwise hold (a
    ``--runs`` batch); else it is exactly these runs. The batch's exit code is that of
    ``outcomes``; the report lists every run. With an ``executor``, the group stages
    run on its workers.
    """
    outcomes = sorted(outcomes, key=lambda o: o.run_id)
    with file_lock(out / LOCK_FILE):
        # runs processed earlier (or by another process) into this folder still belong
        # to their series / campaign: bring them back from their row files (or, when
        # out of date, from their artifacts) so a group is not refitted on part of it
        mine = {o.run_id for o in outcomes}
        others = other_runs(cfg, out, mine, to_stage) if include_others else []
        everyone = sorted(outcomes + others, key=lambda o: o.run_id)
        groups = process_groups(cfg, everyone, out, from_stage, to_stage, force, progress, executor)
        report = PipelineReport(outcomes, out, groups=groups)
        rows = [o.row for o in everyone]
        report.verdict_paths = write_verdicts(rows, out, keep_others=keep_others)
        report.report_path = write_report(everyone, out, groups)
        report.html_path = write_html_report(
            out,
            {t: tuple(getattr(cfg.pipeline, t)) for t in TEST_TYPES},
            plots=cfg.report.plots,
            dpi=cfg.report.dpi,
        )
    return report


def other_runs(
    cfg: Config, out: Path, exclude: set[str], to_stage: str | None = None
) -> list[RunOutcome]:
    """The finished runs of ``out`` not in ``exclude``, as outcomes.

    From their row files where up to date (the input unchanged and, for a run that
    was ok, the last stage's key that of the current config); otherwise brought up to
    date from their artifacts. A folder without row files (made before them): the runs
    with an ingest artifact whose input files still exist.
    """
    records = read_row_files(out)
    if not records:
        earlier = _earlier_runs(out, exclude)
        others = [process_run(ref, cfg, out, None, to_stage, False) for ref in earlier]
        return [o for o in others if o.status == "ok" and o.complete]
    others = []
    for rec in records:
        o, ref = rec.outcome, with_source(rec.ref, cfg.source)
        if o.run_id in exclude or ref.data_path is None or not ref.data_path.exists():
            continue
        if o.status == "error" and input_hash(ref) == rec.input_hash:
            others.append(o)
        elif o.status == "ok" and o.complete and o.last_key == final_key(ref, cfg, o.test_type):
            others.append(o)
        else:
            fresh = process_run(ref, cfg, out, None, to_stage, False)
            write_row_file(fresh, ref, out, input_hash(ref))
            others.append(fresh)
    return others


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
            data = next((f for f in files if f.suffix.lower() in DATA_SUFFIXES), None)
            side = next((f for f in files if f.suffix.lower() in (".yaml", ".yml")), None)
            if data is not None and data.stem == stem:
                refs.append(RunRef(stem, data, side))
    return refs


def output_dir(cfg: Config, out_dir: str | os.PathLike | None) -> Path:
    """``--out`` if given, else the config's ``out`` (relative to the config's folder)."""
    if out_dir is not None:
        return Path(out_dir)
    path = Path(cfg.out)
    return path if path.is_absolute() else cfg.base_dir / path
