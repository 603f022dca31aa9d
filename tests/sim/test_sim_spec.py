"""Spec validation: one-line errors naming the file and key path; sweep expansion."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from rollpipe.errors import ConfigError, RollpipeError
from rollpipe.sim import load_spec, parse_spec

BASE = {
    "defaults": {
        "test_type": "free_to_roll",
        "duration_s": 2.0,
        "sample_rate_hz": 100.0,
        "flow": {"mach": 0.8, "qbar_pa": 29800.0, "velocity_mps": 262.0},
        "geometry": {"span_m": 1.36, "area_m2": 0.465},
        "rig": {"theta_deg": 5.0, "ixx_kgm2": 0.9},
    },
    "runs": [
        {"run_id": "a", "verdict": "stable", "aero": {"model": "derivative", "cl_beta": -0.1}},
        {"run_id": "b", "verdict": "stable", "aero": {"model": "polynomial", "a1": -0.01}},
        {"run_id": "c", "verdict": "wing_rock", "aero": {"model": "derivative"}},
    ],
}


def spec_with(edit) -> dict:  # noqa: ANN001
    data = copy.deepcopy(BASE)
    edit(data)
    return data


def test_base_spec_is_valid():
    runs = parse_spec(BASE, "spec.yaml")
    assert [r.run_id for r in runs] == ["a", "b", "c"]
    assert runs[0].aero.cl_beta == (-0.1,)
    assert runs[0].rig.ixx_kgm2 == 0.9 and runs[0].effects.turbulence.rms_cl == 0.0
    with pytest.raises(AttributeError):
        runs[0].rig.ixx_kgm2 = 1.0  # frozen


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            lambda d: d["runs"][2]["aero"].update(model="foo"),
            "spec.yaml: runs[2].aero.model: expected one of derivative, polynomial, lag, "
            "goman_khrabrov, found 'foo'",
        ),
        (
            lambda d: d["runs"][1].update(rig={"ixx_kgm2": -0.5}),
            "spec.yaml: runs[1].rig.ixx_kgm2: expected a number > 0, found -0.5",
        ),
        (
            lambda d: d["defaults"].pop("duration_s"),
            "spec.yaml: runs[0].duration_s: required, missing",
        ),
        (
            lambda d: d["runs"][0]["aero"].update(cl_betdot=1.0),
            "spec.yaml: runs[0].aero.cl_betdot: unknown key (did you mean 'cl_betadot'?)",
        ),
        (
            lambda d: d["runs"][0].update(rig={"theta_deg": "five"}),
            "spec.yaml: runs[0].rig.theta_deg: expected a number, found 'five'",
        ),
        (
            lambda d: d["runs"][0].update(effects={"turbulance": {"rms_cl": 1e-4}}),
            "spec.yaml: runs[0].effects.turbulance: unknown key (did you mean 'turbulence'?)",
        ),
        (
            lambda d: d["runs"][0].update(verdict="wingrock"),
            "spec.yaml: runs[0].verdict: expected one of divergent, wing_drop, wing_rock, "
            "roll_off, stable, found 'wingrock'",
        ),
        (
            lambda d: d["runs"][1].update(run_id="a"),
            "spec.yaml: runs[1].run_id: expected a unique id, found 'a' again",
        ),
        (
            lambda d: d["runs"][0].pop("aero"),
            "spec.yaml: runs[0].aero: required for free_to_roll, missing",
        ),
        (
            lambda d: d.update(run=[]),
            "spec.yaml: run: unknown key (did you mean 'runs'?)",
        ),
        (
            lambda d: d["runs"][0].update(seed=1.5),
            "spec.yaml: runs[0].seed: expected an integer, found 1.5",
        ),
        (
            lambda d: d["runs"][0]["aero"].update(model="lag"),
            "spec.yaml: runs[0].aero.c_sep: required, missing",
        ),
        (
            lambda d: d["runs"][0].update(
                effects={"vibration": {"rms_cl": 1e-4, "frequency_hz": 60.0}}
            ),
            "spec.yaml: runs[0].effects.vibration.frequency_hz: expected < 0.45 x "
            "sample_rate_hz = 45, found 60",
        ),
    ],
    ids=[
        "unknown_model",
        "negative_inertia",
        "missing_key",
        "unknown_key",
        "wrong_type",
        "misspelt_section",
        "bad_verdict",
        "duplicate_id",
        "missing_aero",
        "top_level",
        "int_type",
        "lag_needs_c_sep",
        "vibration_above_nyquist",
    ],
)
def test_bad_spec_one_line_error(edit, message):  # noqa: ANN001
    with pytest.raises(ConfigError) as info:
        parse_spec(spec_with(edit), "spec.yaml")
    text = str(info.value)
    assert text == message
    assert "\n" not in text
    assert isinstance(info.value, RollpipeError)


def test_sweep_expands_with_placeholders():
    def edit(d):  # noqa: ANN001, ANN202
        d["runs"] = [
            {
                "run_id": "ftr_t{theta_deg}_s{seed}",
                "verdict": "stable",
                "aero": {"model": "derivative", "cl_beta": -0.1},
                "sweep": {"rig.theta_deg": [4.0, 6.0], "seed": [1, 2, 3]},
            }
        ]

    runs = parse_spec(spec_with(edit), "spec.yaml")
    assert [r.run_id for r in runs] == [
        "ftr_t4.0_s1",
        "ftr_t4.0_s2",
        "ftr_t4.0_s3",
        "ftr_t6.0_s1",
        "ftr_t6.0_s2",
        "ftr_t6.0_s3",
    ]
    assert [r.rig.theta_deg for r in runs] == [4.0] * 3 + [6.0] * 3
    assert runs[0].rig.ixx_kgm2 == 0.9  # the rest of the defaults survive the sweep


def test_sweep_of_a_bad_value_names_the_key():
    def edit(d):  # noqa: ANN001, ANN202
        d["runs"][0]["sweep"] = {"rig.ixx_kgm2": [0.9, 0.0]}

    with pytest.raises(
        ConfigError, match=r"runs\[0\]\(sweep 1\)\.rig\.ixx_kgm2: expected a number > 0"
    ):
        parse_spec(spec_with(edit), "spec.yaml")


def test_yaml_syntax_and_missing_file(tmp_path: Path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("runs: [\n  - {run_id: a\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: YAML syntax error at line \d+"):
        load_spec(bad)
    with pytest.raises(ConfigError, match="expected a readable file"):
        load_spec(tmp_path / "nope.yaml")


def test_all_shipped_specs_are_valid():
    specs = sorted(Path(__file__).resolve().parents[2].joinpath("configs", "synth").glob("*.yaml"))
    assert specs, "configs/synth/*.yaml missing"
    for spec in specs:
        assert load_spec(spec)


def test_cli_bad_spec_exits_2_with_one_line(tmp_path: Path):
    cli = pytest.importorskip("rollpipe.cli")
    if not hasattr(cli, "app"):
        pytest.skip("CLI not wired")
    spec = tmp_path / "spec.yaml"
    data = spec_with(lambda d: d["runs"][1].update(rig={"ixx_kgm2": -0.5}))
    spec.write_text(yaml.safe_dump(data))
    result = CliRunner().invoke(cli.app, ["simulate", str(spec), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1
    assert "runs[1].rig.ixx_kgm2: expected a number > 0, found -0.5" in lines[0]


@pytest.mark.parametrize("key", ["run_id", "ixx_kgm2", "theta_deg"])
def test_meta_cannot_override_simulated_keys(tmp_path: Path, key: str):
    from rollpipe.sim import simulate_spec

    data = spec_with(lambda d: d["runs"][0].update(meta={key: "x", "model": "m"}))
    data["runs"] = data["runs"][:1]
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump(data))
    with pytest.raises(
        ConfigError, match=rf"spec.yaml: runs\[0\]\.meta\.{key}: set by the simulator"
    ):
        simulate_spec(spec, tmp_path / "o")


FO_RUN = {
    "run_id": "fo",
    "test_type": "forced_oscillation",
    "duration_s": 5.0,
    "sample_rate_hz": 100.0,
    "flow": {"mach": 0.1, "velocity_mps": 40.0},
    "geometry": {"span_m": 1.36},
    "motion": {"alpha_deg": 25.0},
    "forcing": {"type": "sine", "frequency_hz": 1.0, "amplitude_deg": 5.0},
    "response": {"c_att": -0.05},
}


@pytest.mark.parametrize(
    ("forcing", "message"),
    [
        ({"type": "sine", "amplitude_deg": 5.0}, "runs[0].forcing.frequency_hz: required for sine"),
        ({"type": "sweep", "amplitude_deg": 5.0}, "runs[0].forcing.band_hz: required for sweep"),
        (
            {"type": "sweep", "amplitude_deg": 5.0, "band_hz": [0.1, 2.0], "frequency_hz": 1.0},
            "runs[0].forcing.frequency_hz: not used for sweep forcing",
        ),
        (
            {"type": "sine", "amplitude_deg": 5.0, "frequency_hz": 60.0},
            "runs[0].forcing: expected frequencies < 0.45 x sample_rate_hz = 45, found 60 Hz",
        ),
        (
            {"type": "sweep", "amplitude_deg": 5.0, "band_hz": [2.0, 1.0]},
            "runs[0].forcing.band_hz: expected [lo, hi] with 0 <= lo < hi",
        ),
    ],
)
def test_bad_forcing(forcing, message):  # noqa: ANN001
    run = copy.deepcopy(FO_RUN)
    run["forcing"] = forcing
    with pytest.raises(ConfigError) as info:
        parse_spec({"runs": [run]}, "spec.yaml")
    assert str(info.value).startswith(f"spec.yaml: {message}")


def test_forced_oscillation_refuses_free_to_roll_sections():
    run = copy.deepcopy(FO_RUN)
    run["aero"] = {"model": "derivative"}
    with pytest.raises(ConfigError, match=r"runs\[0\]\.aero: not used for forced_oscillation"):
        parse_spec({"runs": [run]}, "spec.yaml")
    assert parse_spec({"runs": [FO_RUN]}, "spec.yaml")[0].response.lags == ()
