"""The Python API: the same numbers as the CLI, nothing written in memory, a cheap import,
the README's and the docstrings' examples run."""

from __future__ import annotations

import doctest
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

import rollpipe
import rollpipe.api
from rollpipe.cli import app
from rollpipe.io.artifacts import artifact_name, read_artifact, to_json

ROOT = Path(__file__).resolve().parents[1]
RUN = "ftr_wingrock_a4p85"
STAGES = ["ingest", "friction", "filter", "fuzzy_fit", "derivatives", "classify"]
runner = CliRunner()


def _config(tmp_path: Path, stages=STAGES) -> Path:
    """The API's and the CLI's jobs on the wing-rock run. fuzzy_fit by least squares: these
    tests compare the two paths, whatever the estimator; the README's and the docstrings'
    examples below run the default (and tests/stages/test_estimator.py its numbers)."""
    path = tmp_path / "config.yaml"
    path.write_text(
        f"runs: ['{ROOT}/sample_runs/{RUN}.*']\nout: out\nreport: {{plots: false}}\n"
        f"pipeline:\n  free_to_roll: [{', '.join(stages)}]\n"
        "stages:\n  fuzzy_fit: {estimator: lstsq}\n"
    )
    return path


def _close(a, b, rel=1e-12) -> bool:
    """Equal JSON-like values, floats within ``rel`` (NaN and None alike)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_close(a[k], b[k], rel) for k in a)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_close(x, y, rel) for x, y in zip(a, b, strict=True))
    nan = (None, float("nan"))
    if (a is None or (isinstance(a, float) and math.isnan(a))) and (
        b is None or (isinstance(b, float) and math.isnan(b))
    ):
        return True
    if isinstance(a, int | float) and isinstance(b, int | float) and not isinstance(a, bool):
        return math.isclose(a, b, rel_tol=rel, abs_tol=0.0) or a == b
    return a == b and a not in nan


@pytest.fixture(scope="module")
def cli_out(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("cli")
    result = runner.invoke(app, ["run", str(_config(tmp)), "--out", str(tmp / "out")])
    assert result.exit_code == 0, result.output
    return tmp / "out"


def test_analyze_gives_the_cli_artifacts(cli_out: Path, tmp_path: Path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # nothing may appear here
    cfg = rollpipe.load_config(_config(tmp_path))
    (tmp_path / "config.yaml").unlink()
    frame, meta = rollpipe.read_run(ROOT / "sample_runs" / f"{RUN}.csv", cfg)
    result = rollpipe.analyze(frame, meta, cfg)
    assert list(tmp_path.iterdir()) == []
    assert list(result.frames) == STAGES == list(result.scalars)
    for i, stage in enumerate(STAGES):
        stored, info = read_artifact(cli_out / RUN / artifact_name(i + 1, stage))
        pd.testing.assert_frame_equal(
            result.frames[stage].reset_index(drop=True), stored, check_dtype=False, rtol=1e-12
        )
        assert _close(json.loads(to_json(result.scalars[stage])), info["scalars"]), stage
    assert "model" in result.models["fuzzy_fit"]
    (row,) = pq.read_table(cli_out / "verdicts.parquet").to_pylist()
    assert _close(result.verdict, row)
    assert result.verdict["verdict"] == "wing_rock"


def test_run_returns_the_verdict_table(cli_out: Path, tmp_path: Path):
    table = rollpipe.run(_config(tmp_path), out=tmp_path / "api_out")
    assert isinstance(table, pd.DataFrame)
    pd.testing.assert_frame_equal(table, pd.read_parquet(cli_out / "verdicts.parquet"))
    assert (tmp_path / "api_out" / RUN / artifact_name(6, "classify")).exists()


def _dry(config: Path, out: Path, *extra: str) -> dict[str, tuple[str, str]]:
    result = runner.invoke(app, ["run", str(config), "--out", str(out), "--dry-run", *extra])
    assert result.exit_code == 0, result.output
    assert "nothing written" in result.output
    plan = {}
    for line in result.output.splitlines():
        m = re.match(rf"{RUN}\s+(\S+)\s+(run|skip|reuse)\s+(.*)$", line)
        if m:
            plan[m.group(1)] = (m.group(2), m.group(3).strip())
    return plan


def test_dry_run_writes_nothing_and_says_why(tmp_path: Path):
    config = _config(tmp_path, ["ingest", "friction", "filter"])
    out = tmp_path / "out"
    plan = _dry(config, out)
    assert plan == {s: ("run", "missing artifact") for s in ("ingest", "friction", "filter")}
    assert not out.exists()
    assert runner.invoke(app, ["run", str(config), "--out", str(out)]).exit_code == 0
    before = sorted((p, p.stat().st_mtime_ns) for p in out.rglob("*"))
    assert set(_dry(config, out).values()) == {("skip", "up to date")}
    assert _dry(config, out, "--force")["ingest"] == ("run", "forced")
    config.write_text(config.read_text() + "stages:\n  friction: {method: inertial}\n")
    plan = _dry(config, out)
    assert plan["ingest"] == ("skip", "up to date")
    assert plan["friction"] == ("run", "config changed")
    assert plan["filter"] == ("run", "config changed (earlier stage)")
    assert sorted((p, p.stat().st_mtime_ns) for p in out.rglob("*")) == before


def test_dry_run_sees_a_changed_input(tmp_path: Path):
    runs = tmp_path / "runs"
    runs.mkdir()
    for suffix in (".csv", ".yaml"):
        (runs / f"{RUN}{suffix}").write_bytes(
            (ROOT / "sample_runs" / f"{RUN}{suffix}").read_bytes()
        )
    config = tmp_path / "c.yaml"
    config.write_text(
        "runs: [runs/*]\nreport: {plots: false}\npipeline: {free_to_roll: [ingest]}\n"
    )
    out = tmp_path / "out"
    assert runner.invoke(app, ["run", str(config), "--out", str(out)]).exit_code == 0
    with (runs / f"{RUN}.yaml").open("a") as f:
        f.write("# edited\n")
    assert _dry(config, out) == {"ingest": ("run", "input changed")}


def test_a_changed_code_hash_makes_stages_stale(tmp_path: Path, monkeypatch):
    config = _config(tmp_path, ["ingest", "friction"])
    out = tmp_path / "out"
    assert runner.invoke(app, ["run", str(config), "--out", str(out)]).exit_code == 0
    assert set(_dry(config, out).values()) == {("skip", "up to date")}
    monkeypatch.setattr(rollpipe._version, "_code_hash", "0" * 64)
    assert set(_dry(config, out).values()) == {("run", "code changed")}
    rollpipe.run(config, out=out)
    _, info = read_artifact(out / RUN / artifact_name(2, "friction"))
    assert info["code_hash"] == "0" * 64
    assert set(_dry(config, out).values()) == {("skip", "up to date")}


def test_load_config_from_a_dict_checks_keys():
    cfg = rollpipe.load_config({"pipeline": {"free_to_roll": ["ingest"]}, "jobs": 2})
    assert cfg.jobs == 2 and cfg.pipeline.free_to_roll == ("ingest",)
    with pytest.raises(rollpipe.errors.ConfigError, match=r"stages\.ingest\.polyordr"):
        rollpipe.load_config({"stages": {"ingest": {"polyordr": 3}}})


def test_import_rollpipe_is_cheap():
    code = (
        "import sys, rollpipe; "
        "heavy = [m for m in ('pandas', 'scipy', 'numpy', 'pyarrow', 'rollpipe.api') "
        "if m in sys.modules]; "
        "assert not heavy, heavy; "
        "assert callable(rollpipe.analyze) and 'pandas' in sys.modules; "
        "print(rollpipe.__version__)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == rollpipe.__version__


def test_package_ships_py_typed():
    assert (ROOT / "rollpipe" / "py.typed").exists()
    assert 'rollpipe = ["py.typed"]' in (ROOT / "pyproject.toml").read_text()


def _python_blocks(text: str) -> list[str]:
    """The Python code blocks of the README's "Python API" section."""
    section = text.split("\n## Python API\n", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)


def test_readme_python_examples_run(tmp_path: Path, monkeypatch, capsys):
    blocks = _python_blocks((ROOT / "README.md").read_text(encoding="utf-8"))
    assert blocks, "the README has a Python API section with code"
    (tmp_path / "sample_runs").symlink_to(ROOT / "sample_runs")
    monkeypatch.chdir(tmp_path)
    for block in blocks:
        exec(compile(block, "README.md", "exec"), {})
    printed = capsys.readouterr().out
    assert "wing_rock" in printed and "up to date" in printed
    assert (tmp_path / "out" / "api" / "verdicts.parquet").exists()


def test_docstring_examples_run(monkeypatch):
    monkeypatch.chdir(ROOT)  # the examples read sample_runs/
    failed, attempted = doctest.testmod(rollpipe.api, optionflags=doctest.ELLIPSIS)
    assert attempted > 10 and failed == 0


def test_dry_run_names_an_unreadable_run(tmp_path: Path):
    runs = tmp_path / "runs"
    runs.mkdir()
    (runs / "bad.csv").write_text("time_s,phi_deg,cl\n")
    sidecar = (ROOT / "sample_runs" / f"{RUN}.yaml").read_text()
    (runs / "bad.yaml").write_text(sidecar.replace(RUN, "bad"))
    config = tmp_path / "c.yaml"
    config.write_text("runs: [runs/*]\nreport: {plots: false}\n")
    result = runner.invoke(app, ["run", str(config), "--out", str(tmp_path / "out"), "--dry-run"])
    assert result.exit_code == 2
    assert re.search(r"^bad\s+-\s+error\s+.*bad\.csv", result.output, flags=re.M), result.output
    assert "1 run unreadable" in result.output
    assert not (tmp_path / "out").exists()


def test_dry_run_lists_the_group_stages_and_why(tmp_path: Path):
    """A forced-oscillation series: its group stages run where the artifact is missing,
    are up to date after a run, and run again when a member run would (its input
    changed)."""
    runs = tmp_path / "runs"
    runs.mkdir()
    for f in ("1.0", "2.0"):
        for ext in ("csv", "yaml"):
            src = ROOT / "sample_runs" / f"fo_sway_a25_f{f}hz.{ext}"
            (runs / src.name).write_bytes(src.read_bytes())
    config = tmp_path / "c.yaml"
    config.write_text(
        "runs: [runs/*]\nreport: {plots: false}\npipeline:\n  forced_oscillation: "
        "[ingest, frequency_response, atf_fit, compare]\n"
    )
    out = tmp_path / "out"
    groups = lambda: [e for e in rollpipe.api.plan(config, out=out) if "/" in e.run_id]  # noqa: E731
    first = groups()
    assert {e.stage for e in first} == {"atf_fit", "compare"}
    assert {(e.action, e.reason) for e in first} == {("run", "missing artifact")}
    assert all(e.run_id.startswith("series/") for e in first)
    rollpipe.api.run(config, out=out)
    assert {(e.action, e.reason) for e in groups()} == {("skip", "up to date")}
    csv = runs / "fo_sway_a25_f1.0hz.csv"
    csv.write_text(csv.read_text().replace("\n0.0", "\n0.0000", 1))
    again = groups()
    assert {e.action for e in again} == {"run"}
    assert all(e.reason.startswith("member run(s) change: fo_sway_a25_f1.0hz") for e in again)
