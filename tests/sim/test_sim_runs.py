"""Whole synthetic runs: determinism, where each effect appears, truth, sample runs."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from rollpipe.io.runfile import read_run
from rollpipe.physics.kinematics import ftr_alpha_beta
from rollpipe.sim import presets, simulate_run, simulate_spec
from rollpipe.sim.spec import parse_spec

ROOT = Path(__file__).resolve().parents[2]
SAMPLE_SPEC = ROOT / "configs" / "synth" / "sample_runs.yaml"

ALL_EFFECTS = {
    "turbulence": {"rms_cl": 3e-4, "bandwidth_hz": 8.0},
    "balance_noise": {"rms_cl": 1e-4},
    "vibration": {"rms_cl": 6e-4, "frequency_hz": 45.0, "damping_ratio": 0.03},
    "spikes": {"rate_per_s": 0.5, "amplitude_cl": 4e-3},
    "encoder": {"noise_deg": 0.03, "resolution_deg": 0.0055},
    "normal_force_noise": {"rms_n": 20.0},
    "time_skew": {"balance_delay_s": 0.012},
    "inertia_error": {"fraction": 0.08},
}

RUN = presets.ftr_spec(
    "r",
    {**presets.WING_ROCK_AERO, "cl_alphadot": 0.5},
    verdict="wing_rock",
    seed=7,
    duration_s=10.0,
    initial={"phi_deg": 10.0},
)
for _key in ("static_friction_factor", "roll_stop_deg"):  # this run keeps the rig defaults
    del RUN["rig"][_key]


def make(effects: dict | None = None, **over) -> tuple:
    run = copy.deepcopy(RUN)
    run["effects"] = copy.deepcopy(effects or {})
    run.update(over)
    return simulate_run(parse_spec({"runs": [run]}, "t.yaml")[0])


@pytest.fixture(scope="session")
def clean():
    return make()


@pytest.fixture(scope="session")
def noisy():
    return make(ALL_EFFECTS)


def _spec_file(tmp_path: Path, seed: int) -> Path:
    run = copy.deepcopy(RUN)
    run["effects"] = ALL_EFFECTS
    run["seed"] = seed
    fo = {
        "run_id": "fo_{frequency_hz}",
        "test_type": "forced_oscillation",
        "duration_s": 5.0,
        "sample_rate_hz": 100.0,
        "seed": seed,
        "flow": {"mach": 0.1, "velocity_mps": 40.0},
        "geometry": {"span_m": 1.36},
        "motion": {"alpha_deg": 25.0},
        "forcing": {"type": "sine", "amplitude_deg": 5.0},
        "response": {"c_att": -0.05, "lags": [{"c_sep": -0.1, "t": 8.0}], "noise_rms": 1e-4},
        "sweep": {"forcing.frequency_hz": [1.0, 2.0]},
    }
    path = tmp_path / f"spec{seed}.yaml"
    path.write_text(yaml.safe_dump({"runs": [run, fo]}))
    return path


def _folder_bytes(folder: Path) -> dict[str, bytes]:
    """Bytes of the files of ``folder`` (sub-folders such as campaign/ have their own spec)."""
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def test_same_spec_same_bytes_and_other_seed_other_noise(tmp_path: Path):
    spec = _spec_file(tmp_path, 7)
    a = simulate_spec(spec, tmp_path / "a")
    b = simulate_spec(spec, tmp_path / "b")
    assert [p.name for p in b] == [p.name for p in a]
    assert [p.name for p in a] == ["r.csv", "fo_1.0.csv", "fo_2.0.csv"]
    ba, bb = _folder_bytes(tmp_path / "a"), _folder_bytes(tmp_path / "b")
    assert set(ba) == {
        f"{s}{ext}" for s in ("r", "fo_1.0", "fo_2.0") for ext in (".csv", ".yaml", ".truth.yaml")
    }
    assert ba == bb
    other = simulate_spec(_spec_file(tmp_path, 8), tmp_path / "c")
    for pa, pc in zip(a, other, strict=True):
        ra, rc = read_run(pa).frame, read_run(pc).frame
        col = "cl"
        assert not np.allclose(ra[col], rc[col])
        np.testing.assert_array_equal(ra["time_s"], rc["time_s"])


def test_written_runs_read_back_per_run_format(tmp_path: Path):
    paths = simulate_spec(_spec_file(tmp_path, 7), tmp_path / "o")
    run = read_run(paths[0])
    assert run.meta["test_type"] == "free_to_roll"
    assert list(run.frame.columns) == ["time_s", "phi_deg", "cl", "normal_force_n"]
    assert not run.sampling["resampled"]
    truth = yaml.safe_load((tmp_path / "o" / "r.truth.yaml").read_text())
    assert truth["verdict"] == "wing_rock"
    assert "verdict" not in run.meta  # truth stays out of the metadata
    assert truth["true_parameters"]["ixx_kgm2"] == 0.9
    fo = read_run(paths[1])
    assert fo.meta["motion_variable"] == "beta_deg" and fo.meta["response"] == "cl"


def test_each_effect_goes_where_it_belongs(clean, noisy):
    fc, mc, tc = clean
    fn, mn, tn = noisy
    # turbulence drives the motion, so the true motion differs; compare effect by effect
    enc_only = make({"encoder": ALL_EFFECTS["encoder"]})[0]
    d_phi = enc_only["phi_deg"] - fc["phi_deg"]
    assert 0.02 < d_phi.std() < 0.04
    np.testing.assert_array_equal(enc_only["cl"], fc["cl"])
    bal_only = make(
        {k: ALL_EFFECTS[k] for k in ("balance_noise", "vibration", "spikes", "normal_force_noise")}
    )[0]
    np.testing.assert_array_equal(bal_only["phi_deg"], fc["phi_deg"])
    d_cl = (bal_only["cl"] - fc["cl"]).to_numpy()
    # vibration: a narrow peak at 45 Hz in the difference
    spec = np.abs(np.fft.rfft(d_cl)) ** 2
    f = np.fft.rfftfreq(d_cl.size, 0.005)
    assert abs(f[np.argmax(spec)] - 45.0) < 2.0
    assert np.sum(np.abs(d_cl) > 1.5e-3) >= 1  # spikes
    turb = make({"turbulence": ALL_EFFECTS["turbulence"]})[0]
    assert not np.allclose(turb["phi_deg"], fc["phi_deg"], atol=0.05)  # it drives the motion
    # inertia error: metadata only
    assert mn["ixx_kgm2"] == pytest.approx(0.9 * 1.08)
    assert mc["ixx_kgm2"] == 0.9 and tn["true_parameters"]["ixx_kgm2"] == 0.9


def test_balance_holds_aero_moment_not_friction(clean):
    """Without noise, cl = Cl_aero of the true state exactly (no friction in it)."""
    frame, meta, truth = clean
    series = truth["totals"]["series"]
    t = frame["time_s"].to_numpy()
    idx = np.searchsorted(t, series["time_s"])
    np.testing.assert_allclose(frame["cl"].to_numpy()[idx], series["cl_aero"], rtol=1e-5, atol=1e-9)
    assert truth["friction"]["coulomb_torque_nm_median"] > 0


def test_time_skew_delays_balance_against_encoder(clean):
    delay = 0.012
    skewed = make({"time_skew": {"balance_delay_s": delay}})[0]
    fc = clean[0]
    t = fc["time_s"].to_numpy()
    np.testing.assert_array_equal(skewed["phi_deg"], fc["phi_deg"])
    shifted = np.interp(t - delay, t, fc["cl"].to_numpy())
    ok = t > 0.05
    amp = np.abs(fc["cl"]).max()
    assert np.max(np.abs(skewed["cl"].to_numpy()[ok] - shifted[ok])) < 2e-3 * amp
    assert np.max(np.abs(skewed["cl"].to_numpy()[ok] - fc["cl"].to_numpy()[ok])) > 0.05 * amp


def test_normal_force_column_is_lift_direction_load(clean):
    frame, meta, truth = clean
    alpha, _ = ftr_alpha_beta(np.radians(frame["phi_deg"]), math.radians(4.85))
    expected = 29800.0 * 0.465 * (0.02 + 4.0 * alpha)
    np.testing.assert_allclose(frame["normal_force_n"], expected, rtol=1e-6)


def test_truth_totals_match_the_derivative_model(clean):
    frame, meta, truth = clean
    s = truth["totals"]["series"]
    phi = np.radians(s["phi_deg"])
    p_hat = np.asarray(s["p_hat"])
    th = math.radians(4.85)
    alpha, beta = ftr_alpha_beta(phi, th)
    dbdphi = np.sin(alpha)
    dadphi = -np.sin(phi) * np.tan(th) * np.cos(alpha) ** 2
    # damping_total = Clp + Clbetadot(beta) dbeta/dphi + Clalphadot dalpha/dphi
    damping = -0.30 + (4.0 - 2060.0 * beta**2) * dbdphi + 0.5 * dadphi
    np.testing.assert_allclose(s["damping_total"], damping, rtol=1e-4, atol=1e-6)
    # dcl/dphi: static part along the path, plus the beta-dependence of Clbetadot
    # (Clbeta(alpha) is constant here: alpha dependence none)
    betadot_hat = np.cos(phi) * np.sin(th) * p_hat / np.cos(beta)
    static = (-0.10 - 3 * 20.0 * beta**2) * dbdphi
    rate = 2 * (-2060.0) * beta * dbdphi * betadot_hat
    np.testing.assert_allclose(s["dcl_dphi_total"], static + rate, rtol=1e-3, atol=1e-6)


def test_wing_rock_truth_shows_sign_change_of_damping(clean):
    frame, meta, truth = clean
    s = truth["totals"]["series"]
    phi = np.abs(np.asarray(s["phi_deg"]))
    d = np.asarray(s["damping_total"])
    assert d[phi < 3].mean() > 0 > d[phi > 15].mean()


@pytest.fixture(scope="session")
def sample_folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("sample_runs")
    simulate_spec(SAMPLE_SPEC, out)
    return out


def _truths(folder: Path) -> dict[str, dict]:
    return {
        p.name[: -len(".truth.yaml")]: yaml.safe_load(p.read_text())
        for p in sorted(folder.glob("*.truth.yaml"))
    }


def test_sample_runs_regenerate_byte_for_byte(sample_folder):
    committed = ROOT / "sample_runs"
    if not committed.is_dir():
        pytest.skip("sample_runs/ not generated")
    assert _folder_bytes(sample_folder) == _folder_bytes(committed)
    total = sum(p.stat().st_size for p in committed.rglob("*") if p.is_file())
    assert total <= 6e6


def test_sample_runs_show_what_they_were_built_to_show(sample_folder):
    truths = _truths(sample_folder)
    verdicts = {k: v.get("verdict") for k, v in truths.items() if v["test_type"] == "free_to_roll"}
    assert sorted(set(verdicts.values())) == ["stable", "wing_drop", "wing_rock"]
    rock = truths["ftr_wingrock_a4p85"]
    assert rock["motion"]["phi_amplitude_deg"] > 10 and rock["n_events"] == 0
    assert rock["spec"]["rig"]["theta_deg"] == 4.85
    single = truths["ftr_wingdrop_a7p85"]
    assert single["n_events"] == 1 and single["spec"]["rig"]["theta_deg"] == 7.85
    multi = truths["ftr_wingdrops_a9p57"]
    assert multi["n_events"] >= 4 and multi["spec"]["rig"]["theta_deg"] == 9.57
    peaks = [abs(e["peak_phi_deg"]) for e in multi["events"]]
    assert max(peaks) - min(peaks) > 2.0  # roll-off angles of changing size
    for run in ("ftr_stable_a6", "ftr_friction_a6"):
        assert truths[run]["n_events"] == 0 and truths[run]["motion"]["phi_std_deg"] < 3
    assert truths["ftr_friction_a6"]["friction"]["stuck_fraction"] > 0.2
    assert truths["ftr_stable_a6"]["friction"]["stuck_fraction"] < 0.05
    lag = truths["ftr_lag_a6"]
    assert lag["spec"]["aero"]["model"] == "lag" and lag["motion"]["phi_amplitude_deg"] > 10
    sines = [v for v in truths.values() if v["test_type"] == "forced_oscillation"]
    n_sine = sum(1 for v in sines if v["spec"]["forcing"]["type"] == "sine")
    assert n_sine >= 6 and len({v["spec"]["motion"]["alpha_deg"] for v in sines}) == 1
    assert any(v["spec"]["forcing"]["type"] == "sweep" for v in sines)
    for v in truths.values():
        assert v["spec"]["flow"]["mach"] in (0.8, 0.12)


def test_goman_khrabrov_run_is_antisymmetric_and_starts_at_rest_state():
    from rollpipe.sim.aero import model_from_spec
    from rollpipe.sim.truth import static_cl

    gk = {
        "model": "goman_khrabrov",
        "cl_beta": [-0.06],
        "cl_p": -0.3,
        "c_gk": 0.0012,
        "alpha_star_deg": 8.0,
        "width_deg": 1.0,
        "tau1": 15.0,
        "tau2": 2.0,
    }
    run = copy.deepcopy(RUN)
    run.update(aero=gk, verdict="wing_drop", duration_s=3.0)
    run["rig"]["theta_deg"] = 8.0
    spec = parse_spec({"runs": [run]}, "t.yaml")[0]
    model = model_from_spec(spec.aero, 1.36, 262.0, 8.0)
    phi = np.radians(np.linspace(1.0, 30.0, 30))
    th = math.radians(8.0)
    np.testing.assert_allclose(static_cl(model, th, -phi), -static_cl(model, th, phi), atol=1e-12)
    # the separation adds a destabilising slope near alpha* (loss of lateral stability)
    att = static_cl(model.attached, th, np.radians([0.5]))[0]
    assert static_cl(model, th, np.radians([0.5]))[0] > att
    frame, meta, truth = simulate_run(spec)
    assert len(truth["integration"]["initial_state"]) == 2
    assert "dcl_dphi_quasi_steady" in truth["totals"]["series"]


def test_parquet_format_reads_back(tmp_path: Path):
    run = copy.deepcopy(RUN)
    run.update(format="parquet", duration_s=2.0)
    spec = tmp_path / "p.yaml"
    spec.write_text(yaml.safe_dump({"runs": [run]}))
    (path,) = simulate_spec(spec, tmp_path / "o")
    assert path.suffix == ".parquet"
    back = read_run(path)
    assert back.frame.shape == (401, 4) and back.meta["run_id"] == "r"


def test_identified_model_replays_the_clean_run_from_metadata(clean):
    """Closed loop: the true model through simulate_ftr on the metadata rig reproduces phi."""
    from rollpipe.physics.aero_states import DerivativeModel
    from rollpipe.physics.rig import rig_from_metadata
    from rollpipe.physics.rig_integrator import simulate_ftr

    frame, meta, truth = clean
    rig = rig_from_metadata(meta, friction=True)
    assert rig.ixx_kgm2 == 0.9 and rig.bearing_mu == 0.004
    # the run's own normal-force slope and viscous term are truth, not metadata
    tp = truth["true_parameters"]
    from dataclasses import replace

    rig = replace(rig, cn0=tp["cn0"], cn_alpha=tp["cn_alpha"], viscous_nms=tp["viscous_nms"])
    a = truth["spec"]["aero"]
    model = DerivativeModel(
        rig.b_over_2v,
        math.radians(4.85),
        cl_beta=tuple(a["cl_beta"]),
        cl_beta3=a["cl_beta3"],
        cl_p=a["cl_p"],
        cl_betadot=a["cl_betadot"],
        cl_betadot_beta2=a["cl_betadot_beta2"],
        cl_alphadot=a["cl_alphadot"],
    )
    t = frame["time_s"].to_numpy()
    res = simulate_ftr(model, t, math.radians(10.0), 0.0, rig)
    np.testing.assert_allclose(np.degrees(res.phi_rad), frame["phi_deg"], atol=1e-6)


def test_presets_agree_with_the_sample_spec():
    spec = yaml.safe_load((ROOT / "configs" / "synth" / "sample_runs.yaml").read_text())
    d = spec["defaults"]
    assert d["flow"] == {**presets.FLOW, "reynolds": d["flow"]["reynolds"]}
    assert d["geometry"] == presets.GEOMETRY
    assert d["rig"] == presets.RIG
    assert d["normal_force"] == presets.NORMAL_FORCE
    assert d["effects"] == presets.SAMPLE_EFFECTS
    (rock,) = [r for r in spec["runs"] if r["run_id"] == "ftr_wingrock_a4p85"]
    assert rock["aero"] == presets.WING_ROCK_AERO
