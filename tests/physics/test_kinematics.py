from __future__ import annotations

import numpy as np
import pytest

from rollpipe.physics.kinematics import (
    bearing_radial_load,
    ftr_alpha_beta,
    ftr_path_slopes,
    ftr_rates,
    roll_from_sideslip,
)


@pytest.mark.parametrize("theta_deg", [4.85, 7.85, 30.0])
def test_alpha_beta_satisfy_rig_relations(theta_deg):
    phi = np.linspace(-1.48, 1.48, 301)  # |phi| < 90 deg, where the surface form holds
    theta = np.deg2rad(theta_deg)
    alpha, beta = ftr_alpha_beta(phi, theta)
    np.testing.assert_allclose(np.sin(beta), np.sin(phi) * np.sin(theta), atol=1e-12)
    np.testing.assert_allclose(np.tan(alpha), np.cos(phi) * np.tan(theta), atol=1e-12)
    # every sample lies on the surface of docs/RUN_FORMAT.md
    lhs = np.sin(beta) * np.sqrt(np.cos(phi) ** 2 + np.tan(alpha) ** 2)
    np.testing.assert_allclose(lhs, np.sin(phi) * np.tan(alpha), atol=1e-12)


@pytest.mark.parametrize("theta_deg", [4.85, 30.0])
def test_roll_from_sideslip_inverts_the_rig_kinematics(theta_deg):
    phi = np.linspace(-1.48, 1.48, 301)
    theta = np.full(phi.size, np.deg2rad(theta_deg))
    _, beta = ftr_alpha_beta(phi, theta)
    np.testing.assert_allclose(roll_from_sideslip(beta, theta), phi, atol=1e-9)
    # at theta = 0 beta does not determine phi: finite, clipped to the branch
    out = roll_from_sideslip(np.array([0.0, 0.1, -0.1]), np.zeros(3))
    np.testing.assert_array_equal(out, [0.0, np.pi / 2, -np.pi / 2])


def test_path_slopes_match_finite_differences():
    phi = np.linspace(-1.2, 1.2, 51)
    theta = np.deg2rad(12.0)
    h = 1e-6
    a1, b1 = ftr_alpha_beta(phi + h, theta)
    a0, b0 = ftr_alpha_beta(phi - h, theta)
    dadphi, dbdphi = ftr_path_slopes(phi, theta)
    np.testing.assert_allclose(dadphi, (a1 - a0) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(dbdphi, (b1 - b0) / (2 * h), atol=1e-8)
    alpha, _ = ftr_alpha_beta(phi, theta)
    np.testing.assert_allclose(dbdphi, np.sin(alpha), atol=1e-12)


def test_rates_include_sting_pitch_rate():
    phi, theta, p, thetadot = 0.3, 0.2, 1.5, 0.4
    h = 1e-6
    a1, b1 = ftr_alpha_beta(phi + p * h, theta + thetadot * h)
    a0, b0 = ftr_alpha_beta(phi - p * h, theta - thetadot * h)
    alphadot, betadot = ftr_rates(phi, theta, p, thetadot)
    assert alphadot == pytest.approx((a1 - a0) / (2 * h), rel=1e-6)
    assert betadot == pytest.approx((b1 - b0) / (2 * h), rel=1e-6)


def test_radial_load_geometry():
    # lift up, weight down at phi = 0: loads subtract; at phi = 180 deg they add
    assert bearing_radial_load(100.0, 150.0, 50.0, 0.0, 0.0) == pytest.approx(100.0)
    assert bearing_radial_load(100.0, 150.0, 50.0, 0.0, np.pi) == pytest.approx(300.0)
    w_r = 200.0 * np.cos(0.3)
    assert bearing_radial_load(0.0, 150.0, 50.0, 0.3, 1.0) == pytest.approx(w_r)
