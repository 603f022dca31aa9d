"""Stage contracts: what each stage needs is declared, checked when the config loads,
and true of the artifacts the stages write."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest
import yaml
from typer.testing import CliRunner

from rollpipe.cli import app
from rollpipe.config import load_config
from rollpipe.errors import ConfigError
from rollpipe.io.artifacts import read_artifact_info
from rollpipe.pipeline import run_pipeline
from rollpipe.stages import CANONICAL_ORDER, REGISTRY, check_contracts

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "sample_runs"

#: impossible pipelines -> (stage refused, what the message must name)
IMPOSSIBLE = {
    "discrepancy without a model": (
        {"free_to_roll": ["ingest", "discrepancy"]},
        {},
        "pipeline.free_to_roll[1]: stage 'discrepancy' needs the fitted model "
        "'fuzzy_model:cl_balance' (from fuzzy_fit)",
    ),
    "derivatives without a model": (
        {"free_to_roll": ["ingest", "friction", "filter", "derivatives"]},
        {},
        "pipeline.free_to_roll[3]: stage 'derivatives' needs the fitted model 'fuzzy_model' "
        "(from fuzzy_fit)",
    ),
    "corrected target without friction": (
        {"free_to_roll": ["ingest", "filter", "fuzzy_fit"]},
        {"filter": {"target": "cl_corr"}},
        "pipeline.free_to_roll[1]: stage 'filter' needs column 'cl_corr' (from friction)",
    ),
    "discrepancy on a model of cl_corr": (
        {"free_to_roll": ["ingest", "friction", "filter", "fuzzy_fit", "discrepancy"]},
        {"fuzzy_fit": {"target": "cl_corr"}},
        "stage 'discrepancy' needs the fitted model 'fuzzy_model:cl_balance' (from fuzzy_fit, "
        "whose configuration here does not give it)",
    ),
    "atf_fit without frequency responses": (
        {"forced_oscillation": ["ingest", "atf_fit"]},
        {},
        "pipeline.forced_oscillation[1]: stage 'atf_fit' needs scalar 'fr' "
        "(from frequency_response)",
    ),
    "compare without the transfer function": (
        {"forced_oscillation": ["ingest", "frequency_response", "compare"]},
        {},
        "pipeline.forced_oscillation[2]: stage 'compare' needs the fitted model 'atf' "
        "(from atf_fit)",
    ),
}


def _write(tmp: Path, pipeline: dict, stages: dict) -> Path:
    path = tmp / "c.yaml"
    data = {"runs": [str(SAMPLES / "ftr_wingrock_a4p85.csv")], "out": "out", "pipeline": pipeline}
    if stages:
        data["stages"] = stages
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("case", sorted(IMPOSSIBLE))
def test_impossible_pipeline_refused_at_load(tmp_path, case):
    pipeline, stages, expected = IMPOSSIBLE[case]
    path = _write(tmp_path, pipeline, stages)
    with pytest.raises(ConfigError, match="needs") as err:
        load_config(path)
    assert expected in str(err.value)
    for command in (["validate", str(path)], ["run", str(path), "--out", str(tmp_path / "o")]):
        result = CliRunner().invoke(app, command)
        lines = [x for x in result.stderr.splitlines() if x.strip()]
        assert result.exit_code == 2, result.output
        assert len(lines) == 1 and expected in lines[0], lines
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_the_canonical_pipelines_and_bundled_configs_load():
    for config in sorted((ROOT / "configs").glob("*.yaml")):
        load_config(config)
    for test_type, order in CANONICAL_ORDER.items():  # every stage at its defaults
        check_contracts(order, "pipeline", test_type, lambda n: REGISTRY[n].config_cls())


@pytest.fixture(scope="module")
def demo_outputs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("contracts")
    path = tmp / "c.yaml"
    runs = [str(SAMPLES / "ftr_wingrock_a4p85.csv"), str(SAMPLES / "fo_*")]
    pipeline = {t: list(o) for t, o in CANONICAL_ORDER.items()}
    pipeline["free_to_roll"].remove("campaign_fit")  # one run: no campaign
    path.write_text(
        yaml.safe_dump(
            {"runs": runs, "out": "out", "pipeline": pipeline, "report": {"plots": False}}
        )
    )
    report = run_pipeline(load_config(path))
    assert report.exit_code == 0
    return tmp / "out", pipeline


def test_declared_provisions_are_in_the_artifacts(demo_outputs):
    """What a stage says it gives is in what it wrote (columns, scalars, saved models),
    and the columns it says it needs were in the frame it received."""
    out, pipeline = demo_outputs
    for run_id, test_type in (
        ("ftr_wingrock_a4p85", "free_to_roll"),
        ("fo_sway_a25_f1.0hz", "forced_oscillation"),
    ):
        received: set[str] = set()
        for i, name in enumerate(n for n in pipeline[test_type] if REGISTRY[n].level == "run"):
            spec = REGISTRY[name]
            path = out / run_id / f"{i + 1:02d}_{name}.parquet"
            info = read_artifact_info(path)
            gives = spec.gives(spec.config_cls(), test_type)
            columns = set(pq.read_schema(path).names)
            assert set(gives.columns) <= columns, (name, set(gives.columns) - columns)
            assert set(gives.scalars) <= set(info["scalars"]), (name, gives.scalars)
            if gives.models:  # fitted models are saved beside the artifact
                assert info["objects"], name
            if i:  # what it needs was in the frame it received
                needs = spec.needs(spec.config_cls(), test_type)
                assert set(needs.columns) <= received, (name, set(needs.columns) - received)
            received = columns
    verdicts = pd.read_parquet(out / "verdicts.parquet")
    assert (verdicts["status"] == "ok").all()


def test_each_verdict_column_has_one_declared_source():
    """The verdict row is filled from declared fields: one stage per column and test type."""
    from rollpipe.verdicts import CONDITIONS, SCHEMA

    for order in CANONICAL_ORDER.values():
        seen: dict[str, str] = {}
        for name in order:
            for column in REGISTRY[name].verdict:
                assert column in SCHEMA, (name, column)
                assert column not in seen, f"{column}: declared by {seen.get(column)} and {name}"
                seen[column] = name
    declared = {c for spec in REGISTRY.values() for c in spec.verdict}
    # what no stage declares is filled by the pipeline itself (or left null)
    assert set(SCHEMA) - declared == {"run_id", "test_type", "status", "error", *CONDITIONS}
