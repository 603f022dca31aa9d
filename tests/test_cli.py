"""End-to-end CLI: exit codes, artifact names, one-line errors, batches past bad runs."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from rollpipe import __version__
from rollpipe.cli import app
from tests.conftest import ftr_frame, write_fo, write_ftr

runner = CliRunner()


def invoke(*args: str):
    return runner.invoke(app, [str(a) for a in args])


def error_lines(result) -> list[str]:
    return [line for line in result.stderr.splitlines() if line.strip()]


def _edit_yaml(path: Path, **changes):
    meta = yaml.safe_load(path.read_text())
    for key, value in changes.items():
        if value is ...:
            meta.pop(key, None)
        else:
            meta[key] = value
    path.write_text(yaml.safe_dump(meta))


def make_missing_data(d):
    write_ftr(d, "bad").unlink()


def make_missing_sidecar(d):
    write_ftr(d, "bad").with_suffix(".yaml").unlink()


def make_empty(d):
    write_ftr(d, "bad").write_text("")


def make_header_only(d):
    write_ftr(d, "bad").write_text("time_s,phi_deg,cl\n")


def make_missing_column(d):
    write_ftr(d, "bad", frame=ftr_frame().drop(columns=["cl"]))


def make_non_numeric(d):
    frame = ftr_frame().astype({"phi_deg": object})
    frame.loc[17, "phi_deg"] = "abc"
    write_ftr(d, "bad", frame=frame)


def make_nan_gaps(d):
    frame = ftr_frame()
    frame.loc[100:140, "phi_deg"] = np.nan
    write_ftr(d, "bad", frame=frame)


def make_decreasing_time(d):
    frame = ftr_frame()
    frame.loc[50, "time_s"] = frame.loc[48, "time_s"]
    write_ftr(d, "bad", frame=frame)


def make_duplicate_time(d):
    frame = ftr_frame()
    frame.loc[50, "time_s"] = frame.loc[49, "time_s"]
    write_ftr(d, "bad", frame=frame)


def make_yaml_syntax(d):
    write_ftr(d, "bad").with_suffix(".yaml").write_text("run_id: bad\ntest_type: [free_to_roll\n")


def make_missing_key(d):
    _edit_yaml(write_ftr(d, "bad").with_suffix(".yaml"), span_m=...)


def make_wrong_type(d):
    _edit_yaml(write_ftr(d, "bad").with_suffix(".yaml"), span_m="wide")


def make_negative_span(d):
    write_ftr(d, "bad", span_m=-0.6)


def make_zero_span(d):
    write_ftr(d, "bad", span_m=0.0)


def make_zero_inertia(d):
    write_ftr(d, "bad", ixx_kgm2=0.0)


def make_negative_mach(d):
    write_ftr(d, "bad", mach=-0.1)


def make_unknown_test_type(d):
    write_ftr(d, "bad", test_type="free_to_rol")


def make_wrong_run_id(d):
    _edit_yaml(write_ftr(d, "bad").with_suffix(".yaml"), run_id="other")


BAD_RUNS = {
    "missing_data_file": (make_missing_data, ["bad.yaml", "data file", "found none"]),
    "missing_sidecar": (make_missing_sidecar, ["bad.csv", "sidecar", "found none"]),
    "empty_file": (make_empty, ["bad.csv", "empty file"]),
    "header_only": (make_header_only, ["bad.csv", "header only"]),
    "missing_column": (make_missing_column, ["bad.csv", "column 'cl'", "missing"]),
    "non_numeric": (
        make_non_numeric,
        ["bad.csv", "column 'phi_deg'", "expected numbers", "'abc'", "line 19"],
    ),
    "nan_gaps": (make_nan_gaps, ["bad.csv", "column 'phi_deg'", "41 missing rows", "longest 41"]),
    "decreasing_time": (
        make_decreasing_time,
        ["bad.csv", "column 'time_s'", "strictly increasing", "decrease"],
    ),
    "duplicate_time": (make_duplicate_time, ["bad.csv", "column 'time_s'", "duplicate"]),
    "yaml_syntax": (make_yaml_syntax, ["bad.yaml", "YAML syntax error", "line"]),
    "missing_key": (make_missing_key, ["bad.yaml", "key 'span_m'", "missing"]),
    "wrong_type": (make_wrong_type, ["bad.yaml", "key 'span_m'", "expected a number", "'wide'"]),
    "negative_span": (make_negative_span, ["bad.yaml", "key 'span_m'", "> 0", "-0.6"]),
    "zero_span": (make_zero_span, ["bad.yaml", "key 'span_m'", "> 0", "found 0"]),
    "zero_inertia": (make_zero_inertia, ["bad.yaml", "key 'ixx_kgm2'", "> 0"]),
    "negative_mach": (make_negative_mach, ["bad.yaml", "key 'mach'", ">= 0", "-0.1"]),
    "unknown_test_type": (
        make_unknown_test_type,
        ["bad.yaml", "key 'test_type'", "free_to_roll", "'free_to_rol'"],
    ),
    "run_id_not_stem": (make_wrong_run_id, ["bad.yaml", "key 'run_id'", "'bad'", "'other'"]),
}


@pytest.mark.parametrize("case", list(BAD_RUNS))
def test_bad_run_is_one_line_exit_2_and_batch_goes_on(case, run_dir, config_file, tmp_path):
    make, fragments = BAD_RUNS[case]
    write_ftr(run_dir, "good")
    make(run_dir)
    result = invoke("run", config_file())
    assert result.exit_code == 2, result.output
    lines = error_lines(result)
    assert len(lines) == 1, lines
    assert "Traceback" not in result.output
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
    out = tmp_path / "out"
    assert not (out / "bad").exists()
    assert (out / "good" / "01_ingest.parquet").exists()
    verdicts = pd.read_parquet(out / "verdicts.parquet").set_index("run_id")
    assert verdicts.loc["good", "status"] == "ok"
    assert verdicts.loc["bad", "status"] == "error"
    assert verdicts.loc["bad", "error"] == lines[0].removeprefix("error: ")


def test_short_nan_gaps_are_dropped_and_counted(run_dir, config_file, tmp_path):
    frame = ftr_frame()
    frame.loc[[100, 101, 102, 300], "cl"] = np.nan
    write_ftr(run_dir, "gappy", frame=frame)
    result = invoke("run", config_file())
    assert result.exit_code == 0, result.output
    info = pd.read_parquet(tmp_path / "out" / "gappy" / "01_ingest.parquet")
    assert len(info) == len(frame)  # resampled back onto the uniform grid
    import pyarrow.parquet as pq

    meta = __import__("json").loads(
        pq.read_schema(tmp_path / "out/gappy/01_ingest.parquet").metadata[b"rollpipe"]
    )
    assert meta["scalars"]["sampling"]["n_dropped_missing"] == 4
    assert meta["scalars"]["sampling"]["resampled"] is True
    assert any("dropped 4 rows" in n for n in meta["notes"])


BAD_CONFIGS = {
    "unknown_key": (
        "stages:\n  ingest:\n    polyordr: 4\n",
        ["stages.ingest.polyordr", "unknown key", "did you mean 'polyorder'"],
    ),
    "wrong_type": (
        "stages:\n  ingest:\n    polyorder: five\n",
        ["stages.ingest.polyorder", "expected an integer", "'five'"],
    ),
    "out_of_range": (
        "stages:\n  ingest:\n    diff_window_periods: 7.5\n",
        ["stages.ingest.diff_window_periods", "[0.05, 2]", "7.5"],
    ),
    "unknown_stage": (
        "pipeline:\n  free_to_roll: [ingest, frction]\n",
        ["pipeline.free_to_roll[1]", "unknown stage 'frction'", "did you mean 'friction'"],
    ),
    "unknown_stage_settings": (
        "stages:\n  ingset: {}\n",
        ["stages.ingset", "did you mean 'ingest'"],
    ),
    "top_level_typo": ("jbos: 2\n", ["config.jbos", "did you mean 'jobs'"]),
    "bad_choice": (
        "stages:\n  ingest:\n    differentiator: savgool\n",
        ["differentiator", "did you mean 'savgol'"],
    ),
    "yaml_syntax": ("stages: [\n", ["YAML syntax error"]),
    "renamed_key": (
        "stages:\n  fuzzy_fit:\n    auto_n_se: 2.0\n",
        ["stages.fuzzy_fit.auto_n_se", "no longer a key", "use auto_alpha"],
    ),
    "renamed_gain_key": (
        "stages:\n  discrepancy:\n    n_se: 2.0\n",
        ["stages.discrepancy.n_se", "no longer a key", "use gain_alpha"],
    ),
}


@pytest.mark.parametrize("case", list(BAD_CONFIGS))
def test_bad_config_is_one_line_exit_2(case, run_dir, config_file, tmp_path):
    text, fragments = BAD_CONFIGS[case]
    write_ftr(run_dir, "good")
    path = config_file(text)
    for command in ("run", "validate"):
        result = invoke(command, path)
        assert result.exit_code == 2, result.output
        lines = error_lines(result)
        assert len(lines) == 1, lines
        assert str(path) in lines[0]
        for fragment in fragments:
            assert fragment in lines[0], (fragment, lines[0])
    assert not (tmp_path / "out").exists()


def test_classify_after_ingest_alone_gives_a_verdict(run_dir, config_file, tmp_path):
    write_ftr(run_dir, "good")
    result = invoke("run", config_file("pipeline:\n  free_to_roll: [ingest, classify]\n"))
    assert result.exit_code == 0, result.output
    table = pd.read_parquet(tmp_path / "out" / "verdicts.parquet")
    (row,) = table.itertuples()
    assert row.verdict == "wing_rock", row.verdict_evidence  # a sustained 15 deg, 2 Hz sine
    assert row.verdict_evidence
    assert (tmp_path / "out" / "good" / "02_classify.parquet").exists()


def test_rerun_skips_force_redoes_and_config_change_reruns(run_dir, config_file, tmp_path):
    write_ftr(run_dir, "a")
    write_fo(run_dir, "fo1")
    cfg = config_file()
    art = tmp_path / "out" / "a" / "01_ingest.parquet"
    first = invoke("run", cfg)
    assert first.exit_code == 0, first.output
    mtime = art.stat().st_mtime_ns
    second = invoke("run", cfg)
    assert second.exit_code == 0
    assert "up to date 2" in second.stdout and "stages ran 0" in second.stdout
    assert art.stat().st_mtime_ns == mtime
    third = invoke("run", cfg, "--force")
    assert "stages ran 2" in third.stdout
    changed = config_file("stages:\n  ingest:\n    polyorder: 4\n")
    fourth = invoke("run", changed)
    assert "stages ran 2" in fourth.stdout
    # an edited input file is recomputed too
    write_ftr(run_dir, "a", frame=ftr_frame(seed=3))
    fifth = invoke("run", changed)
    assert "stages ran 1" in fifth.stdout and "up to date 1" in fifth.stdout


def test_runs_out_jobs_and_stage_flags(run_dir, tmp_path, config_file):
    for i in range(3):
        write_ftr(run_dir, f"r{i}", frame=ftr_frame(seed=i))
    out = tmp_path / "elsewhere"
    result = invoke(
        "run",
        config_file(),
        "--runs",
        str(run_dir / "r[01].*"),
        "--out",
        out,
        "--jobs",
        "2",
        "--to",
        "ingest",
    )
    assert result.exit_code == 0, result.output
    v = pd.read_csv(out / "verdicts.csv")
    assert sorted(v["run_id"]) == ["r0", "r1"]
    assert (v["status"] == "ok").all()
    # a later subset keeps the rows already written for the other runs
    result = invoke("run", config_file(), "--runs", str(run_dir / "r2.*"), "--out", out)
    assert result.exit_code == 0
    v = pd.read_csv(out / "verdicts.csv")
    assert sorted(v["run_id"]) == ["r0", "r1", "r2"]
    bad = invoke("run", config_file(), "--from", "frction")
    assert bad.exit_code == 2 and "did you mean 'friction'" in bad.stderr


def test_from_stage_without_earlier_artifacts(run_dir, config_file):
    # with a one-stage pipeline --from ingest is the whole pipeline: it simply runs
    write_ftr(run_dir, "a")
    result = invoke("run", config_file(), "--from", "ingest")
    assert result.exit_code == 0


def test_inspect_and_validate(run_dir, config_file):
    frame = ftr_frame()
    frame.loc[10, "time_s"] += 0.004  # 40 % of a step: irregular
    path = write_ftr(run_dir, "a", frame=frame)
    result = invoke("inspect", path)
    assert result.exit_code == 0, result.output
    assert "free_to_roll" in result.stdout and "resampled" in result.stdout
    assert "phi_deg" in result.stdout
    result = invoke("validate", config_file())
    assert result.exit_code == 0 and "1 of 1 runs valid" in result.stdout
    result = invoke("inspect", run_dir / "nope.csv")
    assert result.exit_code == 2 and "nope" in result.stderr


def test_version_and_entry_point():
    result = invoke("--version")
    assert result.exit_code == 0 and __version__ in result.stdout
    proc = subprocess.run(
        [sys.executable, "-m", "rollpipe", "--version"], capture_output=True, text=True
    )
    assert proc.returncode == 0 and __version__ in proc.stdout


def test_debug_shows_traceback_for_config_error(tmp_path):
    result = invoke("run", tmp_path / "missing.yaml", "--debug")
    assert result.exit_code == 2
    assert "Traceback" in result.stderr
    plain = invoke("run", tmp_path / "missing.yaml")
    assert "Traceback" not in plain.stderr and len(error_lines(plain)) == 1


def test_report_and_plots(run_dir, tmp_path):
    write_ftr(run_dir, "a")
    write_fo(run_dir, "fo1")
    make_missing_column(run_dir)
    cfg = tmp_path / "with_plots.yaml"
    cfg.write_text("runs: [runs/*]\nout: out\n")
    result = invoke("run", cfg)
    assert result.exit_code == 2
    out = tmp_path / "out"
    png = out / "a" / "ingest.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "fo1" / "ingest.png").exists()
    report = (out / "report.md").read_text()
    assert "| a | free_to_roll | ok |" in report
    assert "![ingest](a/ingest.png)" in report
    assert "column 'cl'" in report  # the failed run is listed with its error


def test_no_run_files_is_an_error(tmp_path, config_file):
    (tmp_path / "runs").mkdir()
    for command in ("run", "validate"):
        result = invoke(command, config_file())
        assert result.exit_code == 2
        lines = error_lines(result)
        assert len(lines) == 1 and "config.runs" in lines[0] and "found none" in lines[0]
    result = invoke("run", config_file(), "--runs", str(tmp_path / "nope*"))
    assert result.exit_code == 2 and "--runs" in result.stderr
