"""Figures are tracked outputs: turning plots on after a run without them draws every
figure from the saved outputs, and no stage runs again."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from rollpipe import stages
from rollpipe.config import load_config
from rollpipe.pipeline import run_pipeline

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "sample_runs"
PIPELINE = """pipeline:
  free_to_roll: [ingest, friction, filter, fuzzy_fit, derivatives, classify, discrepancy]
  forced_oscillation: [ingest, frequency_response, atf_fit, compare]
stages:
  fuzzy_fit: {estimator: lstsq}  # the figures, not the estimator, are tested here
"""


def _config(tmp: Path, plots: bool) -> Path:
    path = tmp / f"c_{plots}.yaml"
    runs = [str(SAMPLES / "ftr_wingrock_a4p85.csv"), str(SAMPLES / "fo_*")]
    path.write_text(f"runs: {runs!r}\nout: out\n{PIPELINE}report:\n  plots: {str(plots).lower()}\n")
    return path


@pytest.fixture
def counted(monkeypatch):
    """Count every stage execution (run level and group level)."""
    calls: list[str] = []

    def wrap(name, fn):
        def counted_fn(*args, **kwargs):
            calls.append(name)
            return fn(*args, **kwargs)

        return counted_fn

    for name, spec in list(stages.REGISTRY.items()):
        changes = {}
        if spec.run is not None:
            changes["run"] = wrap(name, spec.run)
        if spec.run_group is not None:
            changes["run_group"] = wrap(name, spec.run_group)
        monkeypatch.setitem(stages.REGISTRY, name, dataclasses.replace(spec, **changes))
    return calls


def _pngs(out: Path) -> set[str]:
    return {p.relative_to(out).as_posix() for p in out.rglob("*.png")}


def test_plots_turned_on_later_draw_everything_and_run_nothing(tmp_path, counted):
    off = run_pipeline(load_config(_config(tmp_path, plots=False)), out_dir=tmp_path / "a")
    assert off.exit_code == 0
    ran = len(counted)
    assert ran > 0 and not _pngs(tmp_path / "a")

    counted.clear()
    on = run_pipeline(load_config(_config(tmp_path, plots=True)), out_dir=tmp_path / "a")
    assert on.exit_code == 0
    assert counted == [], f"stages executed when only plots were turned on: {counted}"
    assert all(s == "up to date" for o in on.outcomes for _, s in o.stages)
    later = _pngs(tmp_path / "a")

    # the same figures as a run that had plots on from the start
    fresh = run_pipeline(load_config(_config(tmp_path, plots=True)), out_dir=tmp_path / "b")
    assert fresh.exit_code == 0
    assert len(counted) == ran  # this one ran every stage once
    assert later == _pngs(tmp_path / "b")
    assert any(p.startswith("series/") for p in later)  # group figures too
    assert {"ftr_wingrock_a4p85/discrepancy.png", "ftr_wingrock_a4p85/ingest.png"} <= later
    notes = [n for o in on.outcomes for n in o.notes if "plot of stage" in n]
    assert not notes, notes

    # drawn once: a third run with plots on redraws nothing
    stamp = {p: (tmp_path / "a" / p).stat().st_mtime_ns for p in later}
    run_pipeline(load_config(_config(tmp_path, plots=True)), out_dir=tmp_path / "a")
    assert stamp == {p: (tmp_path / "a" / p).stat().st_mtime_ns for p in later}


def test_every_figure_function_resolves():
    from rollpipe.plots import GROUP_FIGURES, RUN_FIGURES, figure_function

    for registry in (RUN_FIGURES, GROUP_FIGURES):
        for stage in registry:
            assert stage in stages.REGISTRY, stage
            assert callable(figure_function(registry, stage)), stage


def test_importing_the_pipeline_does_not_import_matplotlib():
    """Start-up of a process that draws nothing (plots off, run-one, validate) stays light."""
    import subprocess
    import sys

    code = "import sys, rollpipe.pipeline, rollpipe.cli; assert 'matplotlib' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)
