"""docs/VALIDATION.md's section of the loop's decision suite (tools/validate_loop.py).

Between its own markers, like the fuzzy grid's; the rows go to ``validation_loop_runs.csv``.
"""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import numpy as np

from tools import _grid
from tools.validate_loop import outcome, within

BEGIN = "<!-- validate_loop: begin (written by tools/validate_loop.py) -->"
END = "<!-- validate_loop: end -->"
RIGHT_RATE = 0.90
CLEAN_RATE = 0.05
TOL = 0.25


def _group(rows: list[dict], *keys: str) -> dict[tuple, list[dict]]:
    out: dict[tuple, list[dict]] = {}
    for r in rows:
        out.setdefault(tuple(r[k] for k in keys), []).append(r)
    return out


def effect_lines(rows: list[dict]) -> tuple[list[str], int, int]:
    """The effect table, and (groups passing, groups)."""
    lines = [
        "| run type | effect | truth | runs | right | wrong | none | other | within 25 % |"
        " median value / truth | estimator ml | scored by innovations |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    n_pass = n_groups = 0
    eff = [r for r in rows if r["effect"] != "none"]
    for (run_type, effect), grp in sorted(_group(eff, "run_type", "effect").items()):
        for (value,), sub in sorted(_group(grp, "truth_value").items()):
            c = Counter(outcome(r) for r in sub)
            labels = {k: v for k, v in c.items() if k not in ("right", "wrong", "none")}
            other = ", ".join(f"{k} {v}" for k, v in sorted(labels.items())) or "0"
            ratios = [float(r["cause_value"]) / value for r in sub if outcome(r) == "right"]
            med = f"{np.median(ratios):.2f}" if ratios else "-"
            lines.append(
                f"| {run_type} | {effect} | {value:.3g} | {len(sub)} | {c['right']} |"
                f" {c['wrong']} | {c['none']} | {other} | {sum(within(r, TOL) for r in sub)} |"
                f" {med} | {sum(r.get('estimator') == 'ml' for r in sub)} |"
                f" {sum(r.get('loop_score') == 'innovations' for r in sub)} |"
            )
        right = sum(outcome(r) == "right" for r in grp)
        close = sum(within(r, TOL) for r in grp)
        ok = right >= RIGHT_RATE * len(grp) and close >= RIGHT_RATE * len(grp)
        n_pass += ok
        n_groups += 1
        lines.append(
            f"| **{run_type}** | **{effect}, both** | | {len(grp)} | {right} |"
            f" | | | {close} | | {'passes' if ok else '**fails**'} | |"
        )
    return lines, n_pass, n_groups


def clean_lines(rows: list[dict]) -> tuple[list[str], int, int]:
    clean = [r for r in rows if r["effect"] == "none"]
    lines = [
        "| run type | runs | none | a rig cause named | other labels | estimator ml |",
        "|---|---|---|---|---|---|",
    ]
    for (run_type,), grp in sorted(_group(clean, "run_type").items()):
        c = Counter(outcome(r) for r in grp)
        other = {k: v for k, v in c.items() if k not in ("none", "wrong")}
        lines.append(
            f"| {run_type} | {len(grp)} | {c['none']} | {c['wrong']} |"
            f" {', '.join(f'{k} {v}' for k, v in sorted(other.items())) or '-'} |"
            f" {sum(r.get('estimator') == 'ml' for r in grp)} |"
        )
    alarms = sum(outcome(r) != "none" for r in clean)
    return lines, alarms, len(clean)


def section(rows: list[dict], cmd: str) -> str:
    eff, n_pass, n_groups = effect_lines(rows)
    clean, alarms, n_clean = clean_lines(rows)
    rate = alarms / n_clean if n_clean else math.nan
    lines = [
        BEGIN,
        "",
        "## The loop's decisions on hidden rig effects and clean runs (issue 13)",
        "",
        f"Written by `{cmd}` ({len(rows)} runs). Runs, effects and criteria are in",
        "`tools/validate_loop.py`'s docstring: the whole chain of configs/example.yaml on the",
        "sample runs' specification with an ideal rig and one effect added. right: the",
        "effect named; wrong: another rig cause named; other: confounded, not_identifiable,",
        "unexplained or an error; within 25 %: named right with its parameter within 25 %",
        "of the truth.",
        "",
        *eff,
        "",
        f"Effect groups passing (>= {RIGHT_RATE:.0%} right and within 25 %): {n_pass}/{n_groups}.",
        "",
        "Clean runs (nothing hidden):",
        "",
        *clean,
        "",
        f"Clean runs with a cause other than `none`: {alarms}/{n_clean} ({rate:.0%}; the"
        f" criterion: at most {CLEAN_RATE:.0%}).",
        "",
        END,
    ]
    return "\n".join(lines) + "\n"


def write(rows: list[dict], out: Path, cmd: str) -> str:
    import pandas as pd

    text = section(rows, cmd)
    _grid.replace_section(out, BEGIN, END, text)
    pd.DataFrame(rows).sort_values(["case", "truth_value", "seed"]).to_csv(
        out.with_name("validation_loop_runs.csv"), index=False
    )
    return text
