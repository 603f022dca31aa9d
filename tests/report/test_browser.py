"""The report in a real browser: headless Chromium (Debian's ``chromium``) screenshots
the index and a run page, and the index's text holds every run id. Skipped where
Chromium is absent; ``make report-check`` installs it (as root) and runs these tests."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tests.report.conftest import FTR

CHROMIUM = next((c for c in ("chromium", "chromium-browser") if shutil.which(c)), None)
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--no-first-run"]


def _chromium(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    profile = cwd / "chromium-profile"
    cmd = [CHROMIUM, *FLAGS, f"--user-data-dir={profile}", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=cwd, check=True)


@pytest.mark.parametrize("page", ["index.html", f"{FTR[0]}/index.html"])
def test_chromium_screenshots_are_not_blank(folder, tmp_path, page):
    from matplotlib.image import imread

    shot = tmp_path / "shot.png"
    url = (folder / page).resolve().as_uri()
    _chromium("--window-size=1200,1600", f"--screenshot={shot}", url, cwd=tmp_path)
    pixels = imread(shot)[..., :3]
    assert pixels.shape[:2] == (1600, 1200)
    assert float(np.var(pixels)) > 1e-3, f"{page}: blank screenshot"
    assert float(np.mean(pixels < 0.5)) > 0.005  # text and figures, not an empty page


def test_chromium_sees_every_run_id_on_the_index(folder, tmp_path):
    dom = _chromium("--dump-dom", (folder / "index.html").resolve().as_uri(), cwd=tmp_path).stdout
    for run_id in pd.read_parquet(folder / "verdicts.parquet")["run_id"]:
        assert run_id in dom, run_id
    run_dom = _chromium(
        "--dump-dom", (folder / FTR[0] / "index.html").resolve().as_uri(), cwd=tmp_path
    ).stdout
    assert FTR[0] in run_dom and "<img" in run_dom
