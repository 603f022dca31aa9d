"""Bad input of every kind is exit 2 and one stderr line naming the file, never a traceback.

The corpus (tests/io/bad_inputs/, written by its make_corpus.py; docs/RUN_RULES.md):
truncated and empty files, binary data, other encodings and separators, infinities,
huge values, wrong units, undersampling, Parquet damaged at several offsets, YAML bombs
and other broken sidecars. Each case is run through ``rollpipe inspect``; a
hypothesis test does the same on random CSV and YAML content.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from rollpipe.cli import app
from rollpipe.io.metadata import KEYS
from tests.conftest import FTR_META, ftr_frame, write_ftr

CORPUS = Path(__file__).resolve().parent / "bad_inputs"
runner = CliRunner()


def _target(stem: str) -> Path:
    for suffix in (".csv", ".parquet", ".yaml"):
        if (CORPUS / f"{stem}{suffix}").exists():
            return CORPUS / f"{stem}{suffix}"
    raise FileNotFoundError(stem)


STEMS = sorted({p.name.split(".")[0] for p in CORPUS.glob("[0-9][0-9]_*")})


def _assert_one_line_error(result, stem: str) -> None:
    assert result.exit_code == 2, (stem, result.exit_code, result.stderr, result.exception)
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, (stem, lines)
    assert stem in lines[0] and lines[0].startswith("error: "), lines
    assert "Traceback" not in result.stderr + result.stdout


def test_the_corpus_has_at_least_40_cases():
    assert len(STEMS) >= 40, STEMS


@pytest.mark.parametrize("stem", STEMS)
def test_bad_input_is_one_line_exit_2(stem):
    result = runner.invoke(app, ["inspect", str(_target(stem))])
    _assert_one_line_error(result, stem)


def test_validate_reports_each_bad_run_on_one_line(tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text(f"runs: ['{CORPUS}/*']\n")
    result = runner.invoke(app, ["validate", str(cfg)])
    assert result.exit_code == 2 and "Traceback" not in result.stderr
    errors = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(errors) == len(STEMS), errors
    assert all(any(s in line for line in errors) for s in STEMS)


SETTINGS = settings(
    max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


@SETTINGS
@given(content=st.one_of(st.binary(max_size=400), st.text(max_size=400).map(str.encode)))
def test_random_csv_content_is_one_line_exit_2(tmp_path_factory, content):
    d = tmp_path_factory.mktemp("rnd")
    path = write_ftr(d, "rnd_csv")
    path.write_bytes(content)
    _assert_one_line_error(runner.invoke(app, ["inspect", str(path)]), "rnd_csv")


@SETTINGS
@given(body=st.text(alphabet="0123456789.,-+eE \n\tinfa", max_size=300))
def test_random_rows_under_a_valid_header_never_crash(tmp_path_factory, body):
    # random rows may happen to be a valid run: exit 0, or else the one-line exit 2
    d = tmp_path_factory.mktemp("rows")
    path = write_ftr(d, "rnd_rows")
    path.write_text("time_s,phi_deg,cl\n" + body)
    result = runner.invoke(app, ["inspect", str(path)])
    if result.exit_code != 0:
        _assert_one_line_error(result, "rnd_rows")


_values = st.recursive(
    st.none() | st.booleans() | st.floats() | st.integers() | st.text(max_size=20),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=20,
)


@SETTINGS
@given(
    content=st.one_of(
        st.text(max_size=400),
        st.dictionaries(
            st.sampled_from(sorted(KEYS)) | st.text(max_size=10), _values, max_size=12
        ).map(lambda m: yaml.safe_dump(m, allow_unicode=True)),
        st.fixed_dictionaries({}, optional={k: _values for k in FTR_META}).map(
            lambda m: yaml.safe_dump({"run_id": "rnd_yaml", **m})
        ),
    )
)
def test_random_yaml_sidecar_is_one_line_exit_2(tmp_path_factory, content):
    d = tmp_path_factory.mktemp("yml")
    path = write_ftr(d, "rnd_yaml", frame=ftr_frame())
    path.with_suffix(".yaml").write_text(content)
    _assert_one_line_error(runner.invoke(app, ["inspect", str(path)]), "rnd_yaml")
