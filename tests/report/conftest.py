"""The output folder the report tests read: sample runs processed once, then a subset."""

from __future__ import annotations

from pathlib import Path

import pytest

from rollpipe.config import load_config
from rollpipe.pipeline import run_pipeline

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "sample_runs"
FTR = ("ftr_wingrock_a4p85", "ftr_stable_a6")


def config_file(tmp: Path, ftr_stages: str = "[ingest, friction, classify]") -> Path:
    path = tmp / f"c{len(list(tmp.glob('c*.yaml')))}.yaml"
    runs = [str(SAMPLES / f"{r}.csv") for r in FTR] + [str(SAMPLES / "fo_sway_a25_f*")]
    path.write_text(
        f"runs: {runs!r}\nout: out\npipeline:\n  free_to_roll: {ftr_stages}\n"
        "  forced_oscillation: [ingest, frequency_response, atf_fit, compare]\n"
    )
    return path


@pytest.fixture(scope="session")
def folder(tmp_path_factory) -> Path:
    """The sample runs (two free-to-roll, a frequency series) processed once, then
    one run again on its own (``--runs``)."""
    tmp = tmp_path_factory.mktemp("report")
    cfg = load_config(config_file(tmp))
    out = tmp / "out"
    assert run_pipeline(cfg, out_dir=out).exit_code == 0
    subset = run_pipeline(cfg, runs=[str(SAMPLES / f"{FTR[0]}.csv")], out_dir=out)
    assert [o.run_id for o in subset.outcomes] == [FTR[0]]
    return out
