"""The HTML report's pages, written from a :class:`~rollpipe.report.site.Site`.

``<out>/index.html`` (verdict table with the run conditions, problems found, links to
every page), ``<out>/<run_id>/index.html`` per run, ``<out>/series/<series>.html`` and
``<out>/campaigns/<campaign>.html``; every file written atomically.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rollpipe.io.artifacts import safe_name
from rollpipe.io.atomic import atomic_write_text
from rollpipe.report.html import (
    bullets,
    figure,
    href,
    key_values,
    link,
    num,
    page,
    table,
    text,
    verdict_span,
)
from rollpipe.report.site import GroupPage, RunPage, Site

#: what each figure shows, by file stem (``<stage>`` or ``<stage>_<name>``)
CAPTIONS = {
    "ingest": "Roll angle over the whole run (envelope), the running mean +- local amplitude, "
    "zooms of a few cycles at the release, in the steady part and at the end; roll rate; "
    "local frequency.",
    "friction": "Balance moment, the corrected moment cl_corr = cl_balance - cl_friction and "
    "the friction part, over the run (envelope) and over a few cycles.",
    "filter": "The model-based filter: kept points and the points each pass removed.",
    "fuzzy_fit": "The measured coefficient and the fuzzy model over a few cycles, and the "
    "residual over the whole run.",
    "derivatives": "Stiffness along the path (-K) and total damping over time with their "
    "bootstrap standard error band; the paper's partials.",
    "derivatives_state": "The same derivatives against the state they depend on: the "
    "stiffness against the roll angle, the damping against the local amplitude and the "
    "paper's partials against the sideslip beta (coloured by time).",
    "classify": "Roll angle (envelope) with the wing-drop departures and dwell levels, "
    "stiffness K along the path; zooms at each event (a run without events: the release "
    "and the steady part are zoomed on the ingest figure).",
    "discrepancy": "The identified model replayed in the rig over the measurement: the whole "
    "run, and a zoom of the replays over short windows restarted from the measured state "
    "with the accepted extension's held-out replays (each block's extension fitted without "
    "it: what the gain is computed on), the window errors of both.",
    "discrepancy_phase": "Phase portrait (roll angle, roll rate) of the measurement with the "
    "window replays (the baseline's and the extension's held-out ones) and the whole-run "
    "replays over it.",
    "bode": "Bode plot of the in-phase and quadrature derivatives against reduced frequency, "
    "both models.",
    "polar": "Polar plot of the frequency response, both models.",
    "cross": "Cross plot: each model fitted without one frequency, predicting it.",
    "time": "Held-out time history: measured response and both models' simulations.",
    "clbeta": "campaign_fit: clbeta and its identifiability against the sting pitch.",
    "view_verdicts": "Verdict map over angle of attack and configuration.",
    "view_lco": "Limit cycles: amplitude and frequency against angle of attack.",
    "view_derivatives": "Damping and stiffness against angle of attack with intervals "
    "(run medians +- standard error; maximum likelihood where computed).",
}

#: the index table: (column, header, numeric)
INDEX_COLUMNS = (
    ("test_type", "type", False),
    ("status", "status", False),
    ("verdict", "verdict", False),
    ("theta_deg", "theta [deg]", True),
    ("alpha_level_deg", "alpha level [deg]", True),
    ("mach", "Mach", True),
    ("qbar_pa", "qbar [Pa]", True),
    ("lco_amplitude_deg", "LCO amp. [deg]", True),
    ("lco_frequency_hz", "LCO freq. [Hz]", True),
    ("wing_drop_times_s", "wing-drop times [s]", False),
    ("cause", "cause", False),
    ("gain_pct", "gain [%]", True),
)


def caption(file_name: str, group_stem: str = "") -> str:
    """The caption of a figure file (its stem without the group's prefix)."""
    stem = Path(file_name).stem
    if group_stem and stem.startswith(group_stem):
        stem = stem[len(group_stem) :].lstrip("_.")
    while stem:
        if stem in CAPTIONS:
            return CAPTIONS[stem]
        stem = stem.rpartition("_")[0]
    return file_name


def _cells(row: dict[str, Any], up: str, site: Site) -> list[str]:
    run_id = row["run_id"]
    run = site.runs.get(run_id)
    target = href(up, run_id, "index.html") if up else href(run_id, "index.html")
    out = [link(target, run_id) if run is not None and run.has_page else text(run_id)]
    for key, _, numeric in INDEX_COLUMNS:
        value = row.get(key)
        if key == "verdict":
            out.append(verdict_span(value))
        elif numeric:
            out.append(num(value))
        else:
            out.append(text(value))
    out.append(_group_link(row, "campaigns", "campaign", up, site))
    out.append(_group_link(row, "series", "series_id", up, site))
    return out


def _group_link(row: dict[str, Any], kind: str, key: str, up: str, site: Site) -> str:
    gid = row.get(key)
    pages = site.campaigns if kind == "campaigns" else site.series
    if gid is None or not any(g.group_id == gid for g in pages):
        return text(gid)
    target = href(kind, safe_name(gid) + ".html")
    return link(f"{up}/{target}" if up else target, str(gid))


def verdict_table(rows: list[dict[str, Any]], site: Site, up: str = "") -> str:
    """The verdict table with links; ``up``: the path back to the output folder."""
    header = ["run"] + [h for _, h, _ in INDEX_COLUMNS] + ["campaign", "series"]
    classes = ["status-error" if r.get("status") == "error" else "" for r in rows]
    return table(header, (_cells(r, up, site) for r in rows), classes)


def index_page(site: Site) -> str:
    rows = site.rows
    n_err = sum(r.get("status") == "error" for r in rows)
    counts: dict[str, int] = {}
    for r in rows:
        if r.get("status") == "ok" and r.get("verdict") not in (None, "n/a"):
            counts[str(r["verdict"])] = counts.get(str(r["verdict"]), 0) + 1
    summary = ", ".join(f"{v} {n}" for v, n in sorted(counts.items())) or "no verdicts"
    body = [
        f"<p>{len(rows)} runs, {n_err} errors; free-to-roll verdicts: {text(summary)}. "
        f"Tools read {link('verdicts.csv', 'verdicts.csv')} / verdicts.parquet "
        "(docs/OUTPUT_FORMAT.md); this page is for people.</p>",
        "<h2>Problems found</h2>",
        bullets(site.problems, "problems"),
        "<h2>Verdicts</h2>",
        verdict_table(rows, site),
    ]
    if site.campaigns:
        body += ["<h2>Campaigns</h2>", _group_list(site.campaigns, "campaigns")]
    if site.series:
        body += ["<h2>Frequency series</h2>", _group_list(site.series, "series")]
    body += [
        "<h2>Runs</h2>",
        "<ul>"
        + "".join(
            f"<li>{_cells(r, '', site)[0]}: "
            f"{text(r.get('verdict_evidence') or r.get('error') or r.get('status'))}</li>"
            for r in rows
        )
        + "</ul>",
    ]
    return page("rollpipe report", "index", "\n".join(body))


def _group_list(groups: list[GroupPage], kind: str) -> str:
    items = [
        f"<li>{link(href(kind, g.file_stem + '.html'), g.group_id)}: {len(g.members)} runs"
        + (f" <b>error</b>: {text(g.error)}" if g.error else "")
        + "</li>"
        for g in groups
    ]
    return "<ul>" + "".join(items) + "</ul>"


def _pm(value: Any, se: Any) -> str:
    return text(value) + (f" &plusmn; {text(se)}" if se is not None else "")


def run_page(run: RunPage, site: Site) -> str:
    r = run.row
    conditions = [
        ("test type", text(r.get("test_type"))),
        ("status", text(r.get("status"))),
        ("theta [deg]", text(r.get("theta_deg"))),
        ("alpha level [deg]", text(r.get("alpha_level_deg"))),
        ("Mach", text(r.get("mach"))),
        ("qbar [Pa]", text(r.get("qbar_pa"))),
        ("campaign", _group_link(r, "campaigns", "campaign", "..", site)),
        ("series", _group_link(r, "series", "series_id", "..", site)),
        ("samples", text(r.get("n_samples"))),
    ]
    body = [f"<h2>Verdict: {verdict_span(r.get('verdict'))}</h2>"]
    if r.get("status") == "error":
        body.append(f'<p class="problems"><b>error</b>: {text(r.get("error"))}</p>')
    body.append(f"<p>{text(r.get('verdict_evidence'))}</p>")
    verdict_items = [
        ("wing-drop times [s]", text(r.get("wing_drop_times_s"))),
        ("paper's criterion [s]", text(r.get("wing_drop_times_paper_s"))),
        (
            "limit cycle",
            f"{text(r.get('lco_amplitude_deg'))} deg at {text(r.get('lco_frequency_hz'))} Hz",
        ),
        (
            "mean / max |roll| [deg]",
            f"{text(r.get('mean_roll_deg'))} / {text(r.get('max_abs_roll_deg'))}",
        ),
        ("damping (ML)", _pm(r.get("damping_ml"), r.get("damping_ml_se"))),
        ("stiffness K (ML) [1/rad]", _pm(r.get("stiffness_ml"), r.get("stiffness_ml_se"))),
        ("ML status", text(r.get("ml_status"))),
        ("fit R^2 (all / kept)", f"{text(r.get('fit_r2'))} / {text(r.get('fit_r2_filtered'))}"),
        ("friction mu r [m]", text(r.get("friction_coulomb_m"))),
    ]
    body.append(key_values(verdict_items))
    body.append("<h2>Cause (discrepancy loop)</h2>")
    if r.get("cause") is None:
        body.append('<p class="muted">discrepancy stage not configured or not run</p>')
    else:
        body.append(
            key_values(
                [
                    ("cause", text(r.get("cause"))),
                    ("gain on held-out blocks [%]", text(r.get("gain_pct"))),
                    (
                        str(r.get("cause_parameter") or "parameter"),
                        _pm(r.get("cause_value"), r.get("cause_stderr")),
                    ),
                    ("evidence", text(r.get("cause_evidence"))),
                ]
            )
        )
    body += ["<h2>Conditions</h2>", key_values(conditions)]
    body += ["<h2>Notes</h2>", bullets(run.notes)]
    body.append("<h2>Figures</h2>")
    if not run.figures:
        body.append('<p class="muted">no figures (report.plots off, or none drawn)</p>')
    for stage, name in run.figures:
        body.append(figure(href(name), caption(name), f"{run.run_id}: {stage}"))
    stages = ", ".join(run.stages) or "-"
    body.append(f'<p class="muted">stages of the last batch: {text(stages)}</p>')
    body.append("<h2>Every verdict column</h2>")
    body.append(
        "<details><summary>show</summary>"
        + table(["column", "value"], ([k, text(v)] for k, v in r.items() if v not in (None, "")))
        + "</details>"
    )
    nav = f"{link('../index.html', 'index')} / {text(run.run_id)}"
    return page(f"Run {run.run_id}", nav, "\n".join(body))


def group_page(group: GroupPage, site: Site) -> str:
    members = [site.runs[m].row for m in group.members if m in site.runs]
    kind = "Frequency series" if group.kind == "series" else "Campaign"
    body = []
    if group.error:
        body.append(f'<p class="problems"><b>error</b>: {text(group.error)}</p>')
    body += [f"<h2>Runs ({len(members)})</h2>", verdict_table(members, site, up="..")]
    if group.kind == "campaigns":
        causes = [
            [
                _cells(m, "..", site)[0],
                text(m.get("cause")),
                num(m.get("gain_pct")),
                text(m.get("cause_evidence")),
            ]
            for m in members
            if m.get("cause") not in (None, "none")
        ]
        body.append("<h2>Causes found</h2>")
        if causes:
            body.append(table(["run", "cause", "gain [%]", "evidence"], causes))
        else:
            body.append('<p class="muted">none (or the discrepancy stage is not configured)</p>')
    scalars = [(k, text(v)) for k, v in sorted(group.scalars.items()) if _shown(v)]
    if scalars:
        body += ["<h2>Fit</h2>", key_values(scalars)]
    body += ["<h2>Notes</h2>", bullets(group.notes), "<h2>Figures</h2>"]
    if not group.figures:
        body.append('<p class="muted">no figures</p>')
    for name in group.figures:
        body.append(figure(href(name), caption(name, group.file_stem), name))
    nav = f"{link('../index.html', 'index')} / {text(group.group_id)}"
    return page(f"{kind} {group.group_id}", nav, "\n".join(body))


def _shown(value: Any) -> bool:
    return isinstance(value, int | float | str) and not isinstance(value, bool)


def write_site(site: Site) -> Path:
    """Write every page of ``site`` atomically; return the index's path."""
    out = site.out
    for run in site.runs.values():
        if run.has_page:
            atomic_write_text(out / run.run_id / "index.html", run_page(run, site))
    for group in site.series + site.campaigns:
        atomic_write_text(out / group.kind / f"{group.file_stem}.html", group_page(group, site))
    index = out / "index.html"
    atomic_write_text(index, index_page(site))
    return index
