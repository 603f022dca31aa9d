"""tools/validate_loop.py (issue 13's decision suite): the runs it builds carry the
effect and an otherwise ideal rig, and its report's criteria can fail."""

from __future__ import annotations

import math

import pytest

from tools import validate_loop as L
from tools import validate_loop_report as report


def _case(run_type: str, effect: str, value: float = math.nan) -> L.Case:
    (case,) = [
        c
        for c in L.cases()
        if c.run_type == run_type and c.effect == effect and (effect == "none" or c.value == value)
    ]
    return case


def test_the_runs_have_an_ideal_rig_and_exactly_their_effect():
    from rollpipe.sim import parse_spec

    (run,) = parse_spec(L.spec_of(_case("stable", "bearing_friction", 6e-4), 3), "t")
    assert run.rig.bearing_mu * run.rig.bearing_radius_m == pytest.approx(6e-4)
    assert run.rig.viscous_nms == 0.0 and run.effects.inertia_error.fraction == 0.0
    (run,) = parse_spec(L.spec_of(_case("wing rock", "inertia_error", 1.3), 3), "t")
    assert run.rig.bearing_mu == 0.0
    # the loop's ixx_ratio is true / stated; the simulator states (1 + fraction) x true
    assert 1.0 / (1.0 + run.effects.inertia_error.fraction) == pytest.approx(1.3)
    (run,) = parse_spec(L.spec_of(_case("wing drop", "none"), 3), "t")
    assert run.rig.bearing_mu == 0.0 and run.effects.time_skew.balance_delay_s == 0.0
    assert run.effects.turbulence.rms_cl == pytest.approx(7e-4)
    assert run.seed == 40_003


def _row(case: L.Case, cause: str, value: float | None, seed: int) -> dict:
    return {
        "case": case.name,
        "run_type": case.run_type,
        "effect": case.effect,
        "truth_value": case.value,
        "seed": seed,
        "status": "ok",
        "cause": cause,
        "cause_value": value,
        "estimator": "ml",
    }


def test_outcomes_and_the_criteria_can_fail():
    bf = [c for c in L.cases() if c.run_type == "stable" and c.effect == "bearing_friction"]
    rows = []
    for c in bf:  # 9 of 10 right, one of them 30 % off: 80 % within 25 % -> fails
        rows += [_row(c, "bearing_friction", c.value * 1.1, s) for s in range(4)]
        rows.append(_row(c, "inertia_error", 0.9, 4))
    rows[0]["cause_value"] = bf[0].value * 1.3
    clean = _case("stable", "none")
    rows += [_row(clean, "none", None, s) for s in range(19)] + [_row(clean, "time_skew", 0.01, 19)]
    assert [L.outcome(r) for r in rows[3:5]] == ["right", "wrong"]
    assert not L.within(rows[0]) and L.within(rows[1])
    text = report.section(rows, "cmd")
    assert (
        "**fails**" in text and "Effect groups passing (>= 90% right and within 25 %): 0/1" in text
    )
    assert "1/20 (5%" in text
    rows[0]["cause_value"] = bf[0].value  # now 8/10 within: still below 90 %
    assert "0/1" in report.section(rows, "cmd")
    for r in rows[:10]:
        if r["cause"] == "inertia_error":
            r.update(cause="bearing_friction", cause_value=r["truth_value"])
    assert "1/1" in report.section(rows, "cmd")
