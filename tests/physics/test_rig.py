"""Rig constants and loads: the normal-force fit inverts the normal force, the swing summary."""

from __future__ import annotations

import math

import numpy as np

from rollpipe.physics.motion import second_half_summary
from rollpipe.physics.rig import normal_force, normal_force_coefficients, rig_from_metadata


def test_normal_force_coefficients_recover_the_slope_and_skip_bad_samples():
    rng = np.random.default_rng(3)
    alpha = np.deg2rad(rng.uniform(2.0, 12.0, 400))
    qbar = 29000.0 + 500.0 * rng.standard_normal(400)
    fn = normal_force(alpha, 1.0, 0.12, 0.05, 3.2) * qbar
    fn[::50] = np.nan
    qbar[7] = 0.0
    cn0, cn_alpha = normal_force_coefficients(fn, qbar, 0.12, alpha)
    assert math.isclose(cn0, 0.05, rel_tol=1e-9) and math.isclose(cn_alpha, 3.2, rel_tol=1e-9)


def test_rig_from_metadata_is_the_ideal_rig_unless_friction_is_asked_for():
    meta = {
        "theta_deg": 8.0,
        "ixx_kgm2": 0.05,
        "qbar_pa": 30000.0,
        "area_m2": 0.12,
        "span_m": 0.6,
        "velocity_mps": 265.0,
        "bearing_mu": 0.01,
        "bearing_radius_m": 0.04,
    }
    ideal = rig_from_metadata(meta)
    assert ideal.bearing_mu == 0.0 and ideal.roll_stop_rad is None
    assert rig_from_metadata(meta, friction=True).bearing_mu == 0.01
    assert math.isclose(ideal.moment_scale_nm, 30000.0 * 0.12 * 0.6)


def test_second_half_summary_sees_only_the_settled_half():
    t = np.arange(0.0, 20.0, 0.005)
    amp = np.where(t < 10.0, 20.0, 5.0)
    phi = 3.0 + amp * np.sin(2 * np.pi * 1.5 * t)
    s = second_half_summary(t, phi)
    assert abs(s["amplitude_deg"] - 5.0) < 0.01
    assert abs(s["frequency_hz"] - 1.5) < 0.01
    assert abs(s["mean_roll_deg"] - 3.0) < 0.05
