"""The HTML report of a whole output folder, read from what is on disk.

:func:`write_html_report` (the end of every batch, ``rollpipe report OUT``) reads the
verdict table, the row files (notes, scalars, the stages each run's last batch had
configured), the figure records and the group artifacts, draws the campaign views
(:mod:`rollpipe.plots.campaign_view`) and writes the pages
(:func:`rollpipe.report.write_site`). Whatever subset the last batch ran, every run of
the folder is on the report; a run shows the figures of its configured stages only
(a figure left by a stage dropped from the config is not shown).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from rollpipe._version import code_hash
from rollpipe.config import ReportConfig
from rollpipe.errors import ConfigError, one_line
from rollpipe.io.artifacts import artifact_name, read_artifact_info, safe_name
from rollpipe.io.figures import figures_current, record_path, save_figures, write_figure_record
from rollpipe.pipeline.rowfiles import read_row_files
from rollpipe.report import GroupPage, RunPage, Site, write_site
from rollpipe.stages import REGISTRY
from rollpipe.stages.campaign_fit import campaign_key

#: the scalars of a run's row file the campaign views read
VIEW_SCALARS = (
    "damping_total_median",
    "damping_total_median_se",
    "stiffness_k_median",
    "dcl_dphi_total_median_se",
)


def _recorded(path: Path) -> list[str]:
    """The figure files a figure record lists that exist and are not empty."""
    try:
        files = json.loads(record_path(path).read_text(encoding="utf-8")).get("files", [])
    except (OSError, ValueError, AttributeError):
        return []
    return [f for f in files if (path.parent / f).is_file() and (path.parent / f).stat().st_size]


def _run_page(out: Path, row: dict[str, Any], record, configured) -> RunPage:  # noqa: ANN001
    run_id = row["run_id"]
    outcome = record.outcome if record is not None else None
    stages: list[str] = []
    for name, _ in outcome.stages if outcome else []:
        if name in REGISTRY and name not in stages:
            stages.append(name)
    if configured is not None:
        stages = [s for s in stages if s in configured.get(row.get("test_type"), stages)]
    run_level = [s for s in stages if REGISTRY[s].level == "run"]
    if outcome is None:  # a folder without row files: whatever figure records are there
        records = sorted((out / run_id).glob("[0-9][0-9]_*.figures.json"))
        run_level = [p.name[3:].removesuffix(".figures.json") for p in records]
    figures = []
    for i, stage in enumerate(run_level):
        artifact = out / run_id / artifact_name(i + 1, stage)
        figures += [(stage, f) for f in _recorded(artifact)]
    return RunPage(
        run_id,
        row,
        has_page=(out / run_id).is_dir(),
        notes=list(outcome.notes) if outcome else [],
        figures=figures,
        stages=stages,
        scalars=dict(outcome.scalars) if outcome else {},
        meta=dict(outcome.meta) if outcome else {},
    )


def _groups(out: Path, kind: str, rows: dict[str, dict], configured) -> dict:  # noqa: ANN001
    """The group artifacts of ``<out>/<kind>/`` whose members are runs of the folder;
    their figures where one of the group's stages is configured for its members' test
    type (``configured`` None: the last batch's, as the artifact records them; a run's
    row file holds its run-level stages only)."""
    found: dict[str, GroupPage] = {}
    for path in sorted((out / kind).glob("*.parquet")):
        info = read_artifact_info(path) or {}
        gid, members = info.get("group"), [m for m in info.get("members", []) if m in rows]
        if gid is None or not members:
            continue
        stages = info.get("stages", [])
        shown = configured is None or any(
            s in configured.get(rows[m].get("test_type"), ()) for m in members for s in stages
        )
        found[str(gid)] = GroupPage(
            kind,
            str(gid),
            members,
            scalars=info.get("scalars", {}),
            notes=info.get("notes", []),
            figures=_recorded(path) if shown else [],
        )
    return found


def read_site(out: Path, configured: dict[str, tuple[str, ...]] | None = None) -> Site:
    """The output folder ``out`` as the report shows it (nothing drawn or written).

    ``configured``: test type -> stage list (the config's); ``None``: the stages each
    run's row file records (those of its last batch).
    """
    table = out / "verdicts.parquet"
    try:
        rows = pq.read_table(table).to_pylist()
    except (OSError, pa.ArrowInvalid) as exc:
        raise ConfigError(
            f"{table}: expected the verdict table of an output folder (run `rollpipe run` "
            f"first), found {'none' if not table.exists() else one_line(exc)}"
        ) from None
    rows.sort(key=lambda r: r["run_id"])
    records = {r.outcome.run_id: r for r in read_row_files(out)}
    by_id = {r["run_id"]: r for r in rows}
    runs = {r["run_id"]: _run_page(out, r, records.get(r["run_id"]), configured) for r in rows}
    series = _groups(out, "series", by_id, configured)
    fits = _groups(out, "campaigns", by_id, configured)
    campaigns: dict[str, GroupPage] = {}
    for r in rows:
        name = r.get("campaign")
        if name is None:
            continue
        page = campaigns.get(name) or fits.get(name) or GroupPage("campaigns", name, [])
        if r["run_id"] not in page.members:
            page.members.append(r["run_id"])
        campaigns[name] = page
    problems = [f"{r['run_id']}: {r.get('error')}" for r in rows if r.get("status") == "error"]
    problems += [
        f"{run.run_id}: {note}"
        for run in runs.values()
        for note in run.notes
        if note.startswith("plot of stage")
    ]
    for g in list(series.values()) + list(campaigns.values()):
        if g.error:
            problems.append(f"{g.kind} {g.group_id}: {g.error}")
    return Site(out, rows, runs, list(series.values()), list(campaigns.values()), problems)


def configuration(meta: dict[str, Any]) -> str:
    """A run's configuration (campaign_fit's key without ``campaign_id``), ``-`` if unknown."""
    try:
        return campaign_key({**meta, "campaign_id": None})
    except (KeyError, TypeError, ValueError):
        return "-"


def draw_campaign_views(site: Site, dpi: int) -> None:
    """The campaign pages' own figures, ``campaigns/<campaign>.view_<name>.png``,
    recorded in ``campaigns/<campaign>.view.figures.json`` with a key of what they show."""
    for group in site.campaigns:
        points = []
        for run_id in group.members:
            run = site.runs[run_id]
            extra = {k: run.scalars.get(k) for k in VIEW_SCALARS}
            points.append({**run.row, **extra, "configuration": configuration(run.meta)})
        # drawn again only when what they show changed (the record's key)
        stand_in = site.out / "campaigns" / f"{safe_name(group.group_id)}.view.parquet"
        text = json.dumps([points, dpi, code_hash()], sort_keys=True, default=str)
        key = hashlib.sha256(text.encode("utf-8")).hexdigest()
        if figures_current(stand_in, key):
            group.figures = _recorded(stand_in) + group.figures
            continue
        try:
            from rollpipe.plots.campaign_view import campaign_view_figures

            written = save_figures(
                campaign_view_figures(points, group.group_id),
                site.out / "campaigns",
                f"{safe_name(group.group_id)}.view",
                dpi,
            )
            write_figure_record(stand_in, key, written)
        except Exception as exc:  # a figure must not cost the report
            site.problems.append(
                f"campaign {group.group_id}: view figures failed: {type(exc).__name__}: "
                f"{one_line(exc)}"
            )
            continue
        group.figures = written + group.figures


def write_html_report(
    out: Path,
    configured: dict[str, tuple[str, ...]] | None = None,
    plots: bool = True,
    dpi: int | None = None,
) -> Path:
    """Read ``out`` (:func:`read_site`), draw the campaign views (``plots``), write the
    pages; return ``<out>/index.html``."""
    site = read_site(Path(out), configured)
    if plots:
        draw_campaign_views(site, dpi or ReportConfig().dpi)
    return write_site(site)
