"""docs/VALIDATION.md holds three reports written by three tools: part 1's grid rewrites
the file and must keep the other two sections (the fuzzy grid's and the loop suite's)."""

from __future__ import annotations

from tools import validate_fuzzy_report, validate_loop_report, validate_ml


def test_part_one_keeps_the_other_sections():
    fuzzy = f"{validate_fuzzy_report.BEGIN}\nfuzzy body\n{validate_fuzzy_report.END}"
    loop = f"{validate_loop_report.BEGIN}\nloop body\n{validate_loop_report.END}"
    kept = validate_ml.kept_sections("old part 1\n\n" + fuzzy + "\n\n" + loop + "\n")
    assert "old part 1" not in kept
    assert kept.index("fuzzy body") < kept.index("loop body")
    assert kept.endswith(validate_loop_report.END + "\n")
    assert validate_ml.kept_sections("part 1 only\n") == ""


def test_a_section_is_replaced_in_place(tmp_path):
    from tools import _grid

    out = tmp_path / "V.md"
    out.write_text(f"top\n{validate_loop_report.BEGIN}\nold\n{validate_loop_report.END}\ntail\n")
    new = f"{validate_loop_report.BEGIN}\nnew\n{validate_loop_report.END}\n"
    _grid.replace_section(out, validate_loop_report.BEGIN, validate_loop_report.END, new)
    assert out.read_text() == f"top\n{new}tail\n"
