"""Terminal output of the CLI: progress bar (rich, on a terminal only) and tables."""

from __future__ import annotations

import sys
from typing import Any

import numpy as np
import pandas as pd
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table


class ProgressView:
    """A progress bar over runs, with the current run and stage; silent when disabled."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self._progress: Progress | None = None
        self._task = None

    def __enter__(self) -> ProgressView:
        if self.enabled:
            self._progress = Progress(
                TextColumn("[bold]{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TimeElapsedColumn(),
                TextColumn("{task.fields[current]}"),
                console=Console(file=sys.stderr),
                transient=True,
            )
            self._progress.__enter__()
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._progress is not None:
            self._progress.__exit__(*exc)

    def start(self, refs: list) -> None:
        if self._progress is not None:
            self._task = self._progress.add_task("runs", total=len(refs), current="")

    def update(self, run_id: str, stage: str, status: str) -> None:
        if self._progress is None or self._task is None:
            return
        if status == "done":
            self._progress.advance(self._task)
        else:
            self._progress.update(self._task, current=f"{run_id}: {stage} {status}")


def _fmt(value: Any, spec: str = ".3g") -> str:
    if value is None or (isinstance(value, float) and not np.isfinite(value)):
        return "-"
    return format(value, spec) if isinstance(value, float) else str(value)


def _stages_cell(stages: list[tuple[str, str]]) -> str:
    ran = sum(st == "ran" for _, st in stages)
    if not stages:
        return "-"
    if ran == len(stages):
        return "ran"
    return "up to date" if ran == 0 else f"ran {ran}/{len(stages)}"


def print_summary(report) -> None:
    """The verdict table and where the files are, to stdout."""
    width = Console().width if sys.stdout.isatty() else 200
    console = Console(file=sys.stdout, width=width)
    table = Table(title="rollpipe verdicts", show_lines=False)
    columns = (
        "run_id", "type", "status", "verdict", "samples", "mean roll", "max |roll|",
        "fit R^2", "mu r (m)", "ATF tau (s)", "cause", "gain %", "stages",
    )  # fmt: skip
    for col in columns:
        table.add_column(col)
    for o in report.outcomes:
        r = o.row
        table.add_row(
            o.run_id,
            {"free_to_roll": "FTR", "forced_oscillation": "FO"}.get(o.test_type, "?"),
            o.status,
            _fmt(r.get("verdict")),
            _fmt(r.get("n_samples")),
            _fmt(r.get("mean_roll_deg"), ".2f"),
            _fmt(r.get("max_abs_roll_deg"), ".2f"),
            _fmt(r.get("fit_r2"), ".3f"),
            _fmt(r.get("friction_coulomb_m"), ".3g"),
            _fmt(r.get("atf_time_constant_s"), ".3g"),
            _fmt(r.get("cause")),
            _fmt(r.get("gain_pct"), ".0f"),
            _stages_cell(o.stages),
        )
    console.print(table)
    n_ran = sum(s == "ran" for o in report.outcomes for _, s in o.stages)
    n_skip = sum(s == "up to date" for o in report.outcomes for _, s in o.stages)
    console.print(
        f"{len(report.outcomes)} runs, {report.n_errors} errors; stages ran {n_ran}, up to date {n_skip}"
    )
    if report.verdict_paths:
        console.print(f"verdicts: {report.verdict_paths[0]}  {report.verdict_paths[1]}")
    if report.report_path:
        console.print(f"report:   {report.report_path}")
    if getattr(report, "html_path", None):
        console.print(f"html:     {report.html_path}")


def _column_table(frame, title: str = "columns") -> Table:
    table = Table(title=title)
    for col in ("column", "min", "max", "mean", "missing"):
        table.add_column(col)
    for name in frame.columns:
        values = frame[name]
        if not pd.api.types.is_numeric_dtype(values) or pd.api.types.is_bool_dtype(values):
            values = pd.to_numeric(values.replace("", None), errors="coerce")
            if values.notna().sum() == 0:
                table.add_row(str(name), "-", "-", "-", "-")
                continue
        v = values.to_numpy(dtype=float)
        if np.isfinite(v).any():
            lo, hi, mean = np.nanmin(v), np.nanmax(v), np.nanmean(v)
            table.add_row(
                str(name), f"{lo:.6g}", f"{hi:.6g}", f"{mean:.6g}", str(int(np.isnan(v).sum()))
            )
        else:
            table.add_row(str(name), "-", "-", "-", str(len(v)))
    return table


def print_suggestion(console: Console, suggestions: list) -> None:
    """A ``columns:`` map to paste into the config, one reason per entry."""
    if not suggestions:
        return
    console.print("suggested columns: map (check it, then put it in the config):", soft_wrap=True)
    console.print("columns:", soft_wrap=True, markup=False)
    for s in suggestions:
        console.print(f"{s.yaml():<48}  # {s.why}", soft_wrap=True, markup=False)


def print_raw_inspect(path, frame, suggestions: list, problem: str) -> None:
    """What was found in a data file rollpipe could not read as a run."""
    console = Console(file=sys.stdout)
    console.print(f"[bold]{path}[/bold]: {len(frame)} rows, {len(frame.columns)} columns")
    console.print(_column_table(frame, "columns as found"))
    print_suggestion(console, suggestions)
    console.print(f"not readable as a run: {problem}", soft_wrap=True, markup=False)


def print_plan(entries) -> int:
    """A dry run (``rollpipe.api.plan``): one line per run (or group) and stage, then the
    counts; returns the exit code (2 if a run could not be read)."""
    width = max((len(e.run_id) for e in entries), default=0)
    for e in entries:
        print(f"{e.run_id:<{width}}  {e.stage or '-':<18}  {e.action:<5}  {e.reason}")
    n_run = sum(e.action == "run" for e in entries)
    n_bad = sum(e.action == "error" for e in entries)
    n_runs = len({e.run_id for e in entries if "/" not in e.run_id})
    n_groups = len({e.run_id for e in entries if "/" in e.run_id})
    bad = f", {n_bad} run{'s' * (n_bad != 1)} unreadable" if n_bad else ""
    groups = f" and {n_groups} group{'s' * (n_groups != 1)}" if n_groups else ""
    print(
        f"dry run: {n_run} of {len(entries) - n_bad} stages of {n_runs} runs{groups} would "
        f"run{bad}; nothing written"
    )
    return 2 if n_bad else 0


def print_inspect(run, suggestions: list | None = None) -> None:
    """Summary of one run file: columns, units applied, metadata and where it came from."""
    console = Console(file=sys.stdout)
    m, f, s = run.meta, run.frame, run.sampling
    t = f["time_s"].to_numpy()
    console.print(f"[bold]{run.run_id}[/bold]  ({m['test_type']})  {run.ref.data_path}")
    console.print(
        f"duration {t[-1] - t[0]:.3f} s, {len(f)} samples, {s['rate_hz']:.6g} Hz"
        + (" (resampled)" if s.get("resampled") else "")
    )
    source = run.ref.source
    if source is not None and source.columns:
        mapped = [c for c in source.columns if c.column in f.columns]
        console.print(
            f"column map: {len(mapped)} of {len(source.columns)} entries apply", soft_wrap=True
        )
        for c in source.columns:
            status = "applied" if c.column in f.columns else "not in this file"
            unit = f" [{c.unit}]" if c.unit else ""
            console.print(
                f"  {c.source}{unit} -> {c.column}: {status}", soft_wrap=True, markup=False
            )
    for line in run.conversions:
        console.print(f"  unit: {line}", soft_wrap=True, markup=False)
    console.print(_column_table(f))
    meta = Table(title="metadata")
    meta.add_column("key")
    meta.add_column("value")
    for k, v in m.items():
        meta.add_row(str(k), str(v))
    console.print(meta)
    origins: dict[str, list[str]] = {}
    for k in m:
        origins.setdefault(run.meta_sources.get(k, "?"), []).append(str(k))
    console.print("metadata from (sidecar > run log > meta_defaults):", soft_wrap=True)
    for where, keys in origins.items():
        console.print(f"  {where}: {', '.join(keys)}", soft_wrap=True, markup=False)
    print_suggestion(console, suggestions or [])
    if run.notes:
        console.print("[bold]problems found:[/bold]")
        for n in run.notes:
            console.print(f"  - {n}")
    else:
        console.print("problems found: none")
