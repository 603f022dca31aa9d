"""The true roll acceleration ``pdot_rad_s2`` of the truth series (rig equation, not a
derivative of the motion)."""

from __future__ import annotations

import numpy as np
import pytest

from rollpipe.physics.rig import rig_loads
from rollpipe.sim import presets, simulate_run
from rollpipe.sim.ftr import TrueMotion, rig_from_spec, true_motion
from rollpipe.sim.spec import parse_spec

TURB_2 = {"turbulence": {"rms_cl": 3e-4, "bandwidth_hz": 8.0, "shape": "second_order"}}


def _run(effects: dict | None = None, **rig):  # noqa: ANN202
    spec = presets.ftr_spec(
        "x", effects=effects or {}, duration_s=12.0, initial={"phi_deg": 10.0}, rig=rig
    )
    return parse_spec({"runs": [spec]}, "t.yaml")[0]


def _fd4(p: np.ndarray, h: float) -> np.ndarray:
    """Fourth-order central difference (NaN at the two ends)."""
    out = np.full_like(p, np.nan)
    out[2:-2] = (p[:-4] - 8 * p[1:-3] + 8 * p[3:-1] - p[4:]) / (12 * h)
    return out


def _smooth(mo: TrueMotion) -> np.ndarray:
    """Fine nodes at least 3 steps from a stick, a rate reversal or a roll-stop impact."""
    r = mo.res
    s = np.sign(r.p_fine)
    events = r.stuck_fine | np.r_[False, s[1:] != s[:-1]]
    for t_imp, _ in r.stop_impacts:
        events[int(round((t_imp - r.t_fine[0]) / r.step_s))] = True
    ok = ~np.convolve(events, np.ones(7), "same").astype(bool)
    ok[:3] = ok[-3:] = False
    return ok


# rate reversals and roll-stop impacts (wing rock into a 15 deg stop); long sticks (a
# sticky bearing); smooth second-order turbulence in the forcing
CASES = {
    "impacts": ({}, {"roll_stop_deg": 15.0}, 1e-5),
    "sticking": ({}, {"bearing_mu": 0.02}, 1e-5),
    "turbulence": (TURB_2, {}, 1e-2),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_pdot_equals_a_high_order_difference_of_the_true_rate(case):
    effects, rig, tol = CASES[case]
    mo = true_motion(_run(effects, **rig))
    r = mo.res
    ok = _smooth(mo)
    assert ok.mean() > 0.02
    if case == "impacts":
        assert len(r.stop_impacts) > 10
    if case == "sticking":
        assert 0.1 < r.stuck_fine.mean() < 0.99
        assert np.all(mo.pdot_fine[r.stuck_fine] == 0.0)
    fd = _fd4(r.p_fine, r.step_s)
    scale = np.abs(mo.pdot_fine).max()
    err = np.abs(fd[ok] - mo.pdot_fine[ok])
    assert err.max() < tol * scale
    if case == "turbulence":  # the forcing is in it: without it, far off
        no_turb = mo.pdot_fine - mo.rig.moment_scale_nm * mo.turbulence_fine / mo.rig.ixx_kgm2
        assert np.abs(fd[ok] - no_turb[ok]).max() > 5 * tol * scale


def test_truth_series_pdot_is_the_rig_equation_on_the_balance_reading():
    """Series pdot = (qSb cl_balance_true - T_f) / Ixx (true Ixx), 0 while stuck, with
    cl_balance_true the noise-free balance column and T_f from the true motion."""
    run = _run({**TURB_2, "inertia_error": {"fraction": 0.1}}, bearing_mu=0.012)
    frame, meta, truth = simulate_run(run)
    rig = rig_from_spec(run)
    s = truth["totals"]["series"]
    rows = np.searchsorted(frame["time_s"].to_numpy(), s["time_s"])
    cl_balance_true = frame["cl"].to_numpy()[rows]
    phi = np.radians(s["phi_deg"])
    p = np.asarray(s["p_hat"]) / rig.b_over_2v
    stuck = p == 0.0
    assert 0 < stuck.sum() < stuck.size
    tf = rig_loads(phi, p, stuck, rig)["friction_nm"]
    expected = np.where(stuck, 0.0, (rig.moment_scale_nm * cl_balance_true - tf) / rig.ixx_kgm2)
    pdot = np.asarray(s["pdot_rad_s2"])
    assert truth["true_parameters"]["ixx_kgm2"] == rig.ixx_kgm2 != meta["ixx_kgm2"]
    np.testing.assert_allclose(pdot, expected, rtol=2e-5, atol=2e-5 * np.abs(expected).max())
    assert np.all(pdot[stuck] == 0.0)
    # and it is the fine-grid value at the output samples, rounded as the series is
    mo = true_motion(run)
    fine_rows = rows * mo.res.substeps
    np.testing.assert_allclose(pdot, mo.pdot_fine[fine_rows], rtol=5e-6, atol=1e-12)  # 6 digits
