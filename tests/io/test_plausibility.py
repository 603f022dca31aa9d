"""Physically implausible input is a one-line error naming file, column or key (docs/RUN_RULES.md)."""

from __future__ import annotations

import numpy as np
import pytest

from rollpipe.errors import RunDataError
from rollpipe.io.runfile import read_run
from tests.conftest import ftr_frame, write_fo, write_ftr


def _bad_column(run_dir, column, value, row=3, **meta):
    frame = ftr_frame()
    frame[column] = frame.get(column, 0.0)
    frame.loc[row, column] = value
    return write_ftr(run_dir, "r", frame=frame, **meta)


@pytest.mark.parametrize(
    ("column", "value", "message"),
    [
        (
            "cl",
            1.5,
            r"column 'cl': expected a rolling-moment coefficient in \[-1, 1\], found 1.5 at row 4",
        ),
        ("phi_deg", np.inf, r"column 'phi_deg': expected finite numbers, found inf at row 4"),
        (
            "phi_deg",
            400.0,
            r"column 'phi_deg': expected a roll angle a roll rig reaches in \[-360, 360\], found 400",
        ),
        (
            "theta_deg",
            90.0,
            r"column 'theta_deg': expected a pitch attitude in \(-90, 90\), found 90",
        ),
        (
            "cnorm",
            -50.0,
            r"column 'cnorm': expected a force or moment coefficient in \[-10, 10\], found -50",
        ),
        (
            "normal_force_n",
            3e7,
            r"column 'normal_force_n': expected a balance force in \[-1e\+06, 1e\+06\], found 3e\+07",
        ),
        (
            "strain_gauge_v",
            1e12,
            r"column 'strain_gauge_v': expected a measured value in \[-1e\+09, 1e\+09\], found 1e\+12",
        ),
        (
            "qbar_pa",
            -3.0,
            r"column 'qbar_pa': expected a dynamic pressure in \[0, 1e\+07\], found -3",
        ),
    ],
)
def test_implausible_columns_are_errors(run_dir, column, value, message):
    path = _bad_column(run_dir, column, value)
    with pytest.raises(RunDataError, match=message) as err:
        read_run(path)
    assert str(err.value).startswith(str(path)) and "\n" not in str(err.value)


def test_roll_beyond_the_roll_stop_is_an_error(run_dir):
    path = _bad_column(run_dir, "phi_deg", 75.0, roll_stop_deg=60.0)
    with pytest.raises(RunDataError, match=r"within the roll stop 60 deg in \[-70, 70\], found 75"):
        read_run(path)
    read_run(_bad_column(run_dir, "phi_deg", 65.0, roll_stop_deg=60.0))  # a hard stop: ok


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("theta_deg", 90.0, r"key 'theta_deg': expected a number in \(-90, 90\)"),
        ("theta_deg", -120.0, r"key 'theta_deg': expected a number in \(-90, 90\)"),
        ("mach", 25.0, r"key 'mach': expected a number <= 10"),
        ("span_m", 1500.0, r"key 'span_m': expected a number <= 100"),
        ("roll_stop_deg", 400.0, r"key 'roll_stop_deg': expected a number <= 180"),
        ("bearing_mu", 3.0, r"key 'bearing_mu': expected a number <= 1"),
    ],
)
def test_implausible_metadata_is_an_error(run_dir, key, value, message):
    with pytest.raises(RunDataError, match=message):
        read_run(write_ftr(run_dir, "m", **{key: value}))


def test_sampling_below_ten_per_cycle_is_an_error(run_dir):
    # 2 Hz roll oscillation sampled at 15 Hz: 7.5 samples per cycle
    path = write_ftr(run_dir, "s", frame=ftr_frame(duration_s=20.0, rate_hz=15.0))
    with pytest.raises(
        RunDataError, match=r"column 'time_s': expected a sampling rate >= 10 x .* found 15 Hz"
    ):
        read_run(path)
    read_run(write_ftr(run_dir, "ok", frame=ftr_frame(duration_s=20.0, rate_hz=25.0)))
    # forced oscillation: the metadata frequency rules (1 Hz sine at 100 Hz: fine; 12 Hz: not)
    read_run(write_fo(run_dir, "fo_ok"))
    with pytest.raises(RunDataError, match=r"metadata frequency_hz 12 Hz"):
        read_run(write_fo(run_dir, "fo_bad", frequency_hz=12.0))


def test_noise_has_no_motion_frequency(run_dir):
    frame = ftr_frame(duration_s=20.0, rate_hz=15.0)
    frame["phi_deg"] = np.random.default_rng(1).normal(0, 5, len(frame))
    read_run(write_ftr(run_dir, "n", frame=frame))
