"""The HTML report's building blocks: escaping, links, tables, figures, the page frame.

Static HTML only: one inline style sheet, no script, no external resource; every link
and image is relative, so the folder works from a file share or a zip.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from html import escape
from typing import Any
from urllib.parse import quote

from rollpipe.report.markdown import cell

STYLE = """
body { font: 14px/1.45 system-ui, -apple-system, "Segoe UI", Helvetica, Arial, sans-serif;
       margin: 1.2em auto; max-width: 1200px; padding: 0 1em; color: #1b1b1b; }
h1 { font-size: 1.5em; margin-bottom: 0.2em; } h2 { font-size: 1.2em; margin-top: 1.6em;
     border-bottom: 1px solid #ccc; } h3 { font-size: 1.05em; }
nav { font-size: 0.9em; margin-bottom: 1em; color: #555; }
table { border-collapse: collapse; margin: 0.5em 0; font-size: 0.9em; }
th, td { border: 1px solid #d0d0d0; padding: 2px 6px; text-align: left; vertical-align: top; }
th { background: #f0f0f0; } tr:nth-child(even) td { background: #fafafa; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
.wrap { overflow-x: auto; }
.status-error td { background: #fde8e8 !important; }
.v-wing_rock { color: #b35900; font-weight: 600; } .v-wing_drop { color: #b30000; font-weight: 600; }
.v-roll_off { color: #7a0099; font-weight: 600; } .v-divergent { color: #b30000; font-weight: 700; }
.v-stable { color: #1a7f37; font-weight: 600; }
.problems li { color: #8a1f11; }
figure { margin: 1em 0; } figure img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #444; max-width: 60em; }
dl.kv { display: grid; grid-template-columns: max-content auto; gap: 2px 12px; }
dl.kv dt { font-weight: 600; } dl.kv dd { margin: 0; }
.muted { color: #666; }
"""


def text(value: Any) -> str:
    """A value as escaped HTML text (numbers to 3 significant digits, ``-`` if missing)."""
    return escape(cell(value))


def href(*parts: str) -> str:
    """A relative link from path parts (each URL-quoted; ``..`` kept)."""
    return "/".join(p if p == ".." else quote(str(p)) for p in parts)


def link(target: str, label: str) -> str:
    return f'<a href="{escape(target, quote=True)}">{escape(label)}</a>'


def table(
    header: Sequence[str], rows: Iterable[Sequence[str]], row_classes: Iterable[str] = ()
) -> str:
    """A table of already-escaped cells (a cell starting with ``#`` is numeric)."""
    classes = list(row_classes)
    out = ['<div class="wrap"><table>', "<tr>" + "".join(f"<th>{h}</th>" for h in header) + "</tr>"]
    for i, row in enumerate(rows):
        cls = f' class="{classes[i]}"' if i < len(classes) and classes[i] else ""
        cells = []
        for c in row:
            if c.startswith("#"):
                cells.append(f'<td class="num">{c[1:]}</td>')
            else:
                cells.append(f"<td>{c}</td>")
        out.append(f"<tr{cls}>" + "".join(cells) + "</tr>")
    out.append("</table></div>")
    return "\n".join(out)


def num(value: Any) -> str:
    """A numeric table cell (right-aligned)."""
    return "#" + text(value)


def verdict_span(verdict: Any) -> str:
    v = str(verdict or "")
    return f'<span class="v-{escape(v, quote=True)}">{text(verdict)}</span>' if v else "-"


def key_values(items: Iterable[tuple[str, str]]) -> str:
    """A definition list of ``(label, escaped HTML)``."""
    body = "".join(f"<dt>{escape(k)}</dt><dd>{v}</dd>" for k, v in items)
    return f'<dl class="kv">{body}</dl>'


def figure(src: str, caption: str, alt: str) -> str:
    return (
        f'<figure><img src="{escape(src, quote=True)}" alt="{escape(alt, quote=True)}">'
        f"<figcaption>{escape(caption)}</figcaption></figure>"
    )


def bullets(items: Iterable[str], cls: str = "") -> str:
    """A list of escaped lines (``-`` if empty)."""
    lines = [f"<li>{escape(i)}</li>" for i in items]
    if not lines:
        return '<p class="muted">none</p>'
    attr = f' class="{cls}"' if cls else ""
    return f"<ul{attr}>" + "".join(lines) + "</ul>"


def page(title: str, nav: str, body: str) -> str:
    """A whole page."""
    return (
        "<!DOCTYPE html>\n"
        '<html lang="en"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>{escape(title)}</title><style>{STYLE}</style></head>\n"
        f"<body><nav>{nav}</nav>\n<h1>{escape(title)}</h1>\n{body}\n</body></html>\n"
    )
