"""Friction stage on simulated runs with known bearing friction."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rollpipe.sim import parse_spec, presets, simulate_run
from rollpipe.stages import friction, ingest
from tests.stages._chain_runs import after

WING_ROCK = presets.WING_ROCK_AERO
STABLE = {"model": "derivative", "cl_beta": [-0.12], "cl_p": -0.2, "cl_betadot": 1.0}


def simulate(run_id, aero, verdict, seed, **rig):
    spec = presets.ftr_spec(
        run_id,
        aero,
        presets.SAMPLE_EFFECTS,  # the sample runs' measurement effects
        verdict=verdict,
        seed=seed,
        rig={"bearing_mu": 0.01, "viscous_nms": 0.05, **rig},
        initial={"phi_deg": 15.0},
    )
    (run,) = parse_spec({"runs": [spec]}, "test")
    frame, meta, truth = simulate_run(run)
    # the paper's method would use the bearing data; these tests exercise the inertial one
    meta = {k: v for k, v in meta.items() if k not in ("bearing_mu", "bearing_radius_m")}
    ing = ingest.run(frame, meta, ingest.IngestConfig())
    return ing, meta, truth


def estimate(ing, meta, **cfg):
    return friction.run(ing.frame, meta, friction.FrictionConfig(**cfg), after(ingest=ing))


@pytest.fixture(scope="module")
def wing_rock_runs():
    return [simulate(f"wr{s}", WING_ROCK, "wing_rock", s) for s in (11, 12)]


def test_coulomb_within_15_percent_on_wing_rock(wing_rock_runs):
    truth = 0.01 * 0.04
    for ing, meta, _ in wing_rock_runs:
        res = estimate(ing, meta)
        s = res.scalars
        assert s["friction_method"] == "inertial"
        assert abs(s["friction_coulomb_m"] / truth - 1) < 0.15, s["friction_coulomb_m"]
        assert s["friction_coulomb_significant"]
        # viscous coefficient reported with its correlation to the Coulomb one (trap b)
        assert np.isfinite(s["friction_viscous_nms"]) and s["friction_viscous_nms_se"] > 0
        assert -1.0 <= s["friction_corr_coulomb_viscous"] <= -0.5
        assert abs(s["friction_viscous_nms"] - 0.05) < 3 * s["friction_viscous_nms_se"]


def test_columns_and_sign_conventions(wing_rock_runs):
    ing, meta, _ = wing_rock_runs[0]
    res = estimate(ing, meta)
    f = res.frame
    for col in friction.COLUMNS:
        assert col in f.columns
    moving = np.abs(f["p_rad_s"]) > np.deg2rad(5)
    # friction opposes the motion: the torque takes the sign of p
    assert np.all(np.sign(f["friction_torque_nm"][moving]) == np.sign(f["p_rad_s"][moving]))
    np.testing.assert_allclose(f["cl_corr"], f["cl_balance"] - f["cl_friction"])
    scale = f["qbar_pa"] * meta["area_m2"] * meta["span_m"]
    np.testing.assert_allclose(f["cl_friction"] * scale, f["friction_torque_nm"])
    # the radial load follows docs/RUN_FORMAT.md from the balance normal force
    assert 3000 < f["radial_load_n"].median() < 8000


def test_friction_free_run_not_significant():
    ing, meta, _ = simulate("free", WING_ROCK, "wing_rock", 21, bearing_mu=0.0, viscous_nms=0.0)
    s = estimate(ing, meta).scalars
    assert abs(s["friction_coulomb_m"]) < 2 * s["friction_coulomb_m_se"]
    assert not s["friction_coulomb_significant"]


def test_stick_slip_bearing_detected_as_significant():
    ing, meta, truth = simulate(
        "sticky", STABLE, "stable", 31, bearing_mu=0.03, viscous_nms=0.3, theta_deg=6.0
    )
    res = estimate(ing, meta)
    s = res.scalars
    assert s["friction_significant"] and s["friction_coulomb_significant"]
    stuck = np.abs(res.frame["p_rad_s"]) < np.deg2rad(1.0)
    assert stuck.mean() > 0.2  # the model really sticks in this run


def test_paper_method_uses_bearing_data(wing_rock_runs):
    ing, meta, _ = wing_rock_runs[0]
    meta = {**meta, "bearing_mu": 0.01, "bearing_radius_m": 0.04}
    res = estimate(ing, meta)
    s = res.scalars
    assert s["friction_method"] == "paper"
    assert s["friction_coulomb_m"] == pytest.approx(4e-4)
    # inertial estimate reported beside it
    assert abs(s["inertial_coulomb_m"] / 4e-4 - 1) < 0.15
    # energy per cycle: the equivalent viscous torque dissipates what Coulomb does
    f = res.frame
    work_paper = np.sum(f["friction_torque_nm"] * f["p_rad_s"])
    load = f["radial_load_n"]
    work_coulomb = np.sum(4e-4 * load * np.abs(f["p_rad_s"]))
    assert work_paper == pytest.approx(work_coulomb, rel=0.05)


def test_paper_method_without_bearing_data_is_an_error(wing_rock_runs):
    ing, meta, _ = wing_rock_runs[0]
    with pytest.raises(ValueError, match="key 'bearing_mu'"):
        estimate(ing, meta, method="paper")


def test_the_time_at_rest_is_reported_where_the_inertial_estimate_cannot_be_made():
    """issue 12's free-decay grid cell as first built (session 12 raised its turbulence):
    released from 20 deg at a tenth of the sample turbulence, the model decays and then
    rests on the sample bearing ~88 % of the run. The inertial estimate has no moving
    samples and is not computed (the paper's method, which the bearing data allow, goes
    on), but the time at rest still is: the filter-error fits downstream gate on it
    (not_identifiable)."""
    from tools.validate_fuzzy_ml import CELLS, spec_of

    (cell,) = [c for c in CELLS if c.name == "free decay"]
    quiet = {"initial": {"phi_deg": 20.0}, "effects": {"turbulence": {"rms_cl": 3e-5}}}
    (run,) = parse_spec(spec_of(dataclasses.replace(cell, over=quiet), 100), "test")
    frame, meta, truth = simulate_run(run)
    ing = ingest.run(frame, meta, ingest.IngestConfig())
    res = estimate(ing, meta)
    assert res.scalars["friction_method"] == "paper"
    assert any("inertial estimate not computed" in n for n in res.notes)
    stick = res.scalars["friction_stick_fraction"]
    assert stick > 0.8
    # exactly stuck samples are below any rate threshold; the threshold (1 deg/s on the
    # differentiated rate) also counts the slow creep, so the count can only be higher
    # (0.98 against the simulator's exact 0.88 here)
    assert stick >= truth["friction"]["stuck_fraction"] - 0.01
