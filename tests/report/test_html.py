"""The HTML report: pages parse, every link and image resolves to a non-empty file,
images are not blank, every run of the folder is on the index after a subset rerun,
and only the configured stages' figures show."""

from __future__ import annotations

import shutil
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from rollpipe.cli import app
from rollpipe.config import load_config
from rollpipe.pipeline import run_pipeline, write_html_report
from rollpipe.verdicts import COLUMNS
from tests.report.conftest import FTR, config_file


class _Page(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.links: list[str] = []
        self.images: list[str] = []
        self.stack: list[str] = []
        self.text: list[str] = []

    def handle_starttag(self, tag, attrs):  # noqa: ANN001
        attrs = dict(attrs)
        if tag == "a" and attrs.get("href"):
            self.links.append(attrs["href"])
        if tag == "img":
            self.images.append(attrs["src"])
        if tag in ("html", "body", "table", "div", "ul", "figure", "dl", "details"):
            self.stack.append(tag)

    def handle_endtag(self, tag):  # noqa: ANN001
        if tag in ("html", "body", "table", "div", "ul", "figure", "dl", "details"):
            assert self.stack and self.stack.pop() == tag, f"unbalanced </{tag}>"

    def handle_data(self, data):  # noqa: ANN001
        self.text.append(data)


def _parse(path: Path) -> _Page:
    page = _Page()
    page.feed(path.read_text(encoding="utf-8"))
    page.close()
    assert not page.stack, f"{path}: unclosed {page.stack}"
    return page


def _target(page: Path, ref: str) -> Path | None:
    url = urlparse(ref)
    assert not url.scheme and not url.netloc, f"{page}: external reference {ref}"
    return (page.parent / unquote(url.path)).resolve() if url.path else None


def test_every_page_parses_and_every_link_and_image_resolves(folder):
    pages = sorted(folder.rglob("*.html"))
    assert folder / "index.html" in pages
    assert {folder / r / "index.html" for r in FTR} <= set(pages)
    assert any(p.parent.name == "series" for p in pages)
    assert any(p.parent.name == "campaigns" for p in pages)
    n_images = 0
    for path in pages:
        page = _parse(path)
        text = path.read_text(encoding="utf-8")
        assert "<script" not in text and "http://" not in text and "https://" not in text
        for ref in page.links + page.images:
            target = _target(path, ref)
            assert target is not None and target.is_file(), f"{path}: {ref} missing"
            assert target.stat().st_size > 0, f"{path}: {ref} empty"
        n_images += len(page.images)
    assert n_images >= 10


def test_images_are_not_blank(folder):
    from matplotlib.image import imread

    images = {_target(p, ref) for p in folder.rglob("*.html") for ref in _parse(p).images}
    assert images
    for image in sorted(images):
        pixels = imread(image)[..., :3]
        assert float(np.var(pixels)) > 1e-3, f"{image}: blank"


def test_every_run_of_the_folder_is_on_the_index_after_a_subset_rerun(folder):
    table = pd.read_parquet(folder / "verdicts.parquet")
    index = " ".join(_parse(folder / "index.html").text)
    assert len(table) == 2 + 7
    for run_id in table["run_id"]:
        assert run_id in index
        assert (folder / run_id / "index.html").is_file()


def test_the_verdict_table_ends_with_the_run_conditions(folder):
    assert COLUMNS[-5:] == ("theta_deg", "alpha_level_deg", "mach", "qbar_pa", "campaign")
    table = pd.read_csv(folder / "verdicts.csv")
    assert tuple(table.columns) == COLUMNS
    row = table.set_index("run_id").loc["ftr_wingrock_a4p85"]
    assert row["theta_deg"] == pytest.approx(4.85)
    assert 0.0 < row["alpha_level_deg"] <= 4.85
    assert row["mach"] == pytest.approx(0.8) and row["qbar_pa"] == pytest.approx(29800.0)
    assert row["campaign"] == "fighter_10pct_le8_te8_ail4_m0.80"
    fo = table.set_index("run_id").loc["fo_sway_a25_f1.0hz"]
    assert fo["alpha_level_deg"] == pytest.approx(25.0)


def test_a_run_page_shows_its_configured_stages_figures_only(folder, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(folder, out)
    page = (out / FTR[0] / "index.html").read_text(encoding="utf-8")
    assert 'src="classify.png"' in page and 'src="friction.png"' in page
    cfg = load_config(config_file(tmp_path, "[ingest, friction]"))
    assert run_pipeline(cfg, out_dir=out).exit_code == 0
    assert (out / FTR[0] / "classify.png").exists()  # left on disk, not shown
    page = (out / FTR[0] / "index.html").read_text(encoding="utf-8")
    assert 'src="classify.png"' not in page and 'src="friction.png"' in page


def test_a_series_page_shows_its_bode_polar_and_cross_plots(folder):
    """The group stages are in the config, not in the members' row files."""
    (series,) = [p for p in (folder / "series").glob("*.html") if "sweep" not in p.name]
    images = _parse(series).images
    for name in ("bode", "polar", "cross"):
        assert any(src.endswith(f"_{name}.png") for src in images), (name, images)


def test_rollpipe_report_rewrites_the_pages(folder, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(folder, out)
    for page in out.rglob("*.html"):
        page.unlink()
    result = CliRunner().invoke(app, ["report", str(out)])
    assert result.exit_code == 0, result.output
    assert (out / "index.html").is_file() and (out / FTR[1] / "index.html").is_file()
    assert write_html_report(out, plots=False) == out / "index.html"


def test_rollpipe_report_on_a_folder_without_a_verdict_table_is_one_line_exit_2(tmp_path):
    result = CliRunner().invoke(app, ["report", str(tmp_path)])
    assert result.exit_code == 2
    assert result.output.count("\n") == 1 and "verdicts.parquet" in result.output


def test_the_example_reports_under_docs_resolve():
    """docs/example_report (the demo and the 5-run campaign, linked from the README)."""
    root = Path(__file__).resolve().parents[2] / "docs" / "example_report"
    pages = sorted(root.rglob("*.html"))
    assert {p.relative_to(root).as_posix() for p in pages} >= {
        "demo/index.html",
        "campaign/index.html",
    }
    for path in pages:
        page = _parse(path)
        for ref in page.links + page.images:
            target = _target(path, ref)
            assert target is not None and target.is_file() and target.stat().st_size, ref
    size = sum(p.stat().st_size for p in root.rglob("*") if p.is_file())
    assert size < 3_000_000
