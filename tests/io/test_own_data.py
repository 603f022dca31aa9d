"""A campaign's own files: column map, run log, metadata defaults, MATLAB runs (issue 17)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import scipy.io

from rollpipe.config import load_config
from rollpipe.errors import ConfigError, RunDataError
from rollpipe.io.runfile import discover_runs, input_hash, read_run
from tests.conftest import FTR_META, ftr_frame

#: the campaign's own names: seconds in ms, roll in radians, the rolling moment in N m
OWN_COLUMNS = """columns:
  Zeit: {column: time_s, unit: ms}
  Roll: {column: phi_deg, unit: rad}
  L_Nm: {column: cl, unit: N m}
"""


def own_frame() -> pd.DataFrame:
    """``ftr_frame`` as a data system logs it (ms, rad, N m)."""
    f = ftr_frame()
    qsb = FTR_META["qbar_pa"] * FTR_META["area_m2"] * FTR_META["span_m"]
    return pd.DataFrame(
        {"Zeit": f["time_s"] * 1e3, "Roll": np.deg2rad(f["phi_deg"]), "L_Nm": f["cl"] * qsb}
    )


def write_log(path: Path, rows: list[dict]) -> Path:
    pd.DataFrame(rows).to_csv(path, index=False)
    return path


def _config(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "c.yaml"
    path.write_text("runs: [runs/*]\nout: out\nreport: {plots: false}\n" + text)
    return path


@pytest.fixture
def own_campaign(tmp_path):
    """Two bare CSVs in their own names and units; metadata from a run log and defaults."""
    runs = tmp_path / "runs"
    runs.mkdir()
    own_frame().to_csv(runs / "r1.csv", index=False, float_format="%.17g")
    own_frame().to_csv(runs / "r2.csv", index=False, float_format="%.17g")
    shared = {k: v for k, v in FTR_META.items() if k not in ("theta_deg", "model")}
    write_log(
        tmp_path / "log.csv",
        [
            {"run_id": "r1", "theta_deg": 8.0, "model": "fighter", "bearing_radius_m": ""},
            {"run_id": "r2", "theta_deg": 12.0, "model": "fighter", "bearing_radius_m": 0.03},
        ],
    )
    defaults = "".join(f"  {k}: {v!r}\n" for k, v in shared.items()).replace("'", "")
    text = OWN_COLUMNS + "run_log: log.csv\nmeta_defaults:\n" + defaults
    text += "  bearing_radius_m: 0.02\n"
    return _config(tmp_path, text)


def test_own_names_and_units_read_as_the_run_format(own_campaign):
    cfg = load_config(own_campaign)
    refs = discover_runs(cfg.run_patterns(), source=cfg.source)
    assert [r.stem for r in refs] == ["r1", "r2"]  # the run log is no run
    run = read_run(refs[0])
    truth = ftr_frame()
    np.testing.assert_allclose(run.frame["time_s"], truth["time_s"], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(run.frame["phi_deg"], truth["phi_deg"], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(run.frame["cl"], truth["cl"], rtol=1e-12, atol=1e-15)
    assert any("L_Nm -> cl: N m / (qbar S b)" in c for c in run.conversions)
    assert run.meta["run_id"] == "r1" and "log.csv (line 2" in run.meta_sources["run_id"]


def test_precedence_sidecar_over_run_log_over_defaults(own_campaign, tmp_path):
    cfg = load_config(own_campaign)
    (tmp_path / "runs" / "r2.yaml").write_text("run_id: r2\ntheta_deg: 5.0\n")
    r1, r2 = (read_run(ref) for ref in discover_runs(cfg.run_patterns(), source=cfg.source))
    # r1: theta from the run log, the bearing radius (empty cell) from the defaults
    assert r1.meta["theta_deg"] == 8.0 and "log.csv (line 2" in r1.meta_sources["theta_deg"]
    assert r1.meta["bearing_radius_m"] == 0.02
    assert r1.meta_sources["bearing_radius_m"] == "meta_defaults"
    # r2: theta from its sidecar, the radius from the run log, the span from the defaults
    assert r2.meta["theta_deg"] == 5.0 and r2.meta_sources["theta_deg"].endswith("r2.yaml")
    assert r2.meta["bearing_radius_m"] == 0.03 and "line 3" in r2.meta_sources["bearing_radius_m"]
    assert r2.meta_sources["span_m"] == "meta_defaults"


def test_the_input_hash_follows_the_run_log_row(own_campaign, tmp_path):
    cfg = load_config(own_campaign)
    r1, r2 = discover_runs(cfg.run_patterns(), source=cfg.source)
    before = input_hash(r1), input_hash(r2)
    log = pd.read_csv(tmp_path / "log.csv")
    log.loc[log.run_id == "r2", "theta_deg"] = 10.0
    log.to_csv(tmp_path / "log.csv", index=False)
    cfg = load_config(own_campaign)
    r1, r2 = discover_runs(cfg.run_patterns(), source=cfg.source)
    assert input_hash(r1) == before[0]  # another run's row changed: r1 stays up to date
    assert input_hash(r2) != before[1]


def test_a_bad_value_names_where_the_key_came_from(own_campaign, tmp_path):
    write_log(tmp_path / "log.csv", [{"run_id": "r1", "theta_deg": 95.0}])
    cfg = load_config(own_campaign)
    ref = discover_runs(cfg.run_patterns(), source=cfg.source)[0]
    with pytest.raises(RunDataError, match=r"log.csv \(line 2, run 'r1'\): key 'theta_deg'"):
        read_run(ref)


def test_a_bare_file_without_any_metadata(tmp_path):
    runs = tmp_path / "runs"
    runs.mkdir()
    own_frame().to_csv(runs / "r1.csv", index=False)
    write_log(tmp_path / "log.csv", [{"run_id": "other", "theta_deg": 8.0}])
    cfg = load_config(_config(tmp_path, OWN_COLUMNS + "run_log: log.csv\n"))
    (ref,) = discover_runs(cfg.run_patterns(), source=cfg.source)
    with pytest.raises(
        RunDataError, match=r"expected a sidecar r1.yaml, a row 'r1' in the run log"
    ):
        read_run(ref)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("columns:\n  Roll: {column: phi_deg, unit: grad}\n", r"columns.Roll.unit: expected a unit of angle for phi_deg \(deg, rad\), found 'grad'"),
        ("columns:\n  Roll: phi_degs\n", r"columns.Roll: expected a run-file column, found 'phi_degs' \(did you mean 'phi_deg'\?\)"),
        ("columns:\n  Roll: {colum: phi_deg}\n", r"columns.Roll.colum: unknown key \(did you mean 'column'\?\)"),
        ("columns:\n  A: cl\n  B: cl\n", r"columns.B: expected one source column per run-file column, found 'cl' also from 'A'"),
        ("run_log: nowhere.csv\n", r"run_log: expected a readable CSV file, found none at .*nowhere.csv"),
        ("meta_defaults: {bearing_radius: 0.02}\n", r"meta_defaults.bearing_radius: unknown metadata key \(did you mean 'bearing_radius_m'\?\)"),
        ("colums: {}\n", r"config.colums: unknown key \(did you mean 'columns'\?\)"),
    ],
)  # fmt: skip
def test_config_errors_name_the_key(tmp_path, text, message):
    with pytest.raises(ConfigError, match=message):
        load_config(_config(tmp_path, text))


def test_run_log_errors(tmp_path):
    write_log(tmp_path / "log.csv", [{"run": "r1"}])
    with pytest.raises(ConfigError, match=r"expected a column 'run_id', found run"):
        load_config(_config(tmp_path, "run_log: log.csv\n"))
    write_log(tmp_path / "log.csv", [{"run_id": "r1"}, {"run_id": "r1"}])
    with pytest.raises(ConfigError, match=r"line 3: expected one row per run, found run_id 'r1'"):
        load_config(_config(tmp_path, "run_log: log.csv\n"))


def test_a_mapped_required_column_absent_from_the_file(tmp_path, own_campaign):
    frame = own_frame().rename(columns={"Roll": "Rolle"})
    frame.to_csv(tmp_path / "runs" / "r1.csv", index=False)
    cfg = load_config(own_campaign)
    ref = discover_runs(cfg.run_patterns(), source=cfg.source)[0]
    with pytest.raises(
        RunDataError,
        match=r"column 'phi_deg': required, missing .*columns.Roll maps to it, no column 'Roll'",
    ):
        read_run(ref)


def test_a_moment_in_n_m_needs_the_reference(tmp_path):
    runs = tmp_path / "runs"
    runs.mkdir()
    own_frame().to_csv(runs / "r1.csv", index=False)
    meta = {k: v for k, v in FTR_META.items() if k != "area_m2"}
    # area_m2 is required for free-to-roll: validation names it first
    defaults = "".join(f"  {k}: {v}\n" for k, v in meta.items())
    cfg = load_config(_config(tmp_path, OWN_COLUMNS + "meta_defaults:\n" + defaults))
    ref = discover_runs(cfg.run_patterns(), source=cfg.source)[0]
    with pytest.raises(RunDataError, match=r"key 'area_m2': required for free_to_roll, missing"):
        read_run(ref)


def _synthetic_mat(path: Path, layout: str) -> pd.DataFrame:
    f = ftr_frame()
    t, roll, cl = f["time_s"].to_numpy(), np.deg2rad(f["phi_deg"].to_numpy()), f["cl"].to_numpy()
    if layout == "matrix":
        lab = np.array(["t", "Roll", "Cl"], dtype=object).reshape(1, 3)
        scipy.io.savemat(path, {"dat": np.column_stack([t, roll, cl]), "lab": lab})
    elif layout == "vectors":
        scipy.io.savemat(path, {"t": t[:, None], "Roll": roll[:, None], "Cl": cl[:, None]})
    else:
        scipy.io.savemat(path, {"run": {"t": t, "Roll": roll, "Cl": cl}})
    return f


@pytest.mark.parametrize("layout", ["matrix", "vectors", "struct"])
def test_mat_round_trip(tmp_path, layout):
    runs = tmp_path / "runs"
    runs.mkdir()
    truth = _synthetic_mat(runs / "m1.mat", layout)
    defaults = "".join(f"  {k}: {v}\n" for k, v in FTR_META.items() if k != "model")
    cols = "columns:\n  t: time_s\n  Roll: {column: phi_deg, unit: rad}\n  Cl: cl\n"
    cfg = load_config(_config(tmp_path, cols + "meta_defaults:\n" + defaults))
    (ref,) = discover_runs(cfg.run_patterns(), source=cfg.source)
    run = read_run(ref)
    for name in ("time_s", "phi_deg", "cl"):
        np.testing.assert_allclose(run.frame[name], truth[name], rtol=1e-12, atol=1e-12)
    assert run.meta["run_id"] == "m1" and run.meta_sources["run_id"] == "file stem"


def test_mat_v73_without_h5py_says_so(tmp_path, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "h5py", None)  # as if not installed
    header = b"MATLAB 7.3 MAT-file, HDF5 schema 1.00 .".ljust(116, b" ") + b"\0" * 8
    path = tmp_path / "m.mat"
    path.write_bytes(header + b"\x00\x02IM" + b"\0" * 512)
    (tmp_path / "m.yaml").write_text("run_id: m\n")
    with pytest.raises(
        RunDataError, match=r"v7.3 \(HDF5\) file, which needs the optional package h5py"
    ):
        read_run(path)


def test_mat_without_columns(tmp_path):
    path = tmp_path / "m.mat"
    scipy.io.savemat(path, {"note": "no data here"})
    (tmp_path / "m.yaml").write_text("run_id: m\n")
    with pytest.raises(RunDataError, match=r"expected numeric column vectors, a matrix"):
        read_run(path)


def test_suggestion_on_renamed_columns():
    from rollpipe.io.suggest import suggest_columns

    f = ftr_frame()
    frame = pd.DataFrame(
        {
            "Time": f["time_s"],
            "Roll_enc": np.deg2rad(f["phi_deg"]),
            "alph_d": 10.0 + f["phi_deg"] / 10,
            "croll": f["cl"],
            "p_dps": np.gradient(f["phi_deg"]),
        }
    )
    got = {s.source: (s.column, s.unit) for s in suggest_columns(frame)}
    assert got == {
        "Time": ("time_s", None),
        "Roll_enc": ("phi_deg", "rad"),
        "alph_d": ("alpha_deg", None),
        "croll": ("cl", None),
    }


def _write_v73(path: Path, t: np.ndarray, roll: np.ndarray, cl: np.ndarray) -> None:
    """A MATLAB v7.3 file as MATLAB writes one: HDF5 behind a 512-byte user block with
    the MAT header, arrays transposed, a cell array of label strings by reference."""
    h5py = pytest.importorskip("h5py")
    with h5py.File(path, "w", userblock_size=512) as f:
        f.create_dataset("dat", data=np.column_stack([t, roll, cl]).T)
        f["dat"].attrs["MATLAB_class"] = np.bytes_("double")
        refs = f.create_group("#refs#")
        labels = []
        for i, name in enumerate(["t", "Roll", "Cl"]):
            ds = refs.create_dataset(f"l{i}", data=np.array([[ord(c)] for c in name], np.uint16))
            ds.attrs["MATLAB_class"] = np.bytes_("char")
            labels.append(ds.ref)
        lab = f.create_dataset("lab", data=np.array(labels).reshape(3, 1), dtype=h5py.ref_dtype)
        lab.attrs["MATLAB_class"] = np.bytes_("cell")
    header = b"MATLAB 7.3 MAT-file, HDF5 schema 1.00 .".ljust(116, b" ") + b"\0" * 8
    with open(path, "r+b") as fh:
        fh.write(header + b"\x00\x02IM")


def test_mat_v73_with_h5py(tmp_path):
    f = ftr_frame()
    runs = tmp_path / "runs"
    runs.mkdir()
    t, cl = f["time_s"].to_numpy(), f["cl"].to_numpy()
    _write_v73(runs / "m1.mat", t, np.deg2rad(f["phi_deg"].to_numpy()), cl)
    defaults = "".join(f"  {k}: {v}\n" for k, v in FTR_META.items() if k != "model")
    cols = "columns:\n  t: time_s\n  Roll: {column: phi_deg, unit: rad}\n  Cl: cl\n"
    cfg = load_config(_config(tmp_path, cols + "meta_defaults:\n" + defaults))
    (ref,) = discover_runs(cfg.run_patterns(), source=cfg.source)
    run = read_run(ref)
    for name in ("time_s", "phi_deg", "cl"):
        np.testing.assert_allclose(run.frame[name], f[name], rtol=1e-12, atol=1e-12)


def test_the_run_log_in_the_runs_folder_is_no_run(tmp_path):
    runs = tmp_path / "runs"
    runs.mkdir()
    own_frame().to_csv(runs / "r1.csv", index=False)
    write_log(runs / "log.csv", [{"run_id": "r1", **FTR_META}])
    cfg = load_config(_config(tmp_path, OWN_COLUMNS + "run_log: runs/log.csv\n"))
    refs = discover_runs(cfg.run_patterns(), source=cfg.source)
    assert [r.stem for r in refs] == ["r1"]
    assert read_run(refs[0]).meta["theta_deg"] == FTR_META["theta_deg"]
