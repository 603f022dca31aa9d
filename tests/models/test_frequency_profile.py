"""The roll frequency's profile: one interval (fitted, wider SE) or two islands (refused).

The confidence-set walk of rollpipe.models.frequency_profile on ladders whose likelihood
ratios are known, and on an exactly quadratic likelihood (the interval must then be the
Wald interval), so the rule is checked apart from the filter.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rollpipe.models.frequency_profile import (
    CHI2_1_95,
    PROFILE_SCALES,
    Z_95,
    _confidence_set,
    breadth_se,
    inside,
    profile_frequency,
)
from rollpipe.models.innovation_scoring import scoring

OFFSETS = [math.log(s) for s in PROFILE_SCALES]


def ladder(lrs):
    return [(s, lr, np.array([s, 0.0])) for s, lr in zip(OFFSETS, lrs, strict=True)]


def test_a_quadratic_profile_gives_the_wald_interval():
    se = 0.2
    pts = ladder([(s / se) ** 2 for s in OFFSETS])
    island, (lo, hi) = _confidence_set(pts)
    assert island is None
    # linear interpolation of the signed root is exact for a quadratic profile
    assert lo == pytest.approx(-Z_95 * se, rel=1e-9)
    assert hi == pytest.approx(Z_95 * se, rel=1e-9)


def test_a_broad_profile_is_one_interval_ending_at_the_ladder():
    # every point within the bound: one interval, as wide as the ladder (a lower bound)
    island, (lo, hi) = _confidence_set(ladder([3.0, 2.0, 0.5, 0.4, 1.5, 3.5]))
    assert island is None
    assert (lo, hi) == (pytest.approx(math.log(0.5)), pytest.approx(math.log(2.0)))
    assert len(inside(ladder([3.0, 2.0, 0.5, 0.4, 1.5, 3.5]))) == 6


def test_a_point_within_the_bound_beyond_one_outside_it_is_a_second_island():
    # 0.5x inside, 0.6x outside: disconnected
    island, (lo, _) = _confidence_set(ladder([1.0, 5.0, 2.0, 6.0, 9.0, 12.0]))
    assert island is not None and island[0] == pytest.approx(math.log(0.5))
    assert math.log(0.6) < lo < math.log(0.75)
    # the same ladder without the far point: one interval
    island, _ = _confidence_set(ladder([8.0, 5.0, 2.0, 6.0, 9.0, 12.0]))
    assert island is None


def test_breadth_se_is_the_largest_in_bound_deviation_over_1_96():
    assert breadth_se([], 1.0) == 0.0
    assert breadth_se([0.8, 1.5], 1.0) == pytest.approx(0.5 / Z_95)


def test_profile_frequency_on_a_bimodal_likelihood():
    """A likelihood with a second optimum at 2x the frequency, as deep as the first,
    separated by a barrier above the bound: two islands. The same with no second well:
    one interval whose ends are the quadratic's."""
    se = 0.1

    def make(second: bool):
        # one sample, two innovation channels with unit covariance: nll = |v|^2 / 2, and
        # v linear in z within each well, so Gauss-Newton is exact there
        def run(z):
            x = z[0]
            v = np.array([x / se, z[1] - 0.3 * x])
            if second:
                v2 = np.array([(x - math.log(2.0)) / se, z[1]])
                if v2 @ v2 + 1.0 < v @ v:
                    v = np.sqrt(v2 * v2 + 0.5) * np.sign(v2 + 1e-300)
            return 0.5 * float(v @ v), v[None, :], np.array([[1.0, 0.0, 1.0]])

        return run

    for second, expect_island in ((True, True), (False, False)):
        run = make(second)
        fit = scoring(run, np.array([0.05, 0.0]))
        prof = profile_frequency(run, fit)
        assert (prof.island is not None) is expect_island
        if not expect_island:
            assert prof.interval[1] == pytest.approx(Z_95 * se, rel=0.1)
    assert CHI2_1_95 == pytest.approx(Z_95**2, rel=1e-3)


def test_a_set_cut_off_by_the_ladder_is_walked_further_until_a_point_is_outside():
    """An exactly quadratic profile so broad (SE 0.6 in log frequency) that every ladder
    point (x0.5-x2) is within the bound: each side is extended until a point is outside,
    and the interval is then the Wald interval, not the ladder's ends. A narrow one
    (SE 0.1) is not extended."""
    from rollpipe.models.frequency_profile import EXTEND_SCALES

    def make(se):
        def run(z):
            v = np.array([z[0] / se, z[1] - 0.3 * z[0]])
            return 0.5 * float(v @ v), v[None, :], np.array([[1.0, 0.0, 1.0]])

        return run

    for se, extended in ((0.6, True), (0.1, False)):
        run = make(se)
        prof = profile_frequency(run, scoring(run, np.array([0.0, 0.0])))
        offsets = {round(p[0], 9) for p in prof.points}
        far = {round(math.log(s), 9) for s in EXTEND_SCALES}
        assert bool(offsets & far) is extended
        assert prof.island is None
        assert prof.interval[0] == pytest.approx(-Z_95 * se, rel=1e-6)
        assert prof.interval[1] == pytest.approx(Z_95 * se, rel=1e-6)


def test_scoring_stops_where_the_nll_is_surely_above_stop_above():
    """A likelihood Gauss-Newton needs several steps on (the innovation nonlinear in
    z[0]) whose minimum, 4.5, lies above ``stop_above``, 3.5 (a profile point outside the
    bound): the search ends early, converged, with the nll above the bound and not below
    the minimum; without it, the minimum to tol."""

    def run(z):
        v = np.array([math.sinh(2.0 * (z[0] - 1.0)), 3.0 + 0.1 * z[1]])
        return 0.5 * float(v @ v), v[None, :], np.array([[1.0, 0.0, 1.0]])

    passes = []

    def counted(z):
        passes.append(1)
        return run(z)

    full = scoring(counted, np.array([3.0, 0.0]), fixed=(1,))
    n_full = len(passes)
    passes.clear()
    bound = full[1] - 1.0
    early = scoring(counted, np.array([3.0, 0.0]), fixed=(1,), stop_above=bound)
    assert full[3] and early[3]
    assert full[1] == pytest.approx(4.5, abs=1e-3)  # 0.5 * 3^2 at z[0] = 1
    assert early[1] > bound and early[1] >= full[1] - 1e-3
    assert len(passes) < n_full
