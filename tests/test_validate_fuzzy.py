"""tools/validate_fuzzy_ml.py's report and grid runner (issue 12): the criteria can fail,
rows without a target are left out, the section is replaced in place, a journal resumes."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tools import _grid, validate_fuzzy_report
from tools.validate_fuzzy_ml import CELLS, Cell


def _rows(cell: Cell, n: int, bias: float, rng, k_true=0.0125, d_true=-0.25, se=0.03):
    rows = []
    for seed in range(n):
        d = d_true * (1 + bias) + se * rng.standard_normal()
        k = k_true + 0.0008 * rng.standard_normal()
        rows.append(
            {
                "cell": cell.name,
                "seed": seed,
                "status": "ok",
                "K_true": k_true,
                "D_true": d_true,
                "K": k,
                "D": d,
                "K_se": 0.0008,
                "D_se": se,
                "K_crb": 0.0008,
                "D_crb": se,
                "K_ls": 0.8 * k_true,
                "D_ls": 0.05,
                "K_auto": k,
                "D_auto": d,
                "K_oracle": k,
                "D_oracle": d,
                "auto": "ml",
            }
        )
    return rows


def test_an_unbiased_cell_passes_and_a_biased_or_unfitted_one_does_not():
    rng = np.random.default_rng(0)
    cell = CELLS[0]
    good = validate_fuzzy_report.summary(_rows(cell, 40, 0.0, rng), cell)
    assert validate_fuzzy_report.passes(good, "ml") and validate_fuzzy_report.passes(good, "auto")
    biased = validate_fuzzy_report.summary(_rows(cell, 40, -0.3, rng), cell)
    assert not validate_fuzzy_report.passes(biased, "ml")
    rows = _rows(cell, 40, 0.0, rng)
    for r in rows[:10]:
        r["status"] = "misfit: x"
    assert not validate_fuzzy_report.passes(validate_fuzzy_report.summary(rows, cell), "ml")


def test_a_barrier_never_crossed_is_left_out_of_the_stiffness_only():
    rng = np.random.default_rng(1)
    cell = CELLS[3]
    rows = _rows(cell, 20, 0.0, rng, k_true=-0.011)
    for r in rows[:5]:
        r["K_true"] = math.nan
        r["K"] = 0.5  # far off: would fail the cell were it scored
    s = validate_fuzzy_report.summary(rows, cell)
    assert s["n_K"] == 15 and s["n_D"] == 20
    assert validate_fuzzy_report.passes(s, "ml")


def test_the_section_is_replaced_between_its_markers(tmp_path):
    rng = np.random.default_rng(2)
    out = tmp_path / "VALIDATION.md"
    out.write_text("# part 1\n\ntext above\n")
    cells = [CELLS[0], CELLS[6]]
    rows = _rows(CELLS[0], 10, 0.0, rng) + _rows(CELLS[6], 10, 0.0, rng)
    validate_fuzzy_report.write(rows, cells, out, "cmd one")
    validate_fuzzy_report.write(rows, cells, out, "cmd two")
    text = out.read_text()
    assert text.startswith("# part 1\n\ntext above\n")
    assert text.count(validate_fuzzy_report.BEGIN) == 1 and "cmd two" in text
    assert "cmd one" not in text
    assert (tmp_path / "validation_fuzzy_runs.csv").exists()
    assert (tmp_path / "validation_fuzzy.png").stat().st_size > 1000


def _square(x: int) -> dict:
    return {"x": x, "y": x * x}


def test_the_grid_runner_resumes_from_its_journal_and_drops_rows_of_other_code(tmp_path):
    journal = tmp_path / "j.jsonl"
    rows = _grid.run_grid(_square, [1, 2, 3], lambda t: t, "a", 1, journal, progress=False)
    assert sorted(r["y"] for r in rows) == [1, 4, 9]
    lines = journal.read_text().splitlines()
    assert len(lines) == 3
    # a second call runs nothing new: the journal's rows come back
    journal.write_text("\n".join(lines[:2]) + "\n")  # as if stopped after two rows
    again = _grid.run_grid(_square, [1, 2, 3], lambda t: t, "a", 1, journal, progress=False)
    assert sorted(r["y"] for r in again) == [1, 4, 9]
    assert len(journal.read_text().splitlines()) == 3
    # another source stamp: every row is made again
    other = _grid.run_grid(_square, [1, 2], lambda t: t, "b", 1, journal, progress=False)
    assert {r["source"] for r in other} == {"b"} and len(other) == 2
    assert all(json.loads(x)["source"] == "b" for x in journal.read_text().splitlines())


@pytest.mark.slow
def test_one_grid_run_of_the_short_release_cell():
    """The whole chain on one short run: least squares has the damping's sign wrong, the
    correction and the oracle come within 3 of their SEs of the truth."""
    from tools import validate_fuzzy_ml

    (cell,) = [c for c in CELLS if c.name == "release, 20 s"]
    row = validate_fuzzy_ml.one((cell, 0))
    assert row["D_ls"] > 0 > row["D_true"]
    assert row["status"] == "ok"
    assert abs(row["D"] - row["D_true"]) < 3 * row["D_se"]
    assert abs(row["D_oracle"] - row["D_true"]) < 3 * row["D_crb"]
    # the local correction and its oracle on the same run (knots: the ends and the well)
    assert row["loc_status"] == "ok" and len(row["knots_deg"]) >= 2
    assert abs(row["loc_D"] - row["D_true"]) < 3 * row["loc_D_se"]
    assert row["loc_oracle_D_se"] >= 0.9 * row["D_crb"]  # a freer shape cannot bound tighter


def _local(rows, bias: float, rng, se_k=0.002, se_d=0.02):
    """The local estimator's columns on ``rows``: errors drawn at the local bound."""
    for r in rows:
        r.update(
            loc_status="ok",
            loc_K=r["K_true"] + se_k * rng.standard_normal(),
            loc_D=r["D_true"] * (1 + bias) + se_d * rng.standard_normal(),
            loc_K_se=se_k,
            loc_D_se=se_d,
            loc_oracle_K=r["K_true"],
            loc_oracle_D=r["D_true"],
            loc_oracle_K_se=se_k,
            loc_oracle_D_se=se_d,
        )
    return rows


def test_the_local_correction_is_scored_against_its_own_bound():
    """Errors at the local bound pass against it (and fail against a bound 4x tighter,
    the uniform oracle's kind); a biased local estimate fails; the table is written."""
    rng = np.random.default_rng(4)
    cell = CELLS[0]
    rows = _local(_rows(cell, 40, 0.0, rng), 0.0, rng)
    s = validate_fuzzy_report.local_summary(rows, cell)
    assert validate_fuzzy_report.passes_local(s)
    assert s["cov_D"] > 0.85 and abs(s["rel_K"] - 0.002 / 0.0125) < 1e-9
    tight = [{**r, "loc_oracle_K_se": 0.0005} for r in rows]
    assert not validate_fuzzy_report.passes_local(validate_fuzzy_report.local_summary(tight, cell))
    biased = _local(_rows(cell, 40, 0.0, rng), -0.3, rng)
    assert not validate_fuzzy_report.passes_local(validate_fuzzy_report.local_summary(biased, cell))
    text = "\n".join(validate_fuzzy_report.local_lines(rows, [cell]))
    assert "Local correction" in text and f"| {cell.name} | 40 (40) |" in text
    assert validate_fuzzy_report.local_lines(_rows(cell, 5, 0.0, rng), [cell]) == []
