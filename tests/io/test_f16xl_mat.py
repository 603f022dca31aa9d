"""The real F-16XL run read from its original MATLAB file (SIDPAC's ``dat`` / ``lab``) with
a ``columns:`` map gives the columns and the verdict row of its hand-converted CSV.

Reads ``../shared/reference/f16xl_r1263e`` (never copied into the project); skips
where it is absent. The CSV was made from the ``.mat`` by renaming the columns and
converting ft/s and psf (its README); the map below says the same.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from rollpipe.config import load_config
from rollpipe.io.runfile import discover_runs, read_run
from rollpipe.pipeline import run_pipeline

ROOT = Path(__file__).resolve().parents[2]
REFERENCE = ROOT.parent / "shared" / "reference" / "f16xl_r1263e"

COLUMNS = {
    "alph_d": "alpha_deg",
    "thet_d": "theta_deg",
    "phi_d": "phi_deg",
    "cnorm": "cnorm",
    "cside": "cy",
    "cpitch": "cm",
    "croll": "cl",
    "cyaw": "cn",
    "temp_df": "temp_degf",
    "Re_pf": "re_per_ft",
    "vel_fps": {"column": "velocity_mps", "unit": "ft/s"},
    "qbar_psf": {"column": "qbar_pa", "unit": "psf"},
}
#: copied from the source without conversion: equal to the CSV's numbers
DIRECT = ("time_s", "alpha_deg", "theta_deg", "phi_deg", "cnorm", "cy", "cm", "cl", "cn")


@pytest.fixture(scope="module")
def both(tmp_path_factory):
    if not (REFERENCE / "f16xl_r1263e_data.mat").exists():
        pytest.skip("../shared/reference/f16xl_r1263e is absent")
    tmp = tmp_path_factory.mktemp("f16xl_mat")
    meta = yaml.safe_load((REFERENCE / "f16xl_r1263e.yaml").read_text())
    meta.pop("run_id")
    base = yaml.safe_load((ROOT / "configs" / "f16xl.yaml").read_text())
    shared = {"pipeline": base["pipeline"], "stages": base["stages"], "report": {"plots": False}}
    mat_cfg = {
        **shared,
        "runs": [str(REFERENCE / "f16xl_r1263e_data.mat")],
        "out": "out_mat",
        "columns": COLUMNS,
        "meta_defaults": meta,
    }
    csv_cfg = {**shared, "runs": [str(REFERENCE / "f16xl_r1263e.*")], "out": "out_csv"}
    (tmp / "mat.yaml").write_text(yaml.safe_dump(mat_cfg))
    (tmp / "csv.yaml").write_text(yaml.safe_dump(csv_cfg))
    return load_config(tmp / "mat.yaml"), load_config(tmp / "csv.yaml")


def test_same_columns_as_the_csv(both):
    mat_cfg, csv_cfg = both
    (mat_ref,) = discover_runs(mat_cfg.run_patterns(), source=mat_cfg.source)
    (csv_ref,) = discover_runs(csv_cfg.run_patterns(), source=csv_cfg.source)
    from_mat, from_csv = read_run(mat_ref).frame, read_run(csv_ref).frame
    assert len(from_mat) == len(from_csv) == 3050
    for name in from_csv.columns:
        a, b = from_mat[name].to_numpy(), from_csv[name].to_numpy()
        if name in DIRECT or name in ("q_dps", "temp_degf", "re_per_ft"):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=0, err_msg=name)
        else:  # converted here in float64; in the CSV, rounded to 7 digits after converting
            np.testing.assert_allclose(a, b, rtol=5e-7, err_msg=name)


def test_same_verdict_row_as_the_csv(both):
    mat_cfg, csv_cfg = both
    reports = [run_pipeline(c) for c in both]
    assert [r.exit_code for r in reports] == [0, 0]
    rows = [pd.read_parquet(r.out_dir / "verdicts.parquet").iloc[0] for r in reports]
    assert (rows[0]["run_id"], rows[1]["run_id"]) == ("f16xl_r1263e_data", "f16xl_r1263e")
    a, b = rows[0].drop("run_id"), rows[1].drop("run_id")
    assert list(a.index) == list(b.index)
    for key in b.index:
        x, y = a[key], b[key]
        if isinstance(y, float):
            assert (np.isnan(x) and np.isnan(y)) or abs(x - y) <= 1e-12 * max(1.0, abs(y)), key
        else:
            assert str(x) == str(y), key
    assert b["atf_order"] == 1 and np.isfinite(b["atf_T"])
