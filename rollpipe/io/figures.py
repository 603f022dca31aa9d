"""Report figures beside the artifacts: atomic PNG writes and a record of what was drawn.

Figures are tracked outputs: ``<artifact>.figures.json`` records the stage key the
figures were drawn for and their files, so figures missing or older than their
artifact are drawn again from the artifact when plots are turned on, and no stage
runs for it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from rollpipe.io.atomic import atomic_write_text, atomic_write_with

#: PNG settings: the fastest zlib level (the encoding is a tenth of a figure's cost at
#: level 6, for files a few per cent smaller)
PNG = {"format": "png", "pil_kwargs": {"compress_level": 1}}
#: drawing settings: text without hinting (the glyphs are most of a report figure's
#: drawing time; at report dpi the text reads the same)
DRAW_RC = {"text.hinting": "no_hinting"}


def save_figures(figures: dict[str, Any], directory: Path, prefix: str, dpi: int) -> list[str]:
    """Save ``{name: Figure}`` as ``<prefix>_<name>.png`` (``<prefix>.png`` for ``""``).

    Returns the file names written.
    """
    import matplotlib as mpl  # only where figures are saved

    written = []
    with mpl.rc_context(DRAW_RC):
        for name, fig in figures.items():
            path = directory / (f"{prefix}_{name}.png" if name else f"{prefix}.png")
            atomic_write_with(path, lambda tmp, fig=fig: fig.savefig(tmp, dpi=dpi, **PNG))
            written.append(path.name)
    return written


def record_path(artifact: Path) -> Path:
    """Where the figure record of ``artifact`` is kept."""
    return artifact.with_name(f"{artifact.stem}.figures.json")


def write_figure_record(artifact: Path, stage_key: str, files: list[str]) -> None:
    """Record that the figures ``files`` (beside ``artifact``) were drawn for ``stage_key``."""
    text = json.dumps({"stage_key": stage_key, "files": sorted(files)}, sort_keys=True)
    atomic_write_text(record_path(artifact), text)


def figures_current(artifact: Path, stage_key: str) -> bool:
    """Whether the figures of ``artifact`` were drawn for ``stage_key`` and still exist."""
    try:
        record = json.loads(record_path(artifact).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    if not isinstance(record, dict) or record.get("stage_key") != stage_key:
        return False
    return all((artifact.parent / f).exists() for f in record.get("files", []))
