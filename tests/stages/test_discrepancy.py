"""discrepancy: replay the identified model, name the hidden rig effect, recover it, and
score the extension on held-out windows (the hidden-effect runs of
configs/synth/hidden_effects.yaml)."""

from __future__ import annotations

import dataclasses
from functools import cache
from pathlib import Path

import numpy as np
import pytest
import yaml

from rollpipe.errors import RunDataError
from rollpipe.io.runfile import read_run
from rollpipe.models.loop_check import DampingReference, spectral_check
from rollpipe.models.replay import TabulatedAero, replay_run
from rollpipe.physics.identity import identity_regression
from rollpipe.physics.rig import rig_from_metadata
from rollpipe.sim import load_spec, parse_spec, presets, simulate_run
from rollpipe.sim.aero import model_from_spec
from rollpipe.stages import classify, discrepancy, fuzzy_fit, ingest
from rollpipe.stages.handoffs import FittedFuzzy, Upstream
from tests.stages._chain_runs import after, through_fuzzy_fit

ROOT = Path(__file__).resolve().parents[2]
HIDDEN = ROOT / "configs" / "synth" / "hidden_effects.yaml"
#: the simulator model's argument order (rates in rad/s)
NAMES = ("phi_rad", "p_rad_s", "alpha_rad", "beta_rad", "alphadot_rad_s", "betadot_rad_s")
#: how the loop scores the hidden rig-effect runs (the envelope test's call on each)
#: the held-out score each run is decided by: the filter's innovations wherever its
#: baseline fits (auto, since session 18: the limit cycles too)
SCORE = {"hid_friction": "innovations", "hid_inertia": "innovations", "hid_skew": "innovations"}


@cache
def _chain(run_id: str):
    (run,) = [r for r in load_spec(HIDDEN) if r.run_id == run_id]
    frame, meta, truth = simulate_run(run)
    fitted, results = through_fuzzy_fit(frame, meta)
    return fitted, meta, truth, after(**results)


@cache
def _loop(run_id: str, score: str = "auto"):
    frame, meta, truth, up = _chain(run_id)
    return discrepancy.run(frame, meta, discrepancy.DiscrepancyConfig(score=score), up), truth


def test_nothing_hidden_comes_back_none():
    result, _ = _loop("hid_none")
    s = result.scalars
    assert s["cause"] == "none" and s["gain_pct"] is None, s["cause_evidence"]
    assert max(s["identity_t"].values()) < 3.0


@pytest.mark.parametrize(
    "run_id, cause, truth_value, rel_tol",
    [
        # mu 0.01 x bearing radius 0.04 m
        ("hid_friction", "bearing_friction", 0.01 * 0.04, 0.15),
        # metadata inertia 10 % above the truth: I_true / I_meta = 1 / 1.1
        ("hid_inertia", "inertia_error", 1.0 / 1.1, 0.01),
        # balance 10 ms behind the encoder
        ("hid_skew", "time_skew", 0.010, 0.10),
    ],
)
def test_hidden_rig_effect_is_named_and_recovered(run_id, cause, truth_value, rel_tol):
    result, _ = _loop(run_id)
    s = result.scalars
    assert s["cause"] == cause, s["cause_evidence"]
    assert abs(s["cause_value"] / truth_value - 1) < rel_tol, (s["cause_value"], truth_value)
    assert abs(s["cause_value"] - truth_value) < 4 * s["cause_stderr"] + 0.02 * truth_value
    # the extension is worth it on data the fit did not see, beyond its spread: the
    # filter's innovations on every one of these runs (the replay's windows stand in
    # only where the filter's baseline cannot be fitted)
    (best,) = [c for c in s["candidates"] if c["cause"] == cause]
    assert s["loop_score"] == best["score"] == SCORE[run_id]
    if best["score"] == "replay":
        assert s["gain_pct"] > 50, best
    else:
        assert best["gain_nats"] > 100 * discrepancy.DiscrepancyConfig().min_gain_nats, best
    assert s["gain_pct"] > 5 * best["gain_se_pct"], best
    assert all(g > 0 for g in best["block_gains_pct"])
    for key in ("cause", "cause_parameter", "cause_value", "cause_stderr", "gain_pct"):
        assert s[key] is not None


@pytest.mark.parametrize("run_id", ["hid_lag", "hid_cross"])
def test_aerodynamic_effects_leave_the_identity_intact(run_id):
    # a lag or a cross-stiffness is measured by the balance: no rig term is needed
    result, _ = _loop(run_id)
    assert max(result.scalars["identity_t"].values()) < 4.0, result.scalars["identity_t"]


def test_inertia_error_shifts_the_replayed_frequency_and_the_extension_restores_it():
    result, _ = _loop("hid_inertia")
    s = result.scalars
    f_meas = s["replay_measured"]["frequency_hz"]
    # I_meta = 1.1 I_true: the ideal-rig replay is slower by about sqrt(1.1)
    assert s["replay_baseline"]["frequency_hz"] < 0.97 * f_meas
    assert abs(s["replay_extended"]["frequency_hz"] / f_meas - 1) < 0.02


def test_replay_of_the_true_model_reproduces_a_clean_run():
    # the replay machinery itself: tabulate the simulator's own model on a run without
    # turbulence or sensor effects, replay the whole run from its first state
    spec = presets.ftr_spec(
        "clean",
        presets.WING_ROCK_AERO,
        {},
        duration_s=10.0,
        rig={"bearing_mu": 0.0, "viscous_nms": 0.0},
    )
    (run,) = parse_spec({"runs": [spec]}, "test")
    frame, meta, _ = simulate_run(run)
    ing = ingest.run(frame, meta, ingest.IngestConfig())
    rig = rig_from_metadata(meta)
    model = model_from_spec(run.aero, rig.span_m, rig.velocity_mps, run.rig.theta_deg)

    def predict(f):
        cl, _ = model(*(f[c].to_numpy() for c in NAMES), 0.0, ())
        return np.asarray(cl, dtype=float) * np.ones(len(f))

    aero = TabulatedAero.from_model(predict, list(NAMES), ing.frame, meta)
    t = ing.frame["time_s"].to_numpy()
    phi = ing.frame["phi_rad"].to_numpy()
    sim = replay_run(aero, rig, t, phi[0], float(np.deg2rad(run.initial.p_deg_s)))
    assert np.sqrt(np.mean((sim - phi) ** 2)) < 0.01 * np.std(phi)


def test_identity_needs_moving_samples():
    t = np.arange(0.0, 1.0, 0.01)
    with pytest.raises(ValueError, match="moving samples"):
        identity_regression(t, np.zeros_like(t), np.zeros_like(t), 1.0, 1.0, None, 5.0)


def test_discrepancy_needs_the_fuzzy_model_of_the_balance():
    frame, meta, _, up = _chain("hid_none")
    with pytest.raises(RunDataError, match="fuzzy_fit"):
        discrepancy.run(frame, meta, discrepancy.DiscrepancyConfig(), Upstream())
    bad = Upstream.of(dataclasses.replace(up.get(FittedFuzzy), target="cl_corr"))
    with pytest.raises(RunDataError, match="cl_balance"):
        discrepancy.run(frame, meta, discrepancy.DiscrepancyConfig(), bad)


@cache
def _sample_loop(run_id: str, estimator: str = "lstsq"):
    """The loop on a sample run as `rollpipe run` gives it, fuzzy_fit by ``estimator``
    (least squares unless a test asks for the default)."""
    run = read_run(ROOT / "sample_runs" / f"{run_id}.csv")
    cfg = fuzzy_fit.FuzzyFitConfig(estimator=estimator)
    fitted, results = through_fuzzy_fit(run.frame, run.meta, cfg)
    # classify with its upstream (the friction stage's bearing), as in `rollpipe run`
    cl = classify.run(fitted, run.meta, classify.ClassifyConfig(), after(**results))
    up = after(**results, classify=cl)
    truth = yaml.safe_load((ROOT / "sample_runs" / f"{run_id}.truth.yaml").read_text())
    return discrepancy.run(fitted, run.meta, discrepancy.DiscrepancyConfig(), up), truth


def test_the_estimators_disagreement_is_evidence_not_a_cause():
    """Six wing drops between banked wells, turbulence-driven in the wells: least squares
    gives destabilising damping (+0.044), the IV refit the truth's sign and size, and the
    IV model replays the held-out windows much better. Until issue 12 this was named as
    the cause ``turbulence_bias``; an estimator's bias is not a physical cause, so it is
    reported in the evidence (and ``estimator_disagreement``), never in ``cause``."""
    result, truth = _sample_loop("ftr_wingdrops_a9p57")
    s = result.scalars
    e = s["estimator_disagreement"]
    assert s["cause"] != "turbulence_bias" and all(
        c["cause"] != "iv_refit" for c in s["candidates"]
    )
    assert e["passed"] and e["gain_pct"] > 30
    true_damping = truth["totals"]["damping_total_median"]
    # within 2.5 of the refit's standard errors (-0.081 +- 0.05 against -0.058)
    assert e["iv_damping"] < 0 < e["ls_damping"]
    assert abs(e["iv_damping"] - true_damping) < 2.5 * e["value_se"], e
    assert "the estimators disagree (not a cause)" in s["cause_evidence"]


def test_the_iv_refit_of_the_single_drop_run():
    """Before ingest sized its window from the swings, the in-well rates of this run were
    10-15x wrong, its instruments weak and the IV refit (+0.37) replayed worse. With the
    rates right the refit has the truth's sign (-0.011 against -0.027; least squares
    +0.042) and replays better: reported as the estimators' disagreement, not as a cause."""
    result, truth = _sample_loop("ftr_wingdrop_a7p85")
    s = result.scalars
    e = s["estimator_disagreement"]
    assert e["gain_pct"] > 0
    assert e["iv_damping"] < 0 < truth["totals"]["damping_total_median"] + 0.05
    # the sample rig's bearing (mu 0.004 on the 0.04 m radius), which the replay could not
    # see, is named by the held-out innovations since session 15, within 25 %
    assert s["cause"] == "bearing_friction", s["cause_evidence"]
    assert abs(s["cause_value"] / (0.004 * 0.04) - 1) < 0.25, s["cause_value"]


def test_the_damping_check_flags_the_biased_damping_of_a_turbulence_driven_run():
    """The replay cannot arbitrate here (it favours the under-damped model); classify's
    stationary maximum likelihood (the friction stage's bearing out) can: least squares'
    +0.047 (fuzzy_fit's estimator until session 12) disagrees with it, and the
    likelihood's damping holds the truth within 2.5 of its SEs. The white-forcing
    spectrum (bearing in, biased low) stays beside it."""
    result, truth = _sample_loop("ftr_stable_a6")
    check = result.scalars["spectral_check"]
    true = truth["totals"]["damping_total_median"]
    assert check["reference"] == "maximum likelihood"
    assert check["agree"] is False and check["model"] > 0 > check["ml"]
    assert abs(check["ml"] - true) < 2.5 * check["ml_se"], check
    assert check["iv"] < 0 and check["spectrum"] < 0
    assert "likelihood check" in result.scalars["cause_evidence"]


class _StubLoop:
    """What spectral_check reads of a loop: the damping of a model, and the IV model."""

    iv_model = "iv"

    def __init__(self, model_damping: float):
        self._d = {"ls": model_damping, "iv": -0.2}

    def damping_median(self, model) -> float:
        return self._d[model]


@pytest.mark.parametrize(
    ("model_d", "ref", "agree", "which"),
    [
        (-0.24, DampingReference(-0.30, -0.25, 0.03), True, "maximum likelihood"),
        (-0.34, DampingReference(-0.30, -0.25, 0.03), False, "maximum likelihood"),
        (+0.05, DampingReference(-0.30, -0.25, 0.03), False, "maximum likelihood"),
        # no likelihood (status not ok): the spectrum's sign-and-factor-2 rule
        (-0.20, DampingReference(-0.30, None, None), True, "spectrum"),
        (-0.10, DampingReference(-0.30, None, None), False, "spectrum"),
        (-0.20, DampingReference(-0.30, float("nan"), 0.03), True, "spectrum"),
    ],
)
def test_the_damping_check_takes_the_likelihood_where_there_is_one(model_d, ref, agree, which):
    check = spectral_check(_StubLoop(model_d), "ls", ref)
    assert check["reference"] == which and check["agree"] is agree
    assert ("disagrees" in check["text"]) is (not agree)
    assert spectral_check(_StubLoop(model_d), "ls", None) == {}
    assert spectral_check(_StubLoop(model_d), "ls", DampingReference()) == {}


@pytest.mark.parametrize("which", ["hid_inertia", "hid_skew"])
def test_the_heldout_replay_columns_are_what_the_gain_was_computed_on(which):
    """The report draws the accepted extension's held-out window replays where the replay
    scored it: their SSE against the measurement gives the gain; the baseline's are its
    windows' replays by each fold's refit (close to the all-data baseline's, never the
    same fit). The replay score asked for here: auto scores these runs by the filter's
    innovations, which draw no held-out replays (OUTPUT_FORMAT)."""
    result = _loop(which, "replay")[0]
    assert result.scalars["loop_score"] == "replay" and result.scalars["cause"] != "none"
    f, s = result.frame, result.scalars
    phi = f["phi_rad"].to_numpy()
    base, ext = f["phi_heldout_base_rad"].to_numpy(), f["phi_heldout_ext_rad"].to_numpy()
    held = np.isfinite(ext)
    assert held.mean() > 0.8 and np.array_equal(held, np.isfinite(base))
    gain = 100 * (1 - np.sum((ext - phi)[held] ** 2) / np.sum((base - phi)[held] ** 2))
    assert gain == pytest.approx(s["gain_pct"], rel=1e-9, abs=1e-9)
    whole = f["phi_window_rad"].to_numpy()[held]
    assert not np.array_equal(base[held], whole)
    assert np.sqrt(np.mean((base[held] - whole) ** 2)) < 0.2 * np.sqrt(np.mean(whole**2))


def test_with_the_default_estimator_the_damping_check_agrees_on_the_stable_run():
    """fuzzy_fit's default (auto: the filter-error correction, taken here) fixes what the
    check above flags: the model's median damping (the local correction over the whole
    record) and classify's stationary likelihood (the linear filter on the stretch from
    5 s), two fits of one record by different models, agree within the check's 2 SE, and
    both have the truth's sign."""
    result, truth = _sample_loop("ftr_stable_a6", "auto")
    check = result.scalars["spectral_check"]
    assert check["reference"] == "maximum likelihood"
    assert check["agree"] is True and check["model"] < 0 and check["ml"] < 0, check
    assert truth["totals"]["damping_total_median"] < 0
    assert "likelihood check" in result.scalars["cause_evidence"]


def test_a_large_skew_no_longer_makes_friction_and_inertia_candidates():
    """Issue 13's baseline (docs/LOOP.md): a 30 ms skew on the wing-rock run made the
    friction extension gain 13-33 % alone and the loop said ``confounded``; session 14's
    drop-one fits named the skew at 0.86 of the truth. The identity's skew term is first
    order (``M(t - tau) = M - tau M'``), its remainder went to the inertia (1.06) and the
    viscous term (2.2 N m s/rad). Taken to its end (``identity_at_skew``), the skew reads
    within 2 % and neither the bearing nor the inertia is a candidate of the identity any
    more. Since session 18 the bearing's folds are gated by the filter's own likelihood on
    the training blocks, and the filter's bearing takes part of the skew's misfit there
    (13 % alone): drop-one is what keeps it out, as the issue asks."""
    from tools.validate_loop import Case, cases, spec_of

    (case,) = [c for c in cases() if c == Case("wing rock", "time_skew", 0.030)]
    (run,) = parse_spec(spec_of(case, 0), "test")
    frame, meta, _ = simulate_run(run)
    fitted, results = through_fuzzy_fit(frame, meta)
    s = discrepancy.run(fitted, meta, discrepancy.DiscrepancyConfig(), after(**results)).scalars
    assert s["cause"] == "time_skew", s["cause_evidence"]
    assert abs(s["cause_value"] / 0.030 - 1) < 0.02, s["cause_value"]
    t = s["identity_t"]
    assert t["skew"] > 50 and max(t["inertia"], t["coulomb"], t["viscous"]) < 2.0, t
    others = [c for c in s["candidates"] if c["cause"] != "time_skew"]
    # another candidate may gain alone; none adds anything to the skew
    assert all(c.get("added_passes") is not True for c in others), others


def _replay_loop(run_id: str):
    """The loop of a hidden-effect run as the stage builds it, and the stage's config."""
    from rollpipe.models import loop as replay_loop

    frame, meta, _, up = _chain(run_id)
    fz = up.get(FittedFuzzy)
    cfg = discrepancy.DiscrepancyConfig()
    loop = replay_loop.ReplayLoop(
        frame, meta, cfg, fz.model_for(frame), fz.kept(frame), fz.nodes, 0.0
    )
    return loop, cfg


def test_the_skew_refit_of_a_fold_never_sees_its_block(monkeypatch):
    """Issue 13: held-out scoring that is held out. The skew candidate's model is
    refitted on the balance moved by the skew; in the fold that scores block b the refit
    gets the other blocks' points only."""
    from rollpipe.models import loop as replay_loop

    loop, cfg = _replay_loop("hid_skew")
    seen = []
    real = loop.skew_aero

    def spy(tau, use=None):
        seen.append(None if use is None else np.asarray(use).copy())
        return real(tau, use)

    monkeypatch.setattr(loop, "skew_aero", spy)
    score, _ = replay_loop.heldout_rig_gain(loop, "time_skew")
    assert len(seen) == len(score["block_gains_pct"]) == cfg.n_blocks
    for b, use in enumerate(seen):
        assert use is not None and not use[loop.labels == b].any() and use[loop.labels != b].all()
    assert score["gain_pct"] > 50  # still the skew's gain, now honestly held out


def test_a_rig_candidates_fold_baseline_never_sees_its_block(monkeypatch):
    """Issue 13: for rig candidates too, each fold's baseline (and extension) is the
    table refitted on the other blocks' points only."""
    from rollpipe.models import loop as replay_loop

    loop, cfg = _replay_loop("hid_inertia")
    seen = []
    real = replay_loop.fit_fixed

    def spy(x, y, names, nodes, cv_blocks=0):
        seen.append(x.shape[0])
        return real(x, y, names, nodes, cv_blocks)

    monkeypatch.setattr(replay_loop, "fit_fixed", spy)
    score, _ = replay_loop.heldout_rig_gain(loop, "inertia_error")
    sizes = [int(np.sum(loop.kept & (loop.labels != b))) for b in range(cfg.n_blocks)]
    assert seen == sizes  # one refit per fold, on exactly the other blocks' kept points
    assert score["gain_pct"] > 50 and min(score["block_gains_pct"]) > 0


def test_a_skew_fed_back_gives_the_damping_its_sign():
    """Issue 13: accepted extensions are fed back. A 10 ms skew makes least squares'
    damping destabilising (the balance lags the motion it answers); the skew's extension,
    the model refitted on the balance moved back, has the truth's sign and size."""
    result, truth = _loop("hid_skew")
    fb = result.scalars["fed_back"]
    true_d = truth["totals"]["damping_total_median"]  # -0.030
    assert result.scalars["cause"] == "time_skew" and fb["aero_model_refitted"]
    assert fb["damping_total_baseline"] > 0 > fb["damping_total_extended"], fb
    # the model's own accuracy on the same rig without a skew (hid_inertia): -0.027
    assert abs(fb["damping_total_extended"] / true_d - 1) < 0.25, (fb, true_d)


def test_an_inertia_error_fed_back_replays_the_measured_verdict():
    """With classify upstream the extension's whole-run replay is diagnosed by classify's
    own rules: in the identified rig it is the wing rock that was measured; a rig cause
    leaves the aerodynamic derivatives as they are."""
    (run,) = [r for r in load_spec(HIDDEN) if r.run_id == "hid_inertia"]
    frame, meta, _ = simulate_run(run)
    fitted, results = through_fuzzy_fit(frame, meta)
    cl = classify.run(fitted, meta, classify.ClassifyConfig(), after(**results))
    up = after(**results, classify=cl)
    s = discrepancy.run(fitted, meta, discrepancy.DiscrepancyConfig(), up).scalars
    fb = s["fed_back"]
    assert s["cause"] == "inertia_error" and not fb["aero_model_refitted"]
    assert fb["verdict_measured"] == fb["verdict_replay_extended"] == "wing_rock", fb
    assert fb["damping_total_extended"] == fb["damping_total_baseline"]
    assert "fed back (inertia_error)" in s["cause_evidence"]


def test_a_forcing_the_model_lacks_is_unexplained():
    """Issue 13's ``unexplained``: the stable run driven by a narrow-band tunnel
    disturbance (second-order turbulence, damping ratio 0.05 at 4 Hz) that the filter's
    first-order forcing cannot hold and no rig candidate explains: the baseline's
    innovations fail the whiteness test at 1 %, and the loop says so rather than name."""
    from tools.validate_loop import Case, _merge, spec_of

    spec = spec_of(Case("stable", "none"), 0)
    turb = {"shape": "second_order", "damping_ratio": 0.05, "bandwidth_hz": 4.0}
    _merge(spec["runs"][0], {"effects": {"turbulence": turb}, "duration_s": 40.0})
    (run,) = parse_spec(spec, "test")
    frame, meta, _ = simulate_run(run)
    fitted, results = through_fuzzy_fit(frame, meta)
    s = discrepancy.run(fitted, meta, discrepancy.DiscrepancyConfig(), after(**results)).scalars
    a = s["loop_adequacy"]
    assert s["cause"] == "unexplained", s["cause_evidence"]
    assert a["model"] == "baseline" and a["p"] < 0.01 and s["cause_value"] is None
    assert s["cause_evidence"].startswith("unexplained: the baseline model's innovations")


def test_a_bearing_the_identity_cannot_size_is_sized_by_the_likelihood():
    """A bearing of mu r 4e-5 m on the turbulence-driven stable run (session 15's
    ``not_identifiable`` run). The held-out innovations see it (15 nats over five
    blocks); the identity cannot size it (t 2.8: a relative SE of 36 %, above the 30 %
    of ``not_identifiable``), the filter's likelihood can (session 16: the Coulomb-only
    fit, its Cramer-Rao SE ~16 %), so the bearing is named with the likelihood's value,
    the truth within 2 of its SEs, and no viscous term kept (the truth has none)."""
    from tools.validate_loop import Case, _effect_over, spec_of

    case = Case("stable", "bearing_friction", 4e-5, _effect_over("bearing_friction", 4e-5))
    (run,) = parse_spec(spec_of(case, 0), "test")
    frame, meta, _ = simulate_run(run)
    fitted, results = through_fuzzy_fit(frame, meta)
    s = discrepancy.run(fitted, meta, discrepancy.DiscrepancyConfig(), after(**results)).scalars
    (best,) = [c for c in s["candidates"] if c["cause"] == "bearing_friction"]
    assert best["gain_nats"] > discrepancy.DiscrepancyConfig().min_gain_nats
    assert s["identity_se"]["coulomb"] / s["identity_value"]["coulomb"] > 0.3
    ml = best["bearing_ml"]
    assert ml["usable"] and ml["viscous"] == 0.0, ml
    assert s["cause"] == "bearing_friction", s["cause_evidence"]
    assert s["cause_value"] == ml["coulomb"] and best["relative_se"] < 0.3
    assert abs(s["cause_value"] - 4e-5) < 2 * s["cause_stderr"], s["cause_value"]


@cache
def _small_skew(tau_s: float, seed: int) -> dict:
    """The loop's scalars on the suite's wing-rock run with a balance skew of ``tau_s``."""
    from tools.validate_loop import Case, _effect_over, spec_of

    case = Case("wing rock", "time_skew", tau_s, _effect_over("time_skew", tau_s))
    (run,) = parse_spec(spec_of(case, seed), "test")
    frame, meta, _ = simulate_run(run)
    fitted, results = through_fuzzy_fit(frame, meta)
    return discrepancy.run(fitted, meta, discrepancy.DiscrepancyConfig(), after(**results)).scalars


def test_a_skew_the_likelihood_sees_but_the_identity_cannot_size_is_not_identifiable():
    """Issue 13's ``not_identifiable``, on a run built for it: a 0.5 ms skew on the
    limit cycle (seed 0). The filter's held-out likelihood sees it (44 nats over five
    blocks, session 18), but the skew is sized by the identity, whose SE is ~0.15 ms at
    every size (session 17): 30-40 % of it. The gain passes, the parameter does not: the
    label, with the value (the truth within 2 of its SEs) and the SE in the evidence.
    Over seeds 0-6 the label's rate is in docs/LOOP.md (session 18)."""
    s = _small_skew(5e-4, 0)
    cfg = discrepancy.DiscrepancyConfig()
    assert s["cause"] == "not_identifiable", s["cause_evidence"]
    (best,) = [c for c in s["candidates"] if c["cause"] == "time_skew"]
    assert best["gain_nats"] > cfg.min_gain_nats and best["relative_se"] > cfg.max_value_se
    assert s["cause_parameter"] == "skew_s"
    assert abs(s["cause_value"] - 5e-4) < 2 * s["cause_stderr"], s["cause_value"]
    assert s["cause_evidence"].startswith("not_identifiable: time_skew gains held out")


def test_a_small_skew_and_a_bearing_are_confounded_on_the_limit_cycle():
    """Issue 13's ``confounded``, on a run built for it: a 0.3 ms skew on the limit cycle
    (seed 1). On a near-sinusoidal cycle the skew's moment error is
    ``M(t - tau) - M ~ -tau dM/dt = tau I w^2 p``, a torque in phase with the rate: the
    signature of a bearing's damping (a Coulomb bearing's describing function
    ``4 f_c / (pi A w)`` times ``p``). Only the cycle's harmonics tell the two apart, and
    at 0.3 ms they are too weak: the skew and the bearing (its ``f_c`` fitted by the
    filter in each fold) both gain held out (25 and 22 nats, session 18), and neither
    adds to the other in drop-one. Both are in the evidence; no cause is named."""
    s = _small_skew(3e-4, 1)
    cfg = discrepancy.DiscrepancyConfig()
    assert s["cause"] == "confounded", s["cause_evidence"]
    pair = {c["cause"]: c for c in s["candidates"] if "added_passes" in c}
    assert set(pair) == {"time_skew", "bearing_friction"}, s["candidates"]
    assert all(c["gain_nats"] > cfg.min_gain_nats for c in pair.values())
    assert not any(c["added_passes"] for c in pair.values())
    ev = s["cause_evidence"]
    assert ev.startswith("confounded with ") and "time_skew" in ev and "bearing_friction" in ev
