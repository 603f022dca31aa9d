"""The twin-relation identifiability measure on geometries with a known answer."""

from __future__ import annotations

import numpy as np

from rollpipe.physics.identifiability import twin_identifiability


def _ident(z, zq, quadratic=None, width=1.0):
    d = z.shape[1]
    dirs = np.broadcast_to(np.eye(d), (len(zq), d, d))
    widths = np.full((len(zq), d), width)
    return twin_identifiability(z, np.asarray(zq, float), dirs, widths, quadratic=quadratic)


def test_filled_plane_separates_both_axes():
    rng = np.random.default_rng(1)
    z = rng.uniform(-1.5, 1.5, size=(3000, 2))
    out = _ident(z, [[0.0, 0.0], [0.5, -0.5]])
    assert np.all(out > 0.9), out


def test_one_run_parabola_ties_beta_to_alpha_away_from_wings_level():
    # one run: alpha = a0 - k beta^2 over a roll symmetric about wings level
    beta = np.sin(np.linspace(0, 40 * np.pi, 4000)) * 1.5
    alpha = 0.5 - 0.6 * beta**2
    z = np.column_stack([alpha, beta])
    vertex, flank = _ident(z, [[0.5, 0.0], [0.5 - 0.6 * 1.0, 1.0]])
    # wings level: beta moves alone (stiffness = Clbeta sin theta); alpha never
    assert vertex[1] > 0.8 and vertex[0] < 0.05, vertex
    # on the flank both branches obey alpha + k beta^2 = const: beta tied to alpha
    assert flank[1] < 0.05 and flank[0] < 0.05, flank


def test_union_of_runs_at_other_theta_separates_alpha():
    # five runs, each its own parabola: no input is a function of the others
    beta = np.sin(np.linspace(0, 40 * np.pi, 2000)) * 1.5
    z = np.vstack([np.column_stack([a0 - 0.3 * beta**2, beta]) for a0 in (-1, -0.5, 0, 0.5, 1)])
    out = _ident(z, [[0.0 - 0.3, 1.0], [0.5, 0.0]])
    assert np.all(out > 0.6), out


def test_limit_cycle_ellipse_is_not_a_twin():
    # phi (an angle) and p (a rate) on a steady cycle: phi^2 + p^2 = 1 is a dynamic
    # relation and not a function of either: both directions stay determined
    t = np.linspace(0, 40 * np.pi, 4000)
    z = np.column_stack([np.cos(t), -np.sin(t)])
    out = _ident(z, [[np.cos(0.7), -np.sin(0.7)]], quadratic=np.array([True, False]))
    assert np.all(out > 0.7), out


def test_products_of_two_rates_do_not_form_twins():
    # rate2 = rate1^2 (say, a dynamic energy relation): tied only if rate x rate counts
    rng = np.random.default_rng(3)
    r1 = rng.uniform(-1, 1, 3000)
    z = np.column_stack([rng.uniform(-1, 1, 3000), r1, r1**2])
    q = [[0.0, 0.5, 0.25]]
    kinematic = _ident(z, q, quadratic=np.array([True, False, False]))
    anything = _ident(z, q)
    assert kinematic[0, 1] > 0.5 and anything[0, 1] < 0.05, (kinematic, anything)


def test_kinematic_rate_twin_is_found():
    # betadot = sin(alpha) p on the rig: angle x rate product
    rng = np.random.default_rng(2)
    alpha = rng.uniform(-1, 1, 3000)
    p = rng.uniform(-1, 1, 3000)
    z = np.column_stack([alpha, p, np.sin(0.5 + 0.3 * alpha) * p])
    out = _ident(z, [[0.2, 0.3, np.sin(0.56) * 0.3]], quadratic=np.array([True, False, False]))
    assert out[0, 2] < 0.05 and out[0, 1] < 0.05, out
