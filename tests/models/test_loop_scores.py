"""The loop's bearing sizing and amplitude score pieces (issue 13, session 16).

Known truth: the Cramer-Rao errors of profiled parameters against the inverse of the
whole information; the free bearing logs' mapping; block swing amplitudes of sines of
known amplitude; the amplitude score's arithmetic on replays of prescribed amplitude.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from rollpipe.models import loop_amplitude
from rollpipe.models.innovation_gain import BEARING_STEP, FilterModel
from rollpipe.models.loop_amplitude import AmplitudeScore, block_amplitudes
from rollpipe.models.loop_innovations import InnovationLoop, _tail_se


def test_tail_se_is_the_inverse_informations_and_inf_where_unidentified():
    rng = np.random.default_rng(0)
    a = rng.standard_normal((6, 6))
    info = a @ a.T + 6 * np.eye(6)
    want = np.sqrt(np.diag(np.linalg.inv(info))[-2:])
    np.testing.assert_allclose(_tail_se(info, 2), want, rtol=1e-10)
    # a parameter the likelihood does not see (its row and column 0): not identified,
    # where a pseudo-inverse gives it a zero variance
    info[-1, :] = info[:, -1] = 0.0
    assert np.linalg.pinv(info, hermitian=True)[-1, -1] == 0.0
    assert math.isinf(_tail_se(info, 1)[0])


def test_free_bearing_logs_map_to_torques_and_steps():
    m = FilterModel(None, None, 0.5, 0.2, np.zeros(3), free=("fc", "cv"))
    z = np.array([1.0, 2.0, math.log(3.0), -25.0])
    rest, fc, cv = m.bearing(z)
    np.testing.assert_array_equal(rest, [1.0, 2.0])
    assert fc == pytest.approx(3.0) and cv == pytest.approx(math.exp(-20.0))
    np.testing.assert_array_equal(m.steps(z), [1e-5, 1e-5, BEARING_STEP, BEARING_STEP])
    fixed = FilterModel(None, None, 0.5, 0.2, np.zeros(3))
    assert fixed.bearing(z[:2])[1:] == (0.5, 0.2) and fixed.start_logs() == []
    assert m.start_logs() == pytest.approx([math.log(0.5), math.log(0.2)])


def _fake_loop(amps_deg, n_blocks=4, per_block=400, dt=0.01, f_hz=2.0):
    """A loop stand-in: a sine whose amplitude is ``amps_deg[b]`` in block b."""
    n = n_blocks * per_block
    t = np.arange(n) * dt
    labels = np.repeat(np.arange(n_blocks), per_block)
    amp = np.deg2rad(np.asarray(amps_deg, dtype=float))[labels]
    phi = amp * np.sin(2 * np.pi * f_hz * t)
    return SimpleNamespace(
        t=t, phi=phi, p=np.gradient(phi, t), labels=labels,
        cfg=SimpleNamespace(n_blocks=n_blocks, t_min=2.0),
    )  # fmt: skip


def test_block_amplitudes_read_each_blocks_sine():
    lp = _fake_loop([10.0, 12.0, 8.0, 15.0])
    np.testing.assert_allclose(block_amplitudes(lp, lp.phi), [10, 12, 8, 15], rtol=2e-3)
    flat = lp.phi.copy()
    flat[lp.labels == 2] = 0.0  # no swings: no amplitude
    assert np.isnan(block_amplitudes(lp, flat)[2])


def test_the_amplitude_score_is_the_paired_cut_in_amplitude_error(monkeypatch):
    """Measured 10 deg everywhere; the baseline replays 11, the extension 10.2 except in
    block 3 (9.0): per-block cuts 0.8, 0.8, 0.8, 0.0 deg of a 4 deg total error (80 %
    of it removed on three blocks); a fold the identity closes scores 0 and is not open."""
    lp = _fake_loop([10.0] * 4)
    ext_amp = [10.2, 10.2, 10.2, 9.0]
    open_folds = {0, 1, 2, 3}

    def identity(use):
        b = int(np.flatnonzero(~use)[0] // 400)
        t = 5.0 if b in open_folds else 0.5
        return SimpleNamespace(
            value={"inertia": 1.0, "coulomb": 1e-4, "viscous": 0.0, "skew": 0.0},
            se={"inertia": 1.0, "coulomb": 1e-4 / t, "viscous": 1.0, "skew": 1.0},
            t_stat={"inertia": 0.0, "coulomb": t, "viscous": 0.0, "skew": 0.0},
        )

    def joint_extension(causes, value, use):
        b = int(np.flatnonzero(~use)[0] // 400)
        return (b, tuple(causes)), None

    def replay_run(aero, rig, t, phi0, p0):
        b, causes = aero
        a = ext_amp[b] if causes else 11.0
        return np.deg2rad(a) * np.sin(2 * np.pi * 2.0 * t)

    lp.joint_extension = joint_extension
    lp.fold_identity = lambda b: identity(lp.labels != b)
    monkeypatch.setattr(loop_amplitude, "replay_run", replay_run)
    g = AmplitudeScore(lp).gain("bearing_friction")
    np.testing.assert_allclose(g["block_gain_deg"], [0.8, 0.8, 0.8, 0.0], atol=5e-3)
    assert g["gain_pct"] == pytest.approx(100 * 2.4 / 4.0, abs=0.5)
    assert g["folds_open"] == 4
    per = np.array(g["block_gains_pct"]) / 100
    assert g["gain_se_pct"] == pytest.approx(100 * per.std(ddof=1) / 2, rel=1e-6)
    open_folds.discard(1)
    g = AmplitudeScore(lp).gain("bearing_friction")
    assert g["folds_open"] == 3 and g["block_gain_deg"][1] == 0.0


def test_tail_se_drops_a_nuisance_parameter_whose_sensitivities_left_the_domain():
    rng = np.random.default_rng(1)
    a = rng.standard_normal((5, 5))
    info = a @ a.T + 5 * np.eye(5)
    want = np.sqrt(np.diag(np.linalg.inv(np.delete(np.delete(info, 1, 0), 1, 1)))[-1:])
    info[1, :] = info[:, 1] = np.nan
    np.testing.assert_allclose(_tail_se(info, 1), want, rtol=1e-10)
    info[-1, -1] = np.nan  # the term's own: no error to give
    assert math.isinf(_tail_se(info, 1)[0])


class _Score:
    """A stand-in score whose fold likelihood is a quadratic bowl at ``best``."""

    def __init__(self, best):
        self.best = np.asarray(best, dtype=float)
        self.passes = {"fit": 0, "score": 0}

    def _training(self, m, b, scales, vib):
        return lambda z: (float(np.sum((np.asarray(z) - self.best) ** 2)), None, None)

    def _counted(self, run, purpose):
        self.passes[purpose] += 1
        return run

    def setup(self, m):
        return None, np.full(self.best.size, -9.0), False


def test_a_folds_extension_starts_where_the_folds_likelihood_is_higher():
    """InnovationLoop._z0's rule: an extension's fold fit starts from its all-data fit or
    from the baseline's fit of the same fold, the one the fold's likelihood prefers; the
    baseline's own folds and the all-data fits start from the all-data fit; the cold
    comparison (``warm=False``) from the model's own cold start."""
    own, base_fold = np.array([0.0, 5.0]), np.array([1.0, 1.0])
    inn = object.__new__(InnovationLoop)
    inn.scales, inn.vib, inn.warm = None, False, True
    inn.start = lambda causes: own
    inn.fold = lambda b: (None, base_fold, None, None, None)
    inn.score = _Score(best=[1.0, 1.2])  # nearer the baseline's fold fit
    assert inn._z0(None, ("time_skew",), 2) is base_fold
    inn.score = _Score(best=[0.0, 4.0])  # nearer the all-data fit
    assert inn._z0(None, ("time_skew",), 2) is own
    assert inn._z0(None, (), 2) is own and inn._z0(None, ("time_skew",)) is own
    inn.fold = lambda b: (None, np.zeros(3), None, None, None)  # a free parameter more: own
    assert inn._z0(None, ("time_skew",), 2) is own
    inn.warm = False
    np.testing.assert_array_equal(inn._z0(None, ("time_skew",), 2), [-9.0, -9.0])
