"""Thin typer commands over the pipeline; no science here."""

from __future__ import annotations

import sys
import traceback
from pathlib import Path
from typing import Annotated

import typer

from rollpipe._version import __version__
from rollpipe.errors import RollpipeError, one_line

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="rollpipe: free-to-roll and forced-oscillation wind-tunnel runs -> models, derivatives, verdicts.",
)
STATE = {"debug": False}


def _fail(exc: BaseException) -> None:
    """Print one line (traceback with --debug) and exit 2 for bad input, 1 otherwise."""
    if STATE["debug"]:
        traceback.print_exception(exc)
    if isinstance(exc, RollpipeError):
        typer.echo(f"error: {one_line(exc)}", err=True)
        raise typer.Exit(2)
    typer.echo(f"internal error: {type(exc).__name__}: {one_line(exc)}", err=True)
    raise typer.Exit(1)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"rollpipe {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Show the version.")
    ] = False,
) -> None:
    """rollpipe command line."""


def _interactive() -> bool:
    return sys.stderr.isatty()


@app.command()
def run(
    config: Annotated[Path, typer.Argument(help="YAML config (see configs/example.yaml).")],
    runs: Annotated[
        list[str] | None,
        typer.Option("--runs", help="Glob of run files (overrides the config's runs)."),
    ] = None,
    out: Annotated[
        Path | None, typer.Option("--out", help="Output folder (overrides the config's out).")
    ] = None,
    from_stage: Annotated[
        str | None,
        typer.Option("--from", help="First stage to run (earlier artifacts must exist)."),
    ] = None,
    to_stage: Annotated[str | None, typer.Option("--to", help="Last stage to run.")] = None,
    force: Annotated[
        bool, typer.Option("--force", help="Recompute stages even if up to date.")
    ] = False,
    jobs: Annotated[
        int | None, typer.Option("--jobs", "-j", min=1, help="Runs processed in parallel.")
    ] = None,
    dry_run: Annotated[
        bool,
        typer.Option(
            "--dry-run", help="List per run and stage what would run and why; write nothing."
        ),
    ] = False,
    executor: Annotated[
        str,
        typer.Option(
            "--executor",
            help="local (a process pool of --jobs workers) or dask (a cluster: --scheduler, "
            "else a LocalCluster of --jobs workers; needs rollpipe[dask]).",
        ),
    ] = "local",
    scheduler: Annotated[
        str | None,
        typer.Option("--scheduler", help="Dask scheduler address (tcp://HOST:8786)."),
    ] = None,
    run_timeout: Annotated[
        float | None,
        typer.Option(
            "--run-timeout",
            min=0.001,
            help="A run's wall-clock limit [s] (config run_timeout_s; default none): a hung "
            "run's worker is killed, the run retried once, then given an error row.",
        ),
    ] = None,
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks.")] = False,
) -> None:
    """Run the configured stages over every run; write artifacts and the verdict table."""
    STATE["debug"] = debug
    from rollpipe.cli_output import ProgressView, print_plan, print_summary
    from rollpipe.config import load_config
    from rollpipe.pipeline import run_pipeline
    from rollpipe.stages import check_stage_name

    try:
        cfg = load_config(config)
        for flag, name in (("--from", from_stage), ("--to", to_stage)):
            if name is not None:
                check_stage_name(name, cfg, flag)
        if dry_run:
            from rollpipe.api import plan

            entries = plan(cfg, runs, out, from_stage=from_stage, to_stage=to_stage, force=force)
            code = print_plan(entries)
        else:
            with ProgressView(enabled=_interactive()) as view:
                report = run_pipeline(
                    cfg,
                    runs=runs,
                    out_dir=out,
                    from_stage=from_stage,
                    to_stage=to_stage,
                    force=force,
                    jobs=jobs,
                    progress=view.update,
                    on_start=view.start,
                    executor=executor,
                    scheduler=scheduler,
                    run_timeout_s=run_timeout,
                )
    except Exception as exc:
        _fail(exc)
    if dry_run:
        raise typer.Exit(code)
    for outcome in report.outcomes:
        if outcome.status == "error":
            typer.echo(f"error: {outcome.error}", err=True)
            if debug and outcome.detail:
                typer.echo(outcome.detail, err=True)
    print_summary(report)
    raise typer.Exit(report.exit_code)


@app.command("run-one")
def run_one_cmd(
    config: Annotated[Path, typer.Argument(help="YAML config (see configs/example.yaml).")],
    runfile: Annotated[Path, typer.Argument(help="The run's data file or sidecar.")],
    out: Annotated[
        Path | None, typer.Option("--out", help="Output folder (overrides the config's out).")
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="Recompute stages even if up to date.")
    ] = False,
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks.")] = False,
) -> None:
    """One run's stages and its verdict-row file <out>/verdict_rows/<run_id>.json (a Makefile
    rule's or an array-job task's command; `rollpipe merge` makes the table and report).

    Exits 0 once the row is written, also for a run whose row says error (the error is
    printed; `merge` exits 2 / 1 for it); 2 / 1 when no row could be written."""
    STATE["debug"] = debug
    from rollpipe.config import load_config
    from rollpipe.pipeline import run_one

    try:
        outcome = run_one(load_config(config), runfile, out, force=force)
    except Exception as exc:
        _fail(exc)
    if outcome.status == "error":
        typer.echo(f"error: {outcome.error}", err=True)
        if debug and outcome.detail:
            typer.echo(outcome.detail, err=True)
    else:
        typer.echo(f"{outcome.run_id}: ok, verdict {outcome.row.get('verdict') or '-'}")


@app.command()
def merge(
    config: Annotated[Path, typer.Argument(help="YAML config (see configs/example.yaml).")],
    out: Annotated[
        Path | None, typer.Option("--out", help="Output folder (overrides the config's out).")
    ] = None,
    jobs: Annotated[
        int,
        typer.Option(
            "--jobs",
            "-j",
            min=1,
            help="Worker processes for the group stages (make batch passes make's -j).",
        ),
    ] = 1,
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks.")] = False,
) -> None:
    """Merge the verdict-row files of <out> into verdicts.parquet/.csv, run the group
    stages and write report.md (the end of `make batch` or of an array job)."""
    STATE["debug"] = debug
    from rollpipe.cli_output import print_summary
    from rollpipe.config import load_config
    from rollpipe.pipeline import merge_outputs

    try:
        report = merge_outputs(load_config(config), out, jobs=jobs)
    except Exception as exc:
        _fail(exc)
    for outcome in report.outcomes:
        if outcome.status == "error":
            typer.echo(f"error: {outcome.error}", err=True)
    print_summary(report)
    raise typer.Exit(report.exit_code)


@app.command()
def serve(
    out: Annotated[Path, typer.Option("--out", help="Output folder of the make batch.")],
    watch_pid: Annotated[
        int | None,
        typer.Option("--watch-pid", help="Exit when this process ends (make: $$PPID in a recipe)."),
    ] = None,
    idle_timeout: Annotated[
        float,
        typer.Option("--idle-timeout", min=1.0, help="Exit after this many seconds idle [s]."),
    ] = 120.0,
    warm_config: Annotated[
        Path | None,
        typer.Option(
            "--warm-config",
            help="With --warm-run: the batch's config, to warm up with a real run.",
        ),
    ] = None,
    warm_run: Annotated[
        list[Path] | None,
        typer.Option(
            "--warm-run",
            help="A run file of the batch (repeatable): the server first runs one of each "
            "test type into a temporary folder, so no child pays a first run's costs "
            "(seconds: for a batch of many runs).",
        ),
    ] = None,
    workers: Annotated[
        int,
        typer.Option(
            "--workers",
            min=0,
            help="Long-lived workers that take the run-one requests in turn (make batch "
            "passes make's -j); 0: a forked child per request.",
        ),
    ] = 0,
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks.")] = False,
) -> None:
    """Start, in the background, the fork server of a single-machine `make -j N batch`:
    it imports rollpipe once, then hands each `run-one` of rollpipe/serve_client.py (the
    Makefile's recipes) to one of its --workers, or forks a child for it (and for a
    `merge`), at <out>/.rollpipe-serve.sock. A cluster's array job calls `rollpipe
    run-one` instead."""
    STATE["debug"] = debug
    from rollpipe.serve import start

    try:
        line = start(out, watch_pid, idle_timeout, warm_config, tuple(warm_run or ()), workers)
    except Exception as exc:
        _fail(exc)
    typer.echo(line)


@app.command()
def report(
    out: Annotated[Path, typer.Argument(help="Output folder of `rollpipe run`.")],
    config: Annotated[
        Path | None,
        typer.Option(
            "--config",
            help="Config whose stage lists decide which figures show (default: the stages "
            "each run's last batch ran) and whose report.dpi applies.",
        ),
    ] = None,
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks.")] = False,
) -> None:
    """Write the static HTML report of a whole output folder: OUT/index.html, a page per
    run, series and campaign (also written at the end of every `run` and `merge`)."""
    STATE["debug"] = debug
    from rollpipe.pipeline import write_html_report

    try:
        configured, plots, dpi = None, True, None
        if config is not None:
            from rollpipe.config import load_config
            from rollpipe.io.metadata import TEST_TYPES

            cfg = load_config(config)
            configured = {t: tuple(getattr(cfg.pipeline, t)) for t in TEST_TYPES}
            plots, dpi = cfg.report.plots, cfg.report.dpi
        if not out.is_dir():
            from rollpipe.errors import ConfigError

            raise ConfigError(f"{out}: expected an output folder of `rollpipe run`, found none")
        index = write_html_report(out, configured, plots=plots, dpi=dpi)
    except Exception as exc:
        _fail(exc)
    typer.echo(f"report: {index}")


@app.command()
def validate(
    config: Annotated[Path, typer.Argument(help="YAML config to check.")],
    runs: Annotated[
        list[str] | None, typer.Option("--runs", help="Glob of run files to check too.")
    ] = None,
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks.")] = False,
) -> None:
    """Check a config and every run file it names, without writing anything."""
    STATE["debug"] = debug
    from rollpipe.config import load_config
    from rollpipe.io.runfile import NanPolicy, read_run
    from rollpipe.pipeline import find_runs

    try:
        cfg = load_config(config)
        refs = find_runs(cfg, runs)
    except Exception as exc:
        _fail(exc)
    ingest = cfg.stage_config("ingest")
    policy = NanPolicy(ingest.max_gap_samples, ingest.max_missing_fraction)
    bad = 0
    for ref in refs:
        try:
            r = read_run(ref, policy)
            extra = f" ({'; '.join(r.notes)})" if r.notes else ""
            typer.echo(f"ok     {ref.stem}: {r.meta['test_type']}, {len(r.frame)} samples{extra}")
        except RollpipeError as exc:
            bad += 1
            typer.echo(f"error: {one_line(exc)}", err=True)
    typer.echo(f"config ok; {len(refs) - bad} of {len(refs)} runs valid")
    raise typer.Exit(2 if bad else 0)


@app.command()
def inspect(
    runfile: Annotated[Path, typer.Argument(help="A run's data file or sidecar.")],
    config: Annotated[
        Path | None,
        typer.Option("--config", help="Config whose columns:, run_log: and meta_defaults: apply."),
    ] = None,
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks.")] = False,
) -> None:
    """Summarise one run: columns and units applied, metadata and where each key came
    from, problems found; for a file without run-file column names, a suggested
    columns: map (exit 2 if the file cannot be read as a run)."""
    STATE["debug"] = debug
    from rollpipe.cli_output import print_inspect, print_raw_inspect
    from rollpipe.io.runfile import NanPolicy, raw_table, read_run, ref_for_path
    from rollpipe.io.suggest import suggest_columns

    try:
        source, policy = None, NanPolicy()
        if config is not None:
            from rollpipe.config import load_config

            cfg = load_config(config)
            ingest = cfg.stage_config("ingest")
            source = cfg.source
            policy = NanPolicy(ingest.max_gap_samples, ingest.max_missing_fraction)
        ref = ref_for_path(runfile, source)
    except Exception as exc:
        _fail(exc)
    try:
        r = read_run(ref, policy)
    except RollpipeError as exc:
        if ref.data_path is None or not ref.data_path.exists():
            _fail(exc)
        try:
            frame = raw_table(ref.data_path)
        except Exception:
            _fail(exc)
        mapped = {c.source for c in source.columns} if source is not None else set()
        hints = [s for s in suggest_columns(frame) if s.source not in mapped]
        print_raw_inspect(ref.data_path, frame, hints, one_line(exc))
        typer.echo(f"error: {one_line(exc)}", err=True)
        raise typer.Exit(2) from None
    except Exception as exc:
        _fail(exc)
    raw = raw_table(r.ref.data_path)
    mapped = {c.source for c in source.columns} if source is not None else set()
    print_inspect(r, [s for s in suggest_columns(raw) if s.source not in mapped])


@app.command()
def simulate(
    spec: Annotated[Path, typer.Argument(help="Simulation spec (see configs/synth/).")],
    out: Annotated[Path, typer.Option("--out", help="Folder for the generated runs.")] = Path(
        "sim_runs"
    ),
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks.")] = False,
) -> None:
    """Simulate free-to-roll / forced-oscillation runs with known truth (writes run files + truth.yaml)."""
    STATE["debug"] = debug
    try:
        from rollpipe.sim import simulate_spec

        paths = simulate_spec(spec, out)
    except Exception as exc:
        _fail(exc)
    typer.echo(f"wrote {len(paths)} runs to {out}")


def main() -> None:
    """Console entry point."""
    app()
