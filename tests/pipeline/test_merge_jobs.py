"""``rollpipe merge --jobs N``: the group stages on N worker processes give what the
serial merge gives, and a group whose worker dies becomes an error, not a lost merge."""

from __future__ import annotations

import functools
import shutil
from pathlib import Path

import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

import rollpipe.pipeline.groups as groups
from rollpipe.cli import app
from rollpipe.config import load_config
from rollpipe.pipeline import merge_outputs, run_one
from tests.pipeline._workers import die_on_group

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "sample_runs"
CONFIG = (
    "runs: [runs/*]\nout: out\nreport:\n  plots: false\n"
    "pipeline:\n  forced_oscillation: [ingest, frequency_response, atf_fit]\n"
)
FREQS = ("0.5", "1.0", "2.0")


def _series(run_dir: Path, series: tuple[str, ...]) -> list[Path]:
    """Copies of three sample forced-oscillation runs per series id."""
    files = []
    for sid in series:
        for f in FREQS:
            src = f"fo_sway_a25_f{f}hz"
            run_id = f"{sid}_f{f}"
            meta = yaml.safe_load((SAMPLES / f"{src}.yaml").read_text())
            meta.update(run_id=run_id, series_id=sid)
            shutil.copyfile(SAMPLES / f"{src}.csv", run_dir / f"{run_id}.csv")
            (run_dir / f"{run_id}.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))
            files.append(run_dir / f"{run_id}.csv")
    return files


@pytest.fixture
def batch(tmp_path: Path):
    """Factory: a config and run-one's row files of two series in a new output folder."""
    run_dir = tmp_path / "runs"
    run_dir.mkdir()
    files = _series(run_dir, ("s0", "s1"))
    config = tmp_path / "config.yaml"
    config.write_text(CONFIG)
    cfg = load_config(config)

    def make(name: str) -> Path:
        out = tmp_path / name
        for f in files:
            run_one(cfg, f, out)
        return out

    return cfg, config, make


def _group_tables(out: Path) -> dict[str, pd.DataFrame]:
    return {
        p.relative_to(out).as_posix(): pd.read_parquet(p)
        for p in sorted(out.glob("*/*.parquet"))
        if not p.parent.name.startswith(("s0_", "s1_"))  # the runs' own folders
    }


def test_merge_with_two_jobs_gives_the_serial_merges_table_and_groups(batch):
    cfg, config, make = batch
    serial, parallel = make("serial"), make("parallel")
    one = merge_outputs(cfg, serial, jobs=1)
    result = CliRunner().invoke(app, ["merge", str(config), "--out", str(parallel), "--jobs", "2"])
    assert result.exit_code == 0, result.output
    assert [g.group_id for g in one.groups] == ["s0", "s1"]
    pd.testing.assert_frame_equal(
        pd.read_parquet(serial / "verdicts.parquet"), pd.read_parquet(parallel / "verdicts.parquet")
    )
    a, b = _group_tables(serial), _group_tables(parallel)
    assert len(a) == 2 and a.keys() == b.keys()
    for name in a:
        pd.testing.assert_frame_equal(a[name], b[name])


@pytest.mark.parametrize("method", ["spawn", "fork"])
def test_a_group_whose_worker_dies_is_an_error_and_the_others_go_on(batch, monkeypatch, method):
    cfg, _, make = batch
    out = make("out")
    monkeypatch.setattr(groups, "run_group", functools.partial(die_on_group, "s1"))
    monkeypatch.setattr("rollpipe.pipeline.pool.START_METHOD", method)
    report = merge_outputs(cfg, out, jobs=2)
    lost = {g.group_id: g for g in report.groups}
    assert "died twice" in lost["s1"].error and lost["s1"].error_kind == "internal"
    assert not lost["s0"].error
    rows = pd.read_parquet(out / "verdicts.parquet").set_index("run_id")
    assert (rows.loc[[f"s1_f{f}" for f in FREQS], "status"] == "error").all()
    assert (rows.loc[[f"s0_f{f}" for f in FREQS], "status"] == "ok").all()
    assert report.exit_code == 1


def test_up_to_date_groups_are_reused_here_not_sent_to_workers(batch, monkeypatch):
    """A second merge of an unchanged folder reuses both groups in the merge process (a
    worker would only pay its start-up) and writes the same table."""
    cfg, _, make = batch
    out = make("out")
    first = merge_outputs(cfg, out, jobs=2)
    table = pd.read_parquet(out / "verdicts.parquet")

    def no_pool(*args, **kwargs):  # noqa: ANN002, ANN003
        raise AssertionError("a local pool was used for groups that only reuse")

    monkeypatch.setattr("rollpipe.pipeline.pool.LocalPool.map", no_pool)
    again = merge_outputs(cfg, out, jobs=2)
    assert [g.group_id for g in again.groups] == [g.group_id for g in first.groups]
    assert all(not g.error for g in again.groups)
    pd.testing.assert_frame_equal(pd.read_parquet(out / "verdicts.parquet"), table)
