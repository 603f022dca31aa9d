"""classify: verdicts and event times against the simulator's truth, and the paper's
wing-drop criterion on the paper's own numbers."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from rollpipe.io.runfile import read_run
from rollpipe.physics import motion, wingdrop
from rollpipe.plots.classify import classify_figure
from rollpipe.sim import load_spec, simulate_run
from rollpipe.stages import classify, ingest

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "sample_runs"
HIDDEN = ROOT / "configs" / "synth" / "hidden_effects.yaml"
CFG = classify.ClassifyConfig()


def _classify(frame, meta, cfg=CFG):
    ing = ingest.run(frame, meta, ingest.IngestConfig())
    return classify.run(ing.frame, meta, cfg, None)


@cache
def _sample(path: str):
    run = read_run(path)
    truth = yaml.safe_load(Path(path.replace(".csv", ".truth.yaml")).read_text())
    return _classify(run.frame, run.meta), truth


@cache
def _hidden(run_id: str):
    (run,) = [r for r in load_spec(HIDDEN) if r.run_id == run_id]
    frame, meta, truth = simulate_run(run)
    return _classify(frame, meta), truth


SAMPLE_FTR = sorted(str(p) for p in SAMPLES.glob("ftr_*.csv")) + sorted(
    str(p) for p in (SAMPLES / "campaign").glob("*.csv")
)


def _check_against_truth(result, truth):
    s = result.scalars
    assert s["verdict"] == truth["verdict"], (truth["run_id"], s["verdict_evidence"])
    true_times = [e["t_s"] for e in truth.get("events", [])]
    assert len(s["wing_drop_times_s"]) == len(true_times), (s["wing_drop_times_s"], true_times)
    for got, want in zip(s["wing_drop_times_s"], true_times, strict=True):
        assert abs(got - want) < 0.15, (truth["run_id"], got, want)
    assert s["verdict_evidence"] and "\n" not in s["verdict_evidence"]


@pytest.mark.parametrize("path", SAMPLE_FTR, ids=lambda p: Path(p).stem)
def test_sample_runs_get_their_built_for_verdict_and_event_times(path):
    result, truth = _sample(path)
    _check_against_truth(result, truth)
    s = result.scalars
    if truth["verdict"] == "wing_rock":
        assert abs(s["lco_amplitude_deg"] / truth["motion"]["phi_amplitude_deg"] - 1) < 0.05
        f_true = truth["motion"]["dominant_frequency_hz"]
        assert abs(s["lco_frequency_hz"] / f_true - 1) < 0.05, (s["lco_frequency_hz"], f_true)
    else:
        assert s["lco_amplitude_deg"] is None and s["lco_frequency_hz"] is None


HIDDEN_IDS = [r.run_id for r in load_spec(HIDDEN)]


@pytest.mark.parametrize("run_id", HIDDEN_IDS)
def test_hidden_effect_runs_get_their_verdict(run_id):
    result, truth = _hidden(run_id)
    _check_against_truth(result, truth)


def test_wing_drop_event_column_marks_each_departure():
    result, truth = _sample(str(SAMPLES / "ftr_wingdrops_a9p57.csv"))
    frame = result.frame
    t = frame["time_s"].to_numpy()
    event = frame["wing_drop_event"].to_numpy()
    assert event.dtype == bool and 0 < event.mean() < 0.2
    for e in truth["events"]:
        assert event[np.abs(t - e["t_s"]) < 0.05].any(), e["t_s"]
    levels = result.scalars["well_levels_deg"]
    assert len(levels) == 2 and abs(levels[0] + 14.8) < 2.0 and abs(levels[1] - 15.25) < 2.0


def test_divergent_needs_a_roll_stop_or_a_growing_envelope():
    result, _ = _hidden("divergent_a6")
    assert "roll stop" in result.scalars["verdict_evidence"]
    assert result.scalars["envelope_growth_1_s"] > 0


# --- the paper's criterion on the paper's numbers (Section IV, runs 319 and 376) ---

ALPHA_319 = np.deg2rad(7.85)


def test_paper_run_319_wing_drop_at_50_717_s_not_at_12_76_s():
    # [Cl_alpha_phi, Cl_phi] at the two instants; C_phi = Cl_phi + Cl_alpha_phi alpha
    c_phi = np.array([0.00924 + -0.08259 * ALPHA_319, -0.00099 + -0.01171 * ALPHA_319])
    assert np.all(c_phi < 0)  # against the run: C_phi is "always positive" elsewhere
    d_alphaphi = np.array([0.00204, 0.00088])
    d_phi = np.array([-0.00168, 0.00068])
    flags = wingdrop.paper_criterion(c_phi, d_alphaphi, d_phi, CFG.small_cl, run_sign=+1.0)
    assert flags.tolist() == [False, True]


def test_paper_run_376_seven_instants():
    times = np.array([4.16, 12.24, 15.79, 19.74, 22.48, 25.941, 26.571])
    d_alphaphi = np.array([0.00003, 0.00001, 0.00026, 0.00326, 0.00107, 0.00003, 0.00007])
    d_phi = np.array([0.0069, 0.0066, 0.0064, 0.00871, 0.00667, 0.0063, 0.00616])
    # a run whose C_phi is mostly negative and changes sign at the seven instants
    t = np.round(np.arange(0.0, 30.0, 0.001), 3)
    c_phi = np.full(t.size, -0.01)
    da = np.full(t.size, -0.002)  # opposite signs elsewhere: no wing drop there
    dp = np.full(t.size, 0.0065)
    at = np.searchsorted(t, times)
    c_phi[at], da[at], dp[at] = 0.002, d_alphaphi, d_phi
    flags = wingdrop.paper_criterion(c_phi, da, dp, CFG.small_cl)
    found = [a for a, _ in wingdrop.instants(t, flags, CFG.merge_s)]
    np.testing.assert_allclose(found, times)
    # "small" is what decides 19.74 s (0.00326 beside 0.00871)
    strict = wingdrop.paper_criterion(c_phi, da, dp, 0.003)
    assert not strict[at[3]] and strict[at[[0, 1, 2, 4, 5, 6]]].all()


def test_stiffness_against_run_respects_its_standard_error():
    k = np.array([0.01, 0.012, -0.001, -0.004, 0.011, np.nan])
    se = np.full(6, 0.001)
    flags, sign = wingdrop.stiffness_against_run(k, se, n_se=2.0)
    assert sign == 1.0 and flags.tolist() == [False, False, False, True, False, False]


# --- motion primitives ---


def test_swings_of_a_clean_sine_give_amplitude_and_period():
    t = np.arange(0.0, 20.0, 0.005)
    x = 12.0 * np.sin(2 * np.pi * 0.8 * t) + 0.05 * np.random.default_rng(0).normal(size=t.size)
    sw = motion.swings(t, x, 0.5)
    assert abs(np.median(sw.amplitude) - 12.0) < 0.1
    assert abs(2 * np.median(sw.half_period) - 1.25) < 0.01
    growth, se = motion.envelope_growth(sw)
    assert abs(growth) < 3 * se + 1e-3


def test_envelope_growth_of_a_growing_oscillation():
    t = np.arange(0.0, 10.0, 0.005)
    x = np.exp(0.2 * t) * np.sin(2 * np.pi * 1.0 * t)
    growth, se = motion.envelope_growth(motion.swings(t, x, 0.1))
    assert abs(growth - 0.2) < 0.01


def test_wells_and_events_of_a_two_level_signal():
    t = np.arange(0.0, 30.0, 0.005)
    level = np.where(t < 10, 2.0, np.where(t < 20, 20.0, 2.0))
    x = level + 0.8 * np.sin(2 * np.pi * 2.0 * t)
    avg = motion.moving_average(x, 200)
    wells = motion.find_wells(avg, 0.005, 1.0, 1.0, 5.0)
    np.testing.assert_allclose(wells.levels, [2.0, 20.0], atol=0.3)
    events = motion.well_events(t, x, wells.levels, wells.barriers, x_commit=avg)
    assert [round(e.t_s) for e in events] == [10, 20]
    # a limit cycle averages to one well: no events
    lco = 15.0 * np.sin(2 * np.pi * 2.0 * t)
    lco_avg = motion.moving_average(lco, 200)
    assert motion.find_wells(lco_avg, 0.005, 1.0, 1.0, 5.0).levels.size == 1


def test_classify_says_which_column_is_missing():
    frame = pd.DataFrame({"time_s": [0.0, 0.1]})
    with pytest.raises(Exception, match="phi_rad"):
        classify.run(frame, {"run_id": "x"}, CFG, {})


def test_stationary_stable_run_reports_its_ml_damping_and_a_decay_does_not():
    """Without the friction stage the likelihood's damping is the motion's total (the
    sample bearing's share included, ~ -0.08: more negative than the aerodynamic truth);
    the evidence says so. With the bearing: tests/stages/test_classify_ml.py."""
    result, truth = _sample(str(SAMPLES / "ftr_stable_a6.csv"))
    s = result.scalars
    assert abs(s["spectral_damping_total"] / truth["totals"]["damping_total_median"] - 1) < 0.15
    assert s["ml_status"] == "ok" and s["ml_method"] == "filter"
    assert s["damping_ml"] < truth["totals"]["damping_total_median"]
    assert "maximum likelihood" in s["verdict_evidence"]
    assert "friction stage not run" in s["verdict_evidence"]
    decay, _ = _sample(str(SAMPLES / "campaign" / "camp_t06.csv"))  # released from 25 deg
    assert "spectral_damping_total" not in decay.scalars
    assert decay.scalars["ml_status"].startswith("not computed: not stationary")


def test_classify_figure_draws_the_spectrum_of_a_stationary_stable_run():
    result, _ = _sample(str(SAMPLES / "ftr_stable_a6.csv"))
    figs = classify_figure(result.frame, result.scalars, {"run_id": "ftr_stable_a6"})
    (fig,) = figs.values()
    assert len(fig.axes[0].child_axes) == 1  # the spectrum inset (no K panel: ingest only)
    wing_rock, _ = _sample(str(SAMPLES / "ftr_wingrock_a4p85.csv"))
    (fig2,) = classify_figure(wing_rock.frame, wing_rock.scalars, {"run_id": "w"}).values()
    assert not fig2.axes[0].child_axes
