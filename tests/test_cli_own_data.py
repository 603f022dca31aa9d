"""The CLI on a campaign's own files: inspect, validate and run with a column map and a
run log; bad maps and units are one line and exit 2 (issue 17)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from rollpipe.cli import app
from tests.conftest import FTR_META, ftr_frame

runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def _renamed(path: Path) -> None:
    """A free-to-roll run as a data system logs it: its own names, roll in radians."""
    f = ftr_frame()
    pd.DataFrame(
        {"Time": f["time_s"], "Roll_enc": np.deg2rad(f["phi_deg"]), "croll": f["cl"]}
    ).to_csv(path, index=False, float_format="%.17g")


@pytest.fixture
def campaign(tmp_path):
    runs = tmp_path / "runs"
    runs.mkdir()
    _renamed(runs / "r1.csv")
    log = pd.DataFrame([{"run_id": "r1", **{k: v for k, v in FTR_META.items()}}])
    log.to_csv(tmp_path / "log.csv", index=False)

    def config(columns: str) -> Path:
        path = tmp_path / "c.yaml"
        path.write_text(
            "runs: [runs/*]\nout: out\nreport: {plots: false}\nrun_log: log.csv\n" + columns
        )
        return path

    return runs / "r1.csv", config


GOOD_MAP = "columns:\n  Time: time_s\n  Roll_enc: {column: phi_deg, unit: rad}\n  croll: cl\n"


def test_inspect_suggests_a_map_for_renamed_columns(campaign):
    data, config = campaign
    result = invoke("inspect", data, "--config", config(""))
    assert result.exit_code == 2
    out = result.stdout
    assert "suggested columns: map" in out
    assert "Time: time_s" in out
    assert "Roll_enc: {column: phi_deg, unit: rad}" in out
    assert "croll: cl" in out
    assert "within [-pi, pi]: radians?" in out
    (line,) = [x for x in result.stderr.splitlines() if x.strip()]
    assert "column 'time_s': required, missing" in line


def test_inspect_reports_the_map_and_metadata_origins(campaign):
    data, config = campaign
    result = invoke("inspect", data, "--config", config(GOOD_MAP))
    assert result.exit_code == 0, result.output
    out = result.stdout
    assert "Roll_enc [rad] -> phi_deg: applied" in out
    assert "unit: Roll_enc -> phi_deg: rad x 57.29577951" in out
    assert "log.csv (line 2, run 'r1')" in out
    assert "suggested columns" not in out


def test_validate_and_run_a_bare_file_with_a_run_log(campaign, tmp_path):
    data, config = campaign
    cfg = config(GOOD_MAP)
    result = invoke("validate", cfg)
    assert result.exit_code == 0, result.output
    assert "ok     r1: free_to_roll, 500 samples" in result.stdout
    assert "1 of 1 runs valid" in result.stdout
    result = invoke("run", cfg)
    assert result.exit_code == 0, result.output
    frame = pd.read_parquet(tmp_path / "out" / "r1" / "01_ingest.parquet")
    truth = ftr_frame()
    np.testing.assert_allclose(frame["phi_rad"], np.deg2rad(truth["phi_deg"]), rtol=1e-12)


@pytest.mark.parametrize(
    ("columns", "message"),
    [
        (
            "columns:\n  Roll_enc: {column: phi_deg, unit: grad}\n",
            "columns.Roll_enc.unit: expected a unit of angle for phi_deg (deg, rad), found 'grad'",
        ),
        (
            "columns:\n  Roll_enc: phi_dg\n",
            "columns.Roll_enc: expected a run-file column, found 'phi_dg' (did you mean 'phi_deg'?)",
        ),
    ],
)
def test_a_bad_map_is_one_line_and_exit_2(campaign, columns, message):
    data, config = campaign
    cfg = config(columns)
    for args in (("validate", cfg), ("inspect", data, "--config", cfg), ("run", cfg)):
        result = invoke(*args)
        assert result.exit_code == 2, (args, result.output)
        lines = [x for x in result.stderr.splitlines() if x.strip()]
        assert len(lines) == 1 and message in lines[0], (args, lines)


def test_a_map_that_misses_a_required_column_is_exit_2_in_validate(campaign):
    data, config = campaign
    cfg = config("columns:\n  Time: time_s\n  Rolle: {column: phi_deg, unit: rad}\n  croll: cl\n")
    result = invoke("validate", cfg)
    assert result.exit_code == 2
    (line,) = [x for x in result.stderr.splitlines() if x.strip()]
    assert "column 'phi_deg': required, missing" in line
    assert "columns.Rolle maps to it, no column 'Rolle' in the file" in line
