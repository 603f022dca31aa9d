"""The readable campaign report in Markdown: ``<out>/report.md`` with the verdict table and plots."""

from __future__ import annotations

from pathlib import Path

from rollpipe.io.atomic import atomic_write_text


def cell(value) -> str:
    """A table cell: 3 significant digits, ``-`` for a missing value."""
    if value is None:
        return "-"
    if isinstance(value, float):
        return "-" if value != value else f"{value:.3g}"
    if isinstance(value, list):
        return ", ".join(f"{v:.2f}" for v in value) or "-"
    return str(value).replace("|", "/")


COLUMNS = (
    ("run_id", "run"),
    ("test_type", "type"),
    ("status", "status"),
    ("verdict", "verdict"),
    ("verdict_evidence", "evidence"),
    ("wing_drop_times_s", "wing-drop times [s]"),
    ("cause", "cause"),
    ("gain_pct", "gain [%]"),
    ("mean_roll_deg", "mean roll [deg]"),
    ("max_abs_roll_deg", "max abs roll [deg]"),
    ("n_samples", "samples"),
)


def write_report(outcomes, out_dir: Path, groups=()) -> Path:
    """Write ``report.md``: verdicts, errors, per-run notes and plots."""
    lines = [
        "# rollpipe report",
        "",
        f"{len(outcomes)} runs, {sum(o.status == 'error' for o in outcomes)} errors.",
        "",
        "| " + " | ".join(h for _, h in COLUMNS) + " |",
        "|" + "---|" * len(COLUMNS),
    ]
    for o in outcomes:
        lines.append("| " + " | ".join(cell(o.row.get(k)) for k, _ in COLUMNS) + " |")
    errors = [o for o in outcomes if o.status == "error"]
    if errors:
        lines += ["", "## Errors", ""] + [f"- `{o.run_id}`: {o.error}" for o in errors]
    if groups:
        lines += ["", "## Groups (frequency series, campaigns)", ""]
        for g in groups:
            lines.append(f"### {g.group_id}")
            lines.append("")
            lines.append(f"members: {', '.join(g.members)}")
            if g.error:
                lines.append(f"- error: {g.error}")
            for key, value in sorted(g.scalars.items()):
                if isinstance(value, int | float | str):
                    lines.append(f"- {key}: {cell(value)}")
            for note in g.notes:
                lines.append(f"- {note}")
            for png in sorted(g.path.parent.glob(f"{g.path.stem}*.png")):
                lines.append(f"![{png.stem}]({png.parent.name}/{png.name})")
            lines.append("")
    lines += ["", "## Runs", ""]
    for o in outcomes:
        if o.status != "ok":
            continue
        lines.append(f"### {o.run_id}")
        lines.append("")
        if o.row.get("cause_evidence"):
            lines.append(f"- discrepancy: {o.row['cause_evidence']}")
        for note in o.notes:
            lines.append(f"- {note}")
        for png in sorted((out_dir / o.run_id).glob("*.png")):
            lines.append(f"![{png.stem}]({o.run_id}/{png.name})")
        lines.append("")
    path = out_dir / "report.md"
    atomic_write_text(path, "\n".join(lines) + "\n")
    return path
