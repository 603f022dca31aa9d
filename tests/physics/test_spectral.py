"""Model-free damping of turbulence-driven runs from the roll angle's spectrum."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.signal import lfilter

from rollpipe.io.runfile import read_run
from rollpipe.physics.spectral import resonance_fit, rig_totals
from rollpipe.sim import load_spec, simulate_run

ROOT = Path(__file__).resolve().parents[2]


def test_resonance_of_a_white_noise_driven_oscillator():
    # phi'' + 2 zeta wn phi' + wn^2 phi = white noise, exactly discretised (impulse invariance)
    rng = np.random.default_rng(0)
    dt, wn, zeta = 0.005, 2 * np.pi * 2.0, 0.3
    wd = wn * np.sqrt(1 - zeta**2)
    r = np.exp(-zeta * wn * dt)
    a = [1.0, -2 * r * np.cos(wd * dt), r**2]
    x = lfilter([0.0, r * np.sin(wd * dt)], a, rng.standard_normal(120_000))
    res = resonance_fit(np.arange(x.size) * dt, x)
    assert abs(res.frequency_hz / 2.0 - 1) < 0.03
    assert abs(res.zeta / zeta - 1) < 0.1, res


def test_stable_sample_run_damping_from_its_spectrum():
    path = ROOT / "sample_runs" / "ftr_stable_a6.csv"
    run = read_run(path)
    truth = yaml.safe_load(path.with_suffix(".truth.yaml").read_text())["totals"]
    res = resonance_fit(run.frame["time_s"].to_numpy(), np.deg2rad(run.frame["phi_deg"]))
    totals = rig_totals(res, run.meta)
    # the least-squares fuzzy model gets +0.047 here (docs/IDENTIFICATION.md)
    assert abs(totals["damping_total"] / truth["damping_total_median"] - 1) < 0.15, totals
    assert abs(totals["stiffness_k"] / truth["stiffness_k_median"] - 1) < 0.15, totals


@pytest.mark.parametrize("theta", [4.0, 6.0, 8.0])
def test_short_stable_runs_get_the_sign_and_size(theta):
    spec = ROOT / "configs" / "synth" / "hidden_effects.yaml"
    (run,) = [r for r in load_spec(spec) if r.run_id == f"sweep_t{theta}_s1"]
    frame, meta, truth = simulate_run(run)
    res = resonance_fit(frame["time_s"].to_numpy(), np.deg2rad(frame["phi_deg"]))
    damping = rig_totals(res, meta)["damping_total"]
    true = truth["totals"]["damping_total_median"]
    assert damping < 0 and 0.5 < damping / true < 1.2, (damping, true)


def test_too_short_a_record_gives_none():
    t = np.arange(0.0, 0.3, 0.005)
    assert resonance_fit(t, np.sin(t)) is None
