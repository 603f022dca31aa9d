"""The filter-error method with a Coulomb bearing (rollpipe.models.coulomb_filter).

Known truth from two simulators: a fine-step Euler rig (tools/exact_model.py: the filter's own
model: white encoder and balance noise, a first-order forcing, Coulomb stick-slip at
0.25 ms) and rollpipe's simulator (RK4 rig, static friction 1.2x, the sample effects with
the balance's 45 Hz structural line), so agreement is not the estimator reproducing
itself. The whole grid (13 cells and 3 outside them, 40 seeds each) is `make validate`
(docs/VALIDATION.md); here its centre cell on four seeds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rollpipe.errors import NotFittedError
from rollpipe.models.balance_line import vibration_line
from rollpipe.models.coulomb_filter import (
    CoulombFilterML,
    _exchange,
    discretise,
    state_space,
)
from rollpipe.models.linear_ml import RigConstants
from tools import _grid, validate_ml
from tools.exact_model import euler_record

RIG = RigConstants(alpha=20939.47, beta=0.0025954)
K, D, A, SIG_W = 0.01254, -0.25, 2 * math.pi * 8, 3e-4


def test_discretisation_is_exact():
    """Van Loan's Q against the integral by quadrature, and Phi against e^{Ah} of a
    scalar decay."""
    a = np.array([[-3.0, 1.0], [0.0, -0.5]])
    qc = np.array([[0.0, 0.0], [0.0, 2.0]])
    phi, q = discretise(a, qc, 0.1)
    from scipy.linalg import expm

    s = np.linspace(0, 0.1, 2001)
    vals = np.array([expm(a * si) @ qc @ expm(a * si).T for si in s])
    ref = np.trapezoid(vals, s, axis=0)
    assert np.allclose(phi, expm(a * 0.1), rtol=1e-12)
    assert np.allclose(q, ref, rtol=1e-6, atol=1e-12)


def _own_model_fit(task: tuple[int, float]) -> dict:
    """One record of the filter's own model and its fit (a pool worker's task)."""
    seed, fc = task
    t, y1, y2 = euler_record(seed, fc, K, D, a=A, sig_w=SIG_W, rig=RIG)
    m = CoulombFilterML().fit(t, y1, y2, RIG, fc)
    names = ("converged_", "forcing_order_", "damping_", "damping_se_", "stiffness_")
    return {"fc": fc, **{n: getattr(m, n) for n in (*names, "stiffness_se_")}}


def _in_two_processes(fn, tasks) -> list[dict]:
    """``fn`` over the tasks on the machine's two cores (spawned processes; rows in any
    order): the fits are independent, and serially they are the suite's longest wait."""
    return _grid.run_grid(fn, tasks, repr, "test", 2, progress=False)


@pytest.fixture(scope="module")
def own_model_fits():
    return _in_two_processes(_own_model_fit, [(seed, fc) for fc in (0.0, 1.0) for seed in range(6)])


@pytest.mark.parametrize("fc", [0.0, 1.0])
def test_recovers_its_own_model(fc, own_model_fits):
    """Six seeds each, without a bearing and with one (1 rad/s^2: the sample rig's
    ~0.9 N m on 0.9 kg m^2, its equivalent damping ~ -0.1 beside D -0.25).

    Consistency: the median of D/D_true and K/K_true within 3 of the median's standard
    errors (1.25 sd / sqrt(n), the sd from the fits' own SEs) of 1. Efficiency and
    calibration: the RMS of the 12 errors in SE units below 1.5 (for right SEs its square
    is chi-square(12)/12: above 2.25 with probability 0.8 %). The innovations white."""
    ratios, rel_se, z = [], [], []
    fits = [m for m in own_model_fits if m["fc"] == fc]
    assert len(fits) == 6
    for m in fits:
        assert m["converged_"] and m["forcing_order_"] == 1
        d, d_se, k, k_se = (
            m[n] for n in ("damping_", "damping_se_", "stiffness_", "stiffness_se_")
        )
        ratios.append((d / D, k / K))
        rel_se.append((d_se / -D, k_se / K))
        z += [(d - D) / d_se, (k - K) / k_se]
        assert d < 0 and d_se > 0
    med = np.median(ratios, axis=0)
    tol = 3 * 1.2533 * np.mean(rel_se, axis=0) / math.sqrt(len(ratios))
    assert np.all(np.abs(med - 1) < tol), (med, tol)
    assert math.sqrt(np.mean(np.square(z))) < 1.5, z


def test_vibration_line_found():
    """The sample balance's 45 Hz line (AR(2), damping 0.03) is found at its frequency;
    white noise alone has none."""
    from rollpipe.sim.effects import structural_vibration

    rng = np.random.default_rng(0)
    vib = structural_vibration(rng, 9000, 0.005, 6e-4, 45.0, 0.03)
    line = vibration_line(0.005, vib + 1e-4 * rng.standard_normal(9000), 15.0)
    assert line is not None and abs(line[0] / (2 * math.pi) - 45.0) < 0.5
    assert vibration_line(0.005, rng.standard_normal(9000), 15.0) is None


def test_not_fitted():
    with pytest.raises(NotFittedError):
        CoulombFilterML().summary()


@pytest.fixture(scope="module")
def centre_runs():
    return _in_two_processes(validate_ml.one, [(validate_ml.CENTRE, seed) for seed in range(4)])


def test_damping_with_the_sample_bearing(centre_runs):
    """rollpipe's simulator, the sample bearing: every seed within 3 of its standard
    errors of the truth (each fails with probability 0.3 % if the SE is right), the
    bearing's share out of the total, and least squares on the same records wrong in
    sign (the issue's proof that the check can fail)."""
    for r in centre_runs:
        assert r["status"] == "ok"
        assert abs(r["D"] - r["D_true"]) < 3 * r["D_se"], r
        assert abs(r["K"] - r["K_true"]) < 3 * r["K_se"], r
        assert r["D_total"] < r["D"]  # the bearing damps: the total is more negative
        assert r["D_ls"] > 0.0  # equation error: the wrong sign
    assert all(r["fit_p"] > 1e-3 for r in centre_runs)  # the model holds (white)


@pytest.mark.slow
def test_a_likelihood_broad_over_a_factor_of_four_is_not_identifiable():
    """The grid's D -0.5 cell, seed 10: the first optimum sits at K 0.061 (truth 0.0125).
    The roll frequency's profile finds one wide 95 % set (a heavily damped mode, zeta ~1:
    the likelihood is broad, not two-peaked), walked past the ladder's end until a point
    falls outside. The set spans more than a factor of 4 in K (log SE > 0.30), so the run
    says not_identifiable with the set, which holds the truth, instead of a K whose
    standard error means nothing. (Sessions 8-9 fitted such runs with the set's width in
    the SE; four of them sat at 4x K with D 2x, preferred by their records, and the same
    happens without a bearing at D -0.7: a property of the mode, not of the estimator.)"""
    cell = next(c for c in validate_ml.CELLS if c.name == "D -0.5")
    row = validate_ml.one((cell, 10))
    status = row["status"]
    assert status.startswith("not_identifiable: the stiffness is known only"), status
    lo, hi = (float(x) for x in status.split("95 % set K ")[1].split(",")[0].split(" to "))
    assert hi / lo > 4.0 and lo < cell.stiffness < hi
    assert math.isnan(row["K"]) and math.isnan(row["D"])


def test_the_vibration_line_is_found_beside_a_steep_skirt():
    """Seed 181 of session 9's grid (centre cell): with the record's dt one ulp off 5 ms
    the running median's window is 39 bins, and zero padding (signal.medfilt) let the
    band's 15 Hz edge beat the 45 Hz line, which then failed the 4x test and went
    unmodelled: an order-2 forcing took it and the fit misfit in 9 cells. The median is now
    padded with the edge values; the line is found and the run is white."""
    frame, _, _ = validate_ml.simulate(validate_ml.CENTRE, 181)
    dt = float(np.median(np.diff(frame.time_s.to_numpy())))
    assert dt != 0.005  # the float the grid's records carry
    line = vibration_line(dt, frame.cl_balance.to_numpy(), 15.0)
    assert line is not None and abs(line[0] / (2 * math.pi) - 45.0) < 1.0


def test_two_islands_in_the_profile_are_not_identifiable():
    """D -0.5, seed 43: the 95 % profile set of the roll frequency has a second island at
    ~4.8x K, with a point outside the bound between: the record cannot tell them apart,
    and the status says so with both stiffnesses instead of picking one."""
    cell = next(c for c in validate_ml.CELLS if c.name == "D -0.5")
    row = validate_ml.one((cell, 43))
    assert row["status"].startswith("not_identifiable: the roll frequency's 95 % profile")
    assert math.isnan(row["K"]) and math.isnan(row["D"])


def test_exchanging_roll_mode_and_forcing_leaves_the_record_unchanged():
    """The symmetry behind the resonance rule: with the roll mode's and a resonant
    forcing's pairs exchanged (the white input's intensity kept), the spectra of both
    channels (encoder, balance) are the same at every frequency, to rounding."""
    z = np.array(
        [math.log(14.7), math.log(0.42), math.log(25.0), math.log(0.5), math.log(3e-4)]
        + [math.log(1e-7), math.log(1e-8)]
    )
    e = _exchange(z)
    assert not np.allclose(e[:4], z[:4])

    def spectra(p):
        A, Qc, H, r, *_ = state_space(p, 2, False, RIG, 0.0, resonant=True)
        out = []
        for w in np.linspace(1.0, 150.0, 40):
            G = H @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, np.eye(A.shape[0]))
            out.append(np.real(np.diag(G @ Qc @ G.conj().T)))
        return np.array(out)

    np.testing.assert_allclose(spectra(e), spectra(z), rtol=1e-9)


def test_a_resonant_forcing_is_not_identifiable():
    """Without a bearing the two resonances enter only as a product: a forcing whose
    resonance the record shows is said, with both candidate stiffnesses."""
    cell = next(c for c in validate_ml.OUTSIDE if c.name.startswith("resonant forcing 4 Hz"))
    row = validate_ml.one((cell, 1))
    assert row["status"].startswith("not_identifiable: the forcing has a resonance")
    assert math.isnan(row["D"])


def test_a_forcing_with_two_real_poles_is_identified():
    """Outside a one-pole model but without a resonance (corners 1.9 and 13 Hz around the
    2.3 Hz roll mode): order 2 is chosen and K, D come out within 3 standard errors."""
    cell = next(c for c in validate_ml.CELLS if c.name == "forcing 2 real poles")
    row = validate_ml.one((cell, 0))
    assert row["status"] == "ok" and row["order"] == 2
    assert abs(row["D"] - cell.damping) < 3 * row["D_se"]
    assert abs(row["K"] - cell.stiffness) < 3 * row["K_se"]


@pytest.mark.slow
def test_a_linear_fit_that_ran_away_does_not_stop_the_filter(monkeypatch):
    """The grid's centre seed 20 with Whittle's order 2 proposed: that fit ran away (K ~
    6e150) and building its starts raised a math domain error; such starts are now
    dropped and the filter decides the order on its own likelihood (order 1 here)."""
    from rollpipe.models import linear_ml

    fit = linear_ml.LinearRollML.fit

    def proposing_order_2(self, *args, **kwargs):
        out = fit(self, *args, **kwargs)
        out.forcing_order_ = 2
        return out

    monkeypatch.setattr(linear_ml.LinearRollML, "fit", proposing_order_2)
    row = validate_ml.one((validate_ml.CENTRE, 20))
    assert row["status"] == "ok" and row["order"] == 1
    assert abs(row["D"] - validate_ml.CENTRE.damping) < 3 * row["D_se"]
