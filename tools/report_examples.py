"""Regenerate the example HTML reports under docs/example_report (``make report-examples``).

    python tools/report_examples.py [--dest docs/example_report] [--jobs 2]

Two jobs, each run fresh into a temporary output folder with ``report.dpi: 50`` (the
default is 72): the demo (``configs/example.yaml`` over ``sample_runs/``) and the 5-run
campaign (``configs/campaign.yaml``). What the report shows is copied into
``DEST/demo`` and ``DEST/campaign``: every ``.html`` page, the images the pages show
and ``verdicts.csv`` (the index links it); the artifacts, row files and report.md are
not. Each PNG is then reduced to a 64-colour palette (PIL, median cut, no dithering) and
written with zlib's best compression, so the two reports stay near 1.5 MB. The pipeline
is deterministic (seeded simulations, no dates in the pages) and so is the palette
step: running the script twice gives the same bytes. The old folder is replaced only
when the new one is complete.
"""

from __future__ import annotations

import argparse
import re
import shutil
import sys
import tempfile
from dataclasses import replace
from pathlib import Path
from urllib.parse import unquote

from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
JOBS = {"demo": ROOT / "configs" / "example.yaml", "campaign": ROOT / "configs" / "campaign.yaml"}
DPI = 50
COLOURS = 64
LINKED = re.compile(r'(?:href|src)="([^"#:]+)"')


def produce(config: Path, out: Path, jobs: int) -> None:
    """Run ``config`` fresh into ``out`` at the examples' dpi (plots on)."""
    from rollpipe.config import load_config
    from rollpipe.pipeline import run_pipeline

    cfg = load_config(config)
    cfg = replace(cfg, report=replace(cfg.report, plots=True, dpi=DPI))
    run_pipeline(cfg, out_dir=out, force=True, jobs=jobs)


def shown_files(out: Path) -> list[Path]:
    """The pages of ``out`` and every file they link or show, relative to ``out``."""
    pages = sorted(out.rglob("*.html"))
    files = {p.relative_to(out) for p in pages}
    for page in pages:
        for ref in LINKED.findall(page.read_text(encoding="utf-8")):
            target = (page.parent / unquote(ref)).resolve()
            if target.is_file() and target.is_relative_to(out.resolve()):
                files.add(target.relative_to(out.resolve()))
    return sorted(files)


def shrink_png(path: Path) -> None:
    """A 64-colour palette PNG at zlib's best compression, deterministic."""
    with Image.open(path) as img:
        rgb = img.convert("RGB")
    small = rgb.quantize(colors=COLOURS, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    small.save(path, format="PNG", optimize=True)


def copy_report(out: Path, dest: Path) -> int:
    """Copy what the report of ``out`` shows into ``dest`` (new folder); total bytes."""
    for rel in shown_files(out):
        target = dest / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(out / rel, target)
        if target.suffix == ".png":
            shrink_png(target)
    return sum(p.stat().st_size for p in dest.rglob("*") if p.is_file())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dest", type=Path, default=ROOT / "docs" / "example_report")
    ap.add_argument("--jobs", type=int, default=1)
    args = ap.parse_args(argv)
    dest = args.dest.resolve()
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=dest.parent) as name:
        tmp = Path(name)
        total = 0
        for job, config in JOBS.items():
            out = tmp / "out" / job
            produce(config, out, args.jobs)
            size = copy_report(out, tmp / "new" / job)
            print(f"{job}: {size / 1e6:.2f} MB")
            total += size
        old = tmp / "old"
        if dest.exists():
            dest.rename(old)
        (tmp / "new").rename(dest)
    print(f"{dest}: {total / 1e6:.2f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
