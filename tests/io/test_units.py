"""Unit conversions of mapped columns to run-file units, on known values."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from rollpipe.io.units import normalise_unit, si_factor, to_coefficient, unit_factor


@pytest.mark.parametrize(
    ("column", "unit", "source", "expected"),
    [
        ("phi_deg", "rad", math.pi, 180.0),
        ("phi_deg", "rad", -math.pi / 2, -90.0),
        ("phi_deg", "deg", 12.5, 12.5),
        ("alpha_deg", "radians", 1.0, 57.29577951308232),
        ("theta_rad", "deg", 90.0, math.pi / 2),
        ("p_rad_s", "deg/s", 180.0, math.pi),
        ("q_dps", "rad/s", 1.0, 57.29577951308232),
        ("q_deg_s", "deg/s", 3.0, 3.0),
        ("time_s", "ms", 1500.0, 1.5),
        ("time_s", "s", 2.0, 2.0),
        ("qbar_pa", "psf", 1.0, 47.88025898033584),
        ("qbar_pa", "kPa", 2.0, 2000.0),
        ("velocity_mps", "ft/s", 1.0, 0.3048),
        ("normal_force_n", "lbf", 1.0, 4.4482216152605),
        ("cl", "coefficient", 0.01, 0.01),
        ("cl", "-", 0.01, 0.01),
    ],
)
def test_factor_to_the_run_file_unit(column, unit, source, expected):
    factor, problem = unit_factor(column, unit)
    assert problem is None
    assert source * factor == pytest.approx(expected, rel=1e-12)


def test_a_moment_in_newton_metres_becomes_a_coefficient():
    # L = 10 N m, qbar 100 Pa, S 0.5 m^2, b 2 m: cl = 10 / (100 * 0.5 * 2) = 0.1
    factor, problem = unit_factor("cl", "N m")
    assert factor is None and problem is None  # a division by qbar S b, not a factor
    assert si_factor("cl", "N·m") == 1.0
    assert si_factor("cl", "ft lbf") == pytest.approx(1.3558179483314004)
    cl = to_coefficient(np.array([10.0, -5.0]), np.array([100.0, 50.0]), 0.5, 2.0)
    np.testing.assert_allclose(cl, [0.1, -0.1], rtol=1e-15)
    # a force: F / (qbar S)
    assert to_coefficient(np.array([25.0]), 100.0, 0.5)[0] == pytest.approx(0.5)


@pytest.mark.parametrize(
    ("column", "unit", "message"),
    [
        ("phi_deg", "grad", r"expected a unit of angle for phi_deg \(deg, rad\), found 'grad'"),
        ("time_s", "deg", r"expected a unit of time for time_s \(s, ms, us, min\), found 'deg'"),
        ("cm", "N m", r"pitching-moment coefficient for cm \(coefficient\), found 'N m'"),
        ("strain_v", "V", r"expected a column whose unit rollpipe knows"),
    ],
)
def test_a_unit_that_does_not_fit_says_what_fits(column, unit, message):
    factor, problem = unit_factor(column, unit)
    assert factor is None
    assert problem is not None
    assert re.search(message, problem), problem


def test_unit_spellings():
    assert normalise_unit("N m") == normalise_unit("N*m") == normalise_unit("N-m") == "nm"
    assert normalise_unit("°/s") == "deg/s"
    assert normalise_unit(" Rad ") == "rad"
